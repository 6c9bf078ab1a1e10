"""Starting from an input: its grid and front, I, c = E_I(I), z̄ = E_S(S), the co-optimization
c -> c̃ (one code, or many at once for the build), how well the result holds the input and
the confidence figure."""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import torch
import trimesh

from core.errors import ExploreCancelled, ExploreError, VLError
from core.explore.bundle import BundleManifest
from core.explore.compose import WEIGHT_RESOLUTION, loose_pieces
from core.explore.confidence import Calibration, Confidence, calibrate
from core.explore.confidence import confidence as confidence_figure
from core.explore.config import DEFAULT_CONFIG, ExploreConfig
from core.explore.contract import Progress, StartResult
from core.explore.demo_starts import DemoStarts
from core.explore.input_field import InputField
from core.explore.trajectory import Trajectory
from core.mapper.model import CLIP2Shape, InputGradient
from core.shape_space.metrics import iou
from core.shape_space.space import ShapeSpaceModel
from core.shapes import CATEGORIES, Shape, sdf_grid
from core.shapes.facing import choose_turn, turn_scores, turned, turned_mesh
from core.shapes.mesh import grid_mesh_with_normals
from core.shapes.mesh_sdf import MeshSDFConfig, mesh_to_sdf_grid
from core.sketch import render_sketch
from core.threads import torch_threads
from core.vl.base import VLBackend
from core.vl.prompts import attribute_prompt_pair, category_prompt, describe_attributes


class Starter:
    """Starts of one category's engine; remembers the last one (``last``)."""

    def __init__(
        self,
        category: str,
        vl: VLBackend,
        space: ShapeSpaceModel,
        mapper: CLIP2Shape,
        cfg: ExploreConfig,
        manifest: BundleManifest,
        train_codes: np.ndarray,
        trajectory: Trajectory,
        demo_starts: DemoStarts | None = None,
    ):
        self.category = category
        self.vl = vl
        self.space = space
        self.cfg = cfg
        self.attributes = manifest.directions
        self._manifest = manifest
        self._train_codes = train_codes
        self._trajectory = trajectory  # F and the decode cache: the reconstruction is the first mesh along it
        self._input_gradient = InputGradient(mapper)
        self._demo_starts = demo_starts  # the bundle's c̃ of its demo shapes (core.explore.demo_starts)
        self._lock = threading.Lock()
        self.last: StartResult | None = None
        self._category_codes: np.ndarray | None = None
        self._pair_codes: np.ndarray | None = None
        self._calibration: Calibration | None = None

    # --- what the bundle and the VL space say about an input ------------------------------------
    def demo_shapes(self, n: int = 24) -> list[Shape]:
        return [Shape.from_json(s) for s in self._manifest.demo_shapes[:n]]

    def guess_category(self, sketch: np.ndarray, allowed: Sequence[str] | None = None) -> dict[str, float]:
        """Zero-shot category probabilities of a sketch (softmax over "a chair", "a table"...);
        with ``allowed``, over those categories alone (the others 0), unless it allows none."""
        if self._category_codes is None:
            self._category_codes = self.vl.encode_texts([category_prompt(c) for c in CATEGORIES])
        sims = self.vl.encode_images(sketch)[0] @ self._category_codes.T
        keep = np.array([allowed is None or c in allowed for c in CATEGORIES])
        if not keep.any():
            keep[:] = True
        logits = np.where(keep, sims / self.cfg.category_temperature, -np.inf)
        p = np.exp(logits - logits.max())
        p /= p.sum()
        return {c: float(v) for c, v in zip(CATEGORIES, p, strict=True)}

    def read_attributes(self, clip_code: np.ndarray) -> dict[str, bool]:
        """Zero-shot part presence from a sketch code: closer to "with A" than "without A"."""
        if self._pair_codes is None:  # (A, 2, m): every "with A" / "without A" prompt, encoded once
            prompts = [p for a in self.attributes for p in attribute_prompt_pair(self.category, a)]
            self._pair_codes = self.vl.encode_texts(prompts).reshape(len(self.attributes), 2, -1)
        sims = self._pair_codes @ np.asarray(clip_code, np.float32)
        return {a: bool(s[0] > s[1]) for a, s in zip(self.attributes, sims, strict=True)}

    # --- start -------------------------------------------------------------------------------
    def input_grid(self, obj: Shape | trimesh.Trimesh) -> tuple[np.ndarray, trimesh.Trimesh]:
        """The input's SDF grid at the encoder's resolution, and the mesh shown for it."""
        r = self.space.config.input_resolution
        if isinstance(obj, Shape):
            from core.shapes.mesh import shape_mesh

            return sdf_grid(obj, r), shape_mesh(obj, 128)
        if isinstance(obj, trimesh.Trimesh):
            if len(obj.faces) == 0:
                raise ExploreError("the mesh has no faces: there is nothing to explore")
            return mesh_to_sdf_grid(obj, MeshSDFConfig(resolution=r)), obj
        raise ExploreError(f"start() takes a procedural Shape or a trimesh.Trimesh, got {type(obj).__name__}")

    def face_front(self, mesh: trimesh.Trimesh, grid: np.ndarray) -> tuple[trimesh.Trimesh, np.ndarray, int, list[float]]:
        """Turn a mesh about its up axis (y) to face the shape space's front, read from its layout.

        Mesh files face any way, the shape space knows shapes facing +z; the four quarter turns
        are scored by :func:`core.shapes.facing.turn_scores` (a chair's back behind its seat, a
        car's length, an airplane's tail) and the best is kept (:func:`~core.shapes.facing.choose_turn`;
        a close runner-up goes in the mesh's metadata as ``turn_doubt``, for the app to offer).
        The turns of the grid are exact (the grid is symmetric about the centre). Returns the
        turned mesh, its grid, the number of quarter turns (counter-clockwise seen from above)
        and the four scores.
        """
        scores = turn_scores(grid, self.category)
        best, doubt = choose_turn(scores, self.cfg.face_front_margin, grid, self.category)
        if best == 0:
            mesh.metadata["turn_doubt"] = doubt
            return mesh, grid, 0, scores
        out = turned_mesh(mesh, best)
        out.metadata["turn_doubt"] = doubt
        return out, np.ascontiguousarray(turned(grid, best)), best, scores

    def start(
        self,
        obj: Shape | trimesh.Trimesh,
        progress: Progress | None = None,
        cancel: threading.Event | None = None,
        fit_later: bool = False,
    ) -> StartResult:
        """Render I, c = E_I(I), z̄ = E_S(S), then co-optimize c -> c̃ with F frozen, and fit the input.

        A mesh is first turned to face the shape space's front (``face_front``; not one whose metadata
        says ``facing_fixed``: the user chose its facing); the result
        carries how well the shape space holds the input and the confidence figure. With
        ``fit_later`` the fit runs on first need instead (the result at α = 0 is the input, so
        it can be shown before): :meth:`finish` runs it and completes the figures.
        """
        begun = self._begin(obj)
        t1 = time.perf_counter()
        if begun.shipped is not None:  # a demo shape: the bundle holds its c̃
            c_opt, curve = begun.shipped
            if progress is not None:
                progress(len(curve), len(curve), curve[-1])
        else:
            c_opt, curve = self.co_optimize(begun.c, begun.z_bar, progress, cancel)
        begun.timings["co_optimize_s"] += time.perf_counter() - t1
        return self._complete(begun, c_opt, curve, fit_later)

    def start_many(self, objs: Sequence[Shape | trimesh.Trimesh]) -> list[StartResult]:
        """:meth:`start` of each of ``objs``, their co-optimizations run together
        (:func:`co_optimize_batch`: each row its own Adam and stall test, so each c̃ is its own
        start's up to rounding). A single code's step reads all of F's weights for two
        matrix-vector products a layer; a batch reads them once for all its rows: 20 chairs'
        co-optimizations took 0.35× the time one by one. For many shapes at once (evaluations, tests)."""
        begun = [self._begin(obj) for obj in objs]
        todo = [b for b in begun if b.shipped is None]
        found: dict[int, tuple[np.ndarray, list[float]]] = {id(b): b.shipped for b in begun if b.shipped is not None}
        if todo:
            t1 = time.perf_counter()
            with torch_threads(1):
                codes, curves = co_optimize_rows(
                    self._trajectory.mapper, np.stack([b.c for b in todo]), np.stack([b.z_bar for b in todo]), self.cfg
                )
            share = (time.perf_counter() - t1) / len(todo)
            for b, code, curve in zip(todo, codes, curves, strict=True):
                found[id(b)] = (code, curve)
                b.timings["co_optimize_s"] += share
        return [self._complete(b, *found[id(b)]) for b in begun]

    def _begin(self, obj: Shape | trimesh.Trimesh) -> _Begun:
        """A start up to its co-optimization: the input's grid and front, I, c and z̄, the shipped c̃ of a demo."""
        if isinstance(obj, Shape) and obj.category != self.category:
            raise ExploreError(f"this is a {obj.category}, but the loaded model explores {self.category}s: switch category first")
        t0 = time.perf_counter()
        timings: dict[str, float] = {}
        grid, input_mesh = self.input_grid(obj)
        turns = 0
        layout: list[float] = []
        if isinstance(obj, trimesh.Trimesh) and self.cfg.face_front and not obj.metadata.get("facing_fixed"):
            input_mesh, grid, turns, layout = self.face_front(obj, grid)
        timings["grid_s"] = time.perf_counter() - t0
        shown = input_mesh if isinstance(obj, trimesh.Trimesh) else obj
        sketch = render_sketch(shown, size=self.cfg.sketch_size, category=self.category)
        timings["render_s"] = time.perf_counter() - t0 - timings["grid_s"]
        c, z_bar = self.encode(sketch, grid)
        timings["encode_s"] = time.perf_counter() - t0 - timings["grid_s"] - timings["render_s"]
        t1 = time.perf_counter()
        shipped = self.shipped_codes(obj, c, z_bar)
        timings["co_optimize_s"] = time.perf_counter() - t1  # a demo's lookup; a co-optimization adds its time
        return _Begun(obj, input_mesh, shown, turns, layout, sketch, c, z_bar, shipped, timings, t0)

    def _complete(self, begun: _Begun, c_opt: np.ndarray, curve: list[float], fit_later: bool = False) -> StartResult:
        """A start from its :meth:`_begin` and c̃: the fit, the result at α = 0, the figures."""
        obj, shown, c, z_bar, timings = begun.obj, begun.shown, begun.c, begun.z_bar, begun.timings
        input_mesh, layout, t0 = begun.input_mesh, begun.layout, begun.t0
        present = dict(obj.attributes) if isinstance(obj, Shape) else self.read_attributes(c)
        t1 = time.perf_counter()
        field = InputField.fit(
            self.space,
            self.input_sdf(shown),
            self.space.volume(self._trajectory.map(c_opt)),
            WEIGHT_RESOLUTION,
            self.cfg.fit,
            later=fit_later,
        )
        timings["fit_s"] = time.perf_counter() - t1
        if self.cfg.compose:  # the result at α = 0: the input itself
            recon = grid_mesh_with_normals(field.input_grid(self.space.resolution("preview")))
        else:
            recon = self._trajectory.decode(c_opt, "preview")
        t2 = time.perf_counter()
        fit = self.fit(shown, z_bar, c, c_opt, field)
        fit["turn_scores"] = [round(float(x), 4) for x in layout]
        fit["turn_doubt"] = input_mesh.metadata.get("turn_doubt") if isinstance(obj, trimesh.Trimesh) else None
        conf = self.confidence(fit)
        timings["confidence_s"] = time.perf_counter() - t2
        result = StartResult(
            source=obj,
            sketch=begun.sketch,
            clip_code=c,
            clip_code_opt=c_opt,
            shape_code=z_bar,
            loss_curve=curve,
            iterations=len(curve),
            seconds=time.perf_counter() - t0,
            input_mesh=input_mesh,
            reconstruction=recon,
            description=describe_attributes(self.category, present),
            present=present,
            timings=timings,
            turns=begun.turns,
            fit=fit,
            confidence=conf,
            input_field=field,
            shipped_codes=begun.shipped is not None,
        )
        self.last = result
        return result

    def encode(self, sketch: np.ndarray, grid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """c = E_I(I) of the input's sketch and z̄ = E_S(S) of its grid, or an ExploreError."""
        try:
            c = self.vl.encode_images(sketch)[0]
        except VLError as exc:
            raise ExploreError(f"the input's sketch cannot be encoded ({exc}): is the mesh empty or outside the view?") from None
        z_bar = self.space.encode_grids(grid[None])[0]
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(z_bar))):
            raise ExploreError("encoding the input gave NaN values: the shape may be degenerate")
        return c, z_bar

    def finish(self, start: StartResult) -> StartResult:
        """The start with its fit run (if it was left for later) and the figures that read it:
        the fitted start's IoU with the input, its pieces, the fit's figures and the confidence."""
        field = start.input_field
        if field is None or "start_iou" in start.fit:
            return start
        t0 = time.perf_counter()
        field.ensure_fitted()
        fit = {**start.fit, **self.fitted_figures(field)}
        timings = {**start.timings, "fit_s": start.timings.get("fit_s", 0.0) + time.perf_counter() - t0}
        finished = dataclasses.replace(start, fit=fit, confidence=self.confidence(fit), timings=timings)
        if self.last is start:
            self.last = finished
        return finished

    def shape_codes(self, shape: Shape) -> tuple[np.ndarray, np.ndarray]:
        """(c, z̄) of a procedural shape, as :meth:`start` computes them."""
        sketch = render_sketch(shape, size=self.cfg.sketch_size, category=self.category)
        return self.encode(sketch, sdf_grid(shape, self.space.config.input_resolution))

    def shipped_codes(
        self, obj: Shape | trimesh.Trimesh, c: np.ndarray, z_bar: np.ndarray
    ) -> tuple[np.ndarray, list[float]] | None:
        """(c̃, its loss curve) from the bundle for a demo shape whose c and z̄ match its record; None otherwise."""
        if not isinstance(obj, Shape) or self._demo_starts is None or not self.cfg.shipped_demo_starts:
            return None
        return self._demo_starts.lookup(obj.to_json(), c, z_bar, self.cfg)

    def co_optimize(
        self, c: np.ndarray, z_bar: np.ndarray, progress: Progress | None = None, cancel: threading.Event | None = None
    ) -> tuple[np.ndarray, list[float]]:
        """c̃ = argmin ||F(c) - z̄||² from c (Adam, F frozen), stopping early once the loss stalls
        (``co_opt_min_gain`` over ``co_opt_window`` steps).

        The gradient comes from :class:`core.mapper.model.InputGradient` and the Adam step is
        written out (``adam_step``, shared with :func:`co_optimize_batch`): for a single code,
        bookkeeping is most of a step's cost.
        """
        code = torch.tensor(np.asarray(c, np.float32))
        target = torch.from_numpy(np.asarray(z_bar, np.float32))
        with torch_threads(1):
            return self._co_optimize_loop(code, target, progress, cancel)

    def _co_optimize_loop(
        self, code: torch.Tensor, target: torch.Tensor, progress: Progress | None, cancel: threading.Event | None
    ) -> tuple[np.ndarray, list[float]]:
        cfg = self.cfg
        m = torch.zeros_like(code)
        v = torch.zeros_like(code)
        curve: list[float] = []
        best = earlier = float("inf")  # the lowest loss so far; the lowest co_opt_window steps ago
        best_code = code.clone()
        window, keep = cfg.co_opt_window, 1.0 - cfg.co_opt_min_gain
        for it in range(cfg.co_opt_iterations):
            if cancel is not None and cancel.is_set():
                raise ExploreCancelled("loading was cancelled")
            value, grad = self._input_gradient(code, target)
            if not np.isfinite(value):
                raise ExploreError("co-optimization diverged (NaN loss)")
            curve.append(value)
            if value <= best:
                best, best_code = value, code.clone()
            if it >= window:
                earlier = min(earlier, curve[it - window])
                if best > keep * earlier:
                    break  # stalled: it fell by less than co_opt_min_gain in co_opt_window steps
            adam_step(code, grad, m, v, it + 1, cfg.co_opt_lr)
            if progress is not None and (it + 1) % cfg.progress_every == 0:
                progress(it + 1, cfg.co_opt_iterations, value)
        if progress is not None:
            progress(len(curve), len(curve), curve[-1])
        return best_code.numpy(), curve

    @staticmethod
    def input_sdf(obj: Shape | trimesh.Trimesh) -> Callable[[int], np.ndarray]:
        """The input's SDF grid at any resolution: a procedural shape's exact SDF, a mesh's grid."""
        if isinstance(obj, Shape):
            return lambda r: sdf_grid(obj, r)
        return lambda r: mesh_to_sdf_grid(obj, MeshSDFConfig(resolution=r))

    # --- how well the input is held, and the confidence figure --------------------------------
    def fit(
        self,
        obj: Shape | trimesh.Trimesh,
        z_bar: np.ndarray,
        c: np.ndarray,
        c_opt: np.ndarray,
        field: InputField | None = None,
    ) -> dict[str, Any]:
        """IoU at 64³ of D_S(F(c̃)), of D_S(z̄) and of the fitted start (``field``) with the input's
        SDF grid (``obj``: the Shape, or the mesh as turned), their loose pieces, and the
        distances of c and c̃ to the nearest training code."""
        r = self.cfg.confidence.fit_resolution
        if field is not None:
            grid = field.input_grid(r)
        else:
            grid = sdf_grid(obj, r) if isinstance(obj, Shape) else mesh_to_sdf_grid(obj, MeshSDFConfig(resolution=r))
        out: dict[str, Any] = {
            "resolution": int(r),
            "reconstruction_iou": iou(self.space.decode_grid(self._trajectory.map(c_opt), r), grid),
            "encoder_iou": iou(self.space.decode_grid(z_bar, r), grid),
            "code_distance": self.code_distance(c_opt),
            "sketch_code_distance": self.code_distance(c),
            "input_pieces": loose_pieces(grid, self.cfg.composition.min_piece) + 1,
        }
        if field is not None and field.fitted:
            out.update(self.fitted_figures(field))
        return out

    def fitted_figures(self, field: InputField) -> dict[str, Any]:
        """The fitted start's IoU with the input at the confidence's resolution, its pieces, the fit's figures."""
        r = self.cfg.confidence.fit_resolution
        base = field.base_grid(r)
        return {
            "start_iou": iou(base, field.input_grid(r)),
            "start_pieces": loose_pieces(base, self.cfg.composition.min_piece) + 1,
            "fit": {k: round(float(v), 5) for k, v in field.fit_info.items()},
        }

    def code_distance(self, clip_code: np.ndarray) -> float:
        """Distance of a code to its nearest training code (the bundle's sample)."""
        d = np.linalg.norm(self._train_codes - np.asarray(clip_code, np.float32)[None], axis=1)
        return float(d.min())

    def confidence_calibration(self) -> Calibration:
        """The bundle's held-out mean IoU (its manifest's metrics; measured on the demo shapes
        if a bundle lacks it) and its training codes' nearest-neighbour distances."""
        with self._lock:
            if self._calibration is not None:
                return self._calibration
        typical = self._manifest.iou_co_optimized
        if typical is None:
            r = self.cfg.confidence.fit_resolution
            shapes = self.demo_shapes(12)
            if not shapes:
                raise ExploreError(
                    f"the {self.category} bundle has neither metrics nor held-out shapes to calibrate the confidence figure on"
                )
            codes = self.space.encode_grids(np.stack([sdf_grid(s, self.space.config.input_resolution) for s in shapes]))
            typical = float(
                np.mean([iou(self.space.decode_grid(z, r), sdf_grid(s, r)) for z, s in zip(codes, shapes, strict=True)])
            )
        cal = calibrate(float(typical), self._train_codes, self.cfg.confidence)
        with self._lock:
            self._calibration = cal
        return cal

    def confidence(self, fit: Mapping[str, Any]) -> Confidence:
        """The confidence figure (core.explore.confidence) of a start's ``fit``."""
        return confidence_figure(
            self.category,
            fit["reconstruction_iou"],
            fit["encoder_iou"],
            fit["sketch_code_distance"],
            self.confidence_calibration(),
            self.cfg.confidence,
            start_iou=fit.get("start_iou"),
            extra_pieces=max(0, int(fit.get("start_pieces", 1)) - int(fit.get("input_pieces", 1))),
        )


def adam_step(
    code: torch.Tensor,
    grad: torch.Tensor,
    m: torch.Tensor,
    v: torch.Tensor,
    step: int,
    lr: float,
    rows: torch.Tensor | None = None,
) -> None:
    """One Adam update of ``code`` in place (torch.optim.Adam's defaults: β = (0.9, 0.999), ε = 1e-8),
    ``step`` counted from 1; ``rows`` (B,) bool moves only those rows of a batch (the moments still
    advance for all)."""
    beta1, beta2, eps = 0.9, 0.999, 1e-8
    m.mul_(beta1).add_(grad, alpha=1 - beta1)
    v.mul_(beta2).addcmul_(grad, grad, value=1 - beta2)
    denom = (v / (1 - beta2**step)).sqrt_().add_(eps)
    code.addcdiv_(m if rows is None else m * rows[:, None], denom, value=-lr / (1 - beta1**step))


def co_optimize_batch(
    mapper: CLIP2Shape,
    codes: np.ndarray,
    targets: np.ndarray,
    cfg: ExploreConfig = DEFAULT_CONFIG,
    progress: bool = False,
    desc: str = "co-optimization",
) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`Starter.co_optimize` for many codes at once: (c̃ (B, m), iterations (B,)).

    Each row runs its own Adam and its own stall test, exactly as a single start would (Adam is
    per coordinate and the rows' losses do not interact), so row i is what ``co_optimize(codes[i],
    targets[i])`` returns up to floating-point rounding; a stopped row stays as it is while the
    others go on. The build uses it for the co-optimized codes of the training shapes.
    """
    best_code, iterations, _history = _co_optimize_rows(mapper, codes, targets, cfg, progress, desc)
    return best_code, iterations


def co_optimize_rows(
    mapper: CLIP2Shape, codes: np.ndarray, targets: np.ndarray, cfg: ExploreConfig = DEFAULT_CONFIG
) -> tuple[np.ndarray, list[list[float]]]:
    """:func:`co_optimize_batch` with each row's loss curve (one loss per step, as a start records it)."""
    best_code, iterations, history = _co_optimize_rows(mapper, codes, targets, cfg)
    curves = [[float(x) for x in history[: int(n), i]] for i, n in enumerate(iterations)]
    return best_code, curves


@torch.inference_mode()
def _co_optimize_rows(
    mapper: CLIP2Shape,
    codes: np.ndarray,
    targets: np.ndarray,
    cfg: ExploreConfig,
    progress: bool = False,
    desc: str = "co-optimization",
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    from tqdm import tqdm

    grad_of = InputGradient(mapper)
    code = torch.tensor(np.asarray(codes, np.float32))
    target = torch.from_numpy(np.asarray(targets, np.float32))
    n = len(code)
    m, v = torch.zeros_like(code), torch.zeros_like(code)
    window, keep = cfg.co_opt_window, 1.0 - cfg.co_opt_min_gain
    history = torch.full((cfg.co_opt_iterations, n), float("inf"))
    best, earlier = torch.full((n,), float("inf")), torch.full((n,), float("inf"))
    best_code, active = code.clone(), torch.ones(n, dtype=torch.bool)
    iterations = torch.zeros(n, dtype=torch.long)
    bar = tqdm(total=cfg.co_opt_iterations, desc=desc, unit="step", disable=not progress)
    for it in range(cfg.co_opt_iterations):
        value, grad = grad_of.batch(code, target)
        if not bool(torch.isfinite(value[active]).all()):
            raise ExploreError("co-optimization diverged (NaN loss)")
        history[it] = value
        iterations += active
        better = active & (value <= best)
        best = torch.where(better, value, best)
        best_code[better] = code[better]
        if it >= window:
            earlier = torch.minimum(earlier, history[it - window])
            active &= best <= keep * earlier
        bar.update(1)
        if not bool(active.any()):
            break
        adam_step(code, grad, m, v, it + 1, cfg.co_opt_lr, rows=active)
    bar.close()
    return best_code.numpy(), iterations.numpy(), history.numpy()


@dataclasses.dataclass
class _Begun:
    """A start up to its co-optimization (:meth:`Starter._begin`)."""

    obj: Shape | trimesh.Trimesh
    input_mesh: trimesh.Trimesh
    shown: Shape | trimesh.Trimesh  # what the sketch and the fit read: the Shape, or the mesh as turned
    turns: int
    layout: list[float]
    sketch: np.ndarray
    c: np.ndarray
    z_bar: np.ndarray
    shipped: tuple[np.ndarray, list[float]] | None  # a demo's c̃ and curve from the bundle
    timings: dict[str, float]
    t0: float
