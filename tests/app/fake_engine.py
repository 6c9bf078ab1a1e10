"""FakeExplorer: a test double of ``core.explore.Explorer`` (core/explore/api.md) for the GUI tests.

It learns nothing and knows no CLIP: codes are seeded random vectors, text "embeddings"
are hashes, a sketch's "embedding" is a fixed random projection of its ink density.
But everything the window receives is real data of the documented types and shapes:
sketches rendered by :func:`core.sketch.render_sketch` from the procedural shapes of
:mod:`core.shapes`, and trimesh meshes whose size changes with alpha along the direction
(so a test can see the viewport's mesh change). The errors the interface promises
(unknown attribute, empty sketch, T == T', another category, cancel) are raised as
``ClipXploreError`` subclasses with plain messages.

It returns the engine contract's own records (``core.explore.contract``: StartResult,
Direction, Candidate, AutoAlpha) and satisfies its ``ExplorerProtocol``, ``direction(spec,
start)`` included.

It also checks the app's threading rule: every call records its thread, and a second
caller while one is inside raises (the engine takes one caller at a time). ``mesh_gate``
(a ``threading.Event``) holds every ``mesh_at`` until it is set, so a test can keep the
worker busy for exactly as long as it wants, without timing anything.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, ParamSpec, TypeVar

import numpy as np
import trimesh

from core.errors import ClipXploreError
from core.explore.confidence import Calibration, confidence
from core.explore.contract import (
    AutoAlpha,
    Candidate,
    Direction,
    DirectionSpec,
    ExplorerProtocol,
    Mode,
    Progress,
    Resolution,
    StartResult,
)
from core.shapes import (
    CATEGORIES,
    Shape,
    attributes,
    captions,
    generate,
    primitive_mesh,
)
from core.sketch import render_sketch

CODE_DIM = 32  # length of the fake CLIP codes
ALPHA_RANGES = {"attribute": (-1.0, 2.0), "text": (0.0, 2.0), "sketch": (0.0, 1.5)}
DEFAULT_ALPHAS = {"attribute": 1.0, "text": 1.0, "sketch": 0.75}
PROGRESS_EVERY = 50
SIZE_GAIN = 0.3  # per-axis scale change per unit of alpha
GATE_TIMEOUT_S = 30.0  # a test that forgets to open the gate fails instead of hanging
P = ParamSpec("P")
R = TypeVar("R")


class FakeExploreError(ClipXploreError):
    """What the fake raises where the real engine raises ExploreError."""


class FakeExploreCancelled(FakeExploreError):
    """start() was cancelled through its threading.Event."""


@dataclass
class FakeStartResult(StartResult):
    """The contract's StartResult, with the key the fake's codes are seeded from."""

    key: str = field(default="", repr=False)


# what the fake's held-out shapes "give": procedural inputs fit like them, meshes worse
FAKE_CALIBRATION = Calibration(iou_typical=0.8, distance_median=0.08, distance_edge=0.14, codes=1024)


def _seeded_unit(*key: object, dim: int = CODE_DIM) -> np.ndarray:
    digest = hashlib.sha256(repr(key).encode()).digest()
    rng = np.random.default_rng(int.from_bytes(digest[:8], "little"))
    v = rng.standard_normal(dim).astype(np.float32)
    return v / np.linalg.norm(v)


def _ink_features(sketch: np.ndarray, cells: int = 8) -> np.ndarray:
    ink = (np.asarray(sketch) < 128).astype(np.float32)
    h, w = ink.shape
    ink = ink[: h - h % cells, : w - w % cells]
    return ink.reshape(cells, ink.shape[0] // cells, cells, ink.shape[1] // cells).mean(axis=(1, 3)).ravel()


def _guarded(name: str) -> Callable[[Callable[P, R]], Callable[P, R]]:
    """Record the calling thread, and fail if another caller is inside the explorer."""

    def wrap(fn: Callable[P, R]) -> Callable[P, R]:
        @functools.wraps(fn)
        def inner(*args: P.args, **kwargs: P.kwargs) -> R:
            self = args[0]
            assert isinstance(self, FakeExplorer)
            self._enter(name)
            try:
                return fn(*args, **kwargs)
            finally:
                self._leave()

        return inner

    return wrap


class FakeExplorer:
    """Implements the Explorer interface of core/explore/api.md with real geometry, no learning.

    Parameters
    ----------
    category
        The "bundle's" category.
    iterations
        Steps of the fake co-optimisation (progress is reported every 50).
    start_delay, mesh_delay, fit_delay
        Seconds that start(), mesh_at() and finish_start() sleep, to make the app's workers visible.
    mesh_gate
        When given, every mesh_at() waits until this event is set (a worker kept busy on purpose).
    """

    def __init__(
        self,
        category: str,
        iterations: int = 200,
        start_delay: float = 0.0,
        mesh_delay: float = 0.0,
        fit_delay: float = 0.0,
        fit_gate: threading.Event | None = None,
        mesh_gate: threading.Event | None = None,
        grid_gate: threading.Event | None = None,
    ) -> None:
        if category not in CATEGORIES:
            raise FakeExploreError(f"no model bundle for {category!r}")
        self.category = category
        self.attributes = tuple(attributes(category))
        self.iterations = int(iterations)
        self.start_delay = float(start_delay)
        self.mesh_delay = float(mesh_delay)
        self.fit_delay = float(fit_delay)
        self.fit_gate = fit_gate  # when given, finish_start() waits until it is set
        self.mesh_gate = mesh_gate
        self.grid_gate = grid_gate  # when given, every grid_at (the app's decode ahead) waits until it is set
        self.grids_decoded: list[tuple[Direction, float]] = []  # (direction, α) of every grid_at
        self.left_out_from: float | None = None  # meshes at α at least this say a piece was left out
        self.calls: list[tuple[str, str]] = []  # (method, thread name)
        self.call_threads: list[threading.Thread] = []  # the calling thread of each call
        self._inside = threading.Lock()
        self._cache: dict[tuple[bytes, Resolution], trimesh.Trimesh] = {}
        self._projection = np.stack([_seeded_unit("sketch-proj", i, dim=64) for i in range(CODE_DIM)])

    # --- bookkeeping -------------------------------------------------------------------------

    def _enter(self, name: str) -> None:
        if not self._inside.acquire(blocking=False):
            raise AssertionError(f"two callers inside the explorer at once ({name})")
        thread = threading.current_thread()
        self.calls.append((name, thread.name))
        self.call_threads.append(thread)

    def _leave(self) -> None:
        self._inside.release()

    def threads(self) -> set[str]:
        return {t for _n, t in self.calls}

    def set_whole_shape(self, on: bool) -> None:
        """The "regenerate the whole shape" setting, recorded (the fake's results are the same either way)."""
        self._enter("set_whole_shape")
        try:
            self.whole_shape = bool(on)
        finally:
            self._leave()

    def count(self, method: str) -> int:
        return sum(1 for n, _t in self.calls if n == method)

    # --- the interface -----------------------------------------------------------------------

    @_guarded("alpha_range")
    def alpha_range(self, mode: str) -> tuple[float, float]:
        return ALPHA_RANGES[self._mode(mode)]

    @_guarded("default_alpha")
    def default_alpha(self, mode: str) -> float:
        return DEFAULT_ALPHAS[self._mode(mode)]

    @_guarded("demo_shapes")
    def demo_shapes(self, n: int = 24) -> list[Shape]:
        return [generate(self.category, 1000 + i) for i in range(int(n))]

    def guess_mesh_category(self, mesh: trimesh.Trimesh) -> dict[str, float]:
        """The fake's guess of the mesh's sketch (the real engine also reads its layout)."""
        return self.guess_category(self.render_sketch(mesh))

    @_guarded("guess_category")
    def guess_category(self, sketch: np.ndarray) -> dict[str, float]:
        """From the ink's bounding-box aspect ratio (wide: car/airplane, tall: chair)."""
        ys, xs = np.nonzero(np.asarray(sketch) < 128)
        if len(xs) == 0:
            raise FakeExploreError("the sketch is empty: nothing to recognise")
        ratio = (np.ptp(xs) + 1) / (np.ptp(ys) + 1)
        typical = {"chair": 0.75, "table": 1.15, "airplane": 1.6, "car": 2.1}
        scores = np.array([-abs(np.log(ratio / typical[c])) * 4 for c in CATEGORIES])
        p = np.exp(scores - scores.max())
        p /= p.sum()
        return {c: float(v) for c, v in zip(CATEGORIES, p, strict=True)}

    @_guarded("finish_start")
    def finish_start(self, start: StartResult) -> StartResult:
        """The fit a real start leaves for later: ``fit_delay`` seconds, then the start with its
        fitted figures (``start_iou``) and the confidence that reads them."""
        if self.fit_gate is not None and not self.fit_gate.wait(30):
            raise FakeExploreError("the test never let the fit run")
        if self.fit_delay:
            time.sleep(self.fit_delay)
        if "start_iou" in start.fit:
            return start
        fit = {**start.fit, "start_iou": 0.9}
        conf = start.confidence
        if conf is not None:
            conf = dataclasses.replace(conf, start_iou=0.9)
        return dataclasses.replace(start, fit=fit, confidence=conf)

    @_guarded("start")
    def start(
        self, obj: Any, progress: Progress | None = None, cancel: threading.Event | None = None, fit_later: bool = False
    ) -> FakeStartResult:
        t0 = time.perf_counter()
        if isinstance(obj, Shape):
            if obj.category != self.category:
                raise FakeExploreError(
                    f"this is a {obj.category}, but the {self.category} model is loaded: choose the {obj.category} category"
                )
            mesh = primitive_mesh(obj)
            description = captions(obj, 1)[0]
            present = {a: bool(obj.attributes[a]) for a in self.attributes}
            key = obj.key()
        elif isinstance(obj, trimesh.Trimesh):
            mesh = obj.copy()
            description = f"a {self.category}"
            present = {a: False for a in self.attributes}
            key = hashlib.sha256(np.asarray(obj.vertices).tobytes()).hexdigest()
        else:
            raise FakeExploreError(f"cannot explore a {type(obj).__name__}: give a Shape or a trimesh.Trimesh")
        sketch = render_sketch(mesh, category=self.category)
        steps = max(self.iterations // PROGRESS_EVERY, 1)
        losses = []
        for k in range(steps + 1):
            if cancel is not None and cancel.is_set():
                raise FakeExploreCancelled("cancelled")
            loss = float(np.exp(-3.0 * k / steps))
            losses.append(loss)
            if progress is not None:
                progress(min(k * PROGRESS_EVERY, self.iterations), self.iterations, loss)
            if self.start_delay:
                time.sleep(self.start_delay / (steps + 1))
        code = _seeded_unit("clip", key)
        return FakeStartResult(
            source=obj,
            sketch=sketch,
            clip_code=code,
            clip_code_opt=(code + 0.01 * _seeded_unit("opt", key)).astype(np.float32),
            shape_code=_seeded_unit("shape", key, dim=64),
            loss_curve=losses,
            iterations=self.iterations,
            seconds=time.perf_counter() - t0,
            input_mesh=mesh,
            reconstruction=mesh.copy(),
            description=description,
            present=present,
            key=key,
            confidence=confidence(
                self.category, *((0.82, 0.83, 0.08) if isinstance(obj, Shape) else (0.45, 0.47, 0.3)), FAKE_CALIBRATION
            ),
        )

    def direction(self, spec: DirectionSpec, start: StartResult | None = None) -> Direction:
        """The contract's one entry for directions: dispatched to the mode's own call (recorded)."""
        if spec.mode == "attribute":
            return self.attribute_direction(dict(spec.weights))
        if spec.mode == "text":
            return self.text_direction(spec.target, spec.source or None, start)
        if spec.mode == "sketch":
            if start is None or spec.sketch is None:
                raise FakeExploreError("a sketch direction needs a started shape and its edited sketch")
            return self.sketch_direction(start, spec.sketch)
        raise FakeExploreError(f"unknown mode {spec.mode!r}: choose attribute, text or sketch")

    @_guarded("confidence_calibration")
    def confidence_calibration(self) -> Calibration:
        return FAKE_CALIBRATION

    @_guarded("attribute_direction")
    def attribute_direction(self, weights: Mapping[str, float]) -> Direction:
        unknown = sorted(set(weights) - set(self.attributes))
        if unknown:
            raise FakeExploreError(
                f"unknown attribute {unknown[0]!r} for {self.category}: choose from {', '.join(self.attributes)}"
            )
        v = sum((float(w) * _seeded_unit("attr", self.category, a) for a, w in weights.items()), np.zeros(CODE_DIM, np.float32))
        label = " + ".join(f"{w:g}·{a}" for a, w in weights.items())
        return self._direction(v, "attribute", label)

    @_guarded("text_direction")
    def text_direction(self, target: str, source: str | None = None, start: StartResult | None = None) -> Direction:
        if source is None:
            source = f"a {self.category}"  # the engine's default: the neutral phrase
        t, s = " ".join(target.lower().split()), " ".join(source.lower().split())
        if not t:
            raise FakeExploreError("the target text is empty: say what the shape should become")
        v = _seeded_unit("text", t) - _seeded_unit("text", s)
        return self._direction(v, "text", f"{source} → {target}")

    @_guarded("sketch_direction")
    def sketch_direction(self, start: StartResult, edited: np.ndarray) -> Direction:
        edited = np.asarray(edited)
        if edited.ndim != 2 or edited.dtype != np.uint8:
            raise FakeExploreError(f"an edited sketch is a (H, W) uint8 image, got {edited.dtype} {edited.shape}")
        if not np.any(edited < 128):
            raise FakeExploreError("the edited sketch is empty (all white): draw something")
        v = self._embed(edited) - self._embed(start.sketch)
        return self._direction(v, "sketch", "sketch edit")

    @_guarded("mesh_at")
    def mesh_at(
        self, start: StartResult, direction: Direction, alpha: float, resolution: Resolution = "preview"
    ) -> trimesh.Trimesh:
        if self.mesh_gate is not None and not self.mesh_gate.wait(GATE_TIMEOUT_S):
            raise AssertionError("the test never opened the fake engine's mesh gate")
        return self._mesh(start, direction, alpha, resolution)

    @_guarded("grid_at")
    def grid_at(self, start: StartResult, direction: Direction, alpha: float, resolution: Resolution = "preview") -> np.ndarray:
        """An SDF grid (33³, negative inside) of a box whose size changes with α as the meshes' does."""
        if self.grid_gate is not None and not self.grid_gate.wait(GATE_TIMEOUT_S):
            raise AssertionError("the test never opened the fake engine's grid gate")
        self.grids_decoded.append((direction, float(alpha)))
        return _box_grid(self._scale(direction, alpha) * 0.3, 33)

    @_guarded("candidates")
    def candidates(
        self, start: StartResult, direction: Direction, n: int = 8, resolution: Resolution = "preview"
    ) -> list[Candidate]:
        return self._candidates(start, direction, n, resolution)

    @_guarded("auto_alpha")
    def auto_alpha(self, start: StartResult, direction: Direction, edited_sketch: np.ndarray, n: int = 16) -> AutoAlpha:
        d, edited = direction, edited_sketch
        cands = self._candidates(start, d, n, "preview")
        target = _ink_features(edited)
        sims = [-float(np.abs(_ink_features(render_sketch(c.mesh, category=self.category)) - target).sum()) for c in cands]
        best = int(np.argmax(sims))
        return AutoAlpha(cands[best].alpha, best, cands, sims)

    @_guarded("render_sketch")
    def render_sketch(self, mesh: Any) -> np.ndarray:
        return render_sketch(mesh, category=self.category)

    # --- helpers (inside a call) ----------------------------------------------------------------

    def _mode(self, mode: str) -> str:
        if mode not in ALPHA_RANGES:
            raise FakeExploreError(f"unknown mode {mode!r}: choose attribute, text or sketch")
        return mode

    def _embed(self, sketch: np.ndarray) -> np.ndarray:
        return (self._projection @ _ink_features(sketch)).astype(np.float32)

    def _direction(self, v: np.ndarray, mode: Mode, label: str) -> Direction:
        norm = float(np.linalg.norm(v))
        if not np.isfinite(norm):
            raise FakeExploreError("the direction is not a number (NaN)")
        if norm < 1e-6:
            raise FakeExploreError("the direction is zero: the target is the same as the input")
        return Direction(v.astype(np.float32), mode, label)

    def _mesh(self, start: StartResult, d: Direction, alpha: float, resolution: Resolution) -> trimesh.Trimesh:
        if resolution not in ("preview", "final"):
            raise FakeExploreError(f"unknown resolution {resolution!r}")
        code = (start.clip_code_opt + float(alpha) * d.vector).astype(np.float32)
        key = (code.tobytes(), resolution)
        if key in self._cache:
            return self._cache[key]
        if self.mesh_delay:
            time.sleep(self.mesh_delay)
        mesh = start.input_mesh.copy()
        if resolution == "final":
            mesh = mesh.subdivide()
        mesh.vertices = np.asarray(mesh.vertices) * self._scale(d, alpha)
        if self.left_out_from is not None and float(alpha) >= self.left_out_from:
            mesh.metadata["pieces_dropped"] = 1  # as the engine's composition reports a detached piece
        self._cache[key] = mesh
        return mesh

    @staticmethod
    def _scale(d: Direction, alpha: float) -> np.ndarray:
        axis = d.vector[:3] / max(float(np.linalg.norm(d.vector[:3])), 1e-6)
        scale: np.ndarray = np.clip(1.0 + SIZE_GAIN * float(alpha) * axis, 0.2, None)
        return scale

    def _candidates(self, start: StartResult, d: Direction, n: int, resolution: Resolution) -> list[Candidate]:
        lo, hi = ALPHA_RANGES[d.mode]
        out = []
        for a in np.linspace(lo, hi, int(n)):
            code = (start.clip_code_opt + float(a) * d.vector).astype(np.float32)
            out.append(Candidate(float(a), self._mesh(start, d, float(a), resolution), code))
        return out


def _box_grid(half: np.ndarray, res: int) -> np.ndarray:
    """The signed distance to an axis-aligned box of half-extents ``half`` about the origin, on
    ``res``³ nodes over [-0.5, 0.5]³."""
    axis = np.linspace(-0.5, 0.5, res, dtype=np.float32)
    p = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1)
    q = np.abs(p) - np.minimum(np.asarray(half, np.float32), 0.45)
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    grid: np.ndarray = (outside + np.minimum(q.max(axis=-1), 0.0)).astype(np.float32)
    return grid


def fake_factory(**kwargs: Any) -> Callable[[str], FakeExplorer]:
    """``category -> FakeExplorer`` that keeps the explorers it made in ``.made`` (for assertions)."""
    made: dict[str, FakeExplorer] = {}

    def factory(category: str) -> FakeExplorer:
        ex = FakeExplorer(category, **kwargs)
        made[category] = ex
        return ex

    factory.made = made  # type: ignore[attr-defined]
    return factory


def as_contract(ex: FakeExplorer) -> ExplorerProtocol:
    """The fake as the engine contract: type-checked (mypy tests/app/fake_engine.py) to satisfy it."""
    return ex
