"""The engine calls the window makes, as plain functions that run on the worker thread.

Each job takes what it needs as arguments (the explorer, the start result, the
direction), calls the engine through its contract (:class:`core.explore.contract.ExplorerProtocol`,
core/explore/api.md) and returns a small result record. Nothing here touches Qt or VTK; the window posts these
functions to :class:`app.workers.EngineQueue` and receives the records on the GUI thread.
The GUI thread never calls an Explorer method itself, not even a cheap one: the engine
takes one caller at a time.
"""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from core.errors import ExploreError
from core.explore.contract import MODES, Candidate, Direction, DirectionSpec, ExplorerProtocol, StartResult

if TYPE_CHECKING:
    import trimesh

    from core.explore.scrub import FrameLattice, TrajectoryGrids
    from core.shapes import Shape

ExplorerFactory = Callable[[str], ExplorerProtocol]


class ExplorerCache:
    """One explorer per category, built on first use by the injected factory (worker thread)."""

    def __init__(self, factory: ExplorerFactory) -> None:
        self._factory = factory
        self._lock = threading.Lock()
        self._explorers: dict[str, ExplorerProtocol] = {}

    def get(self, category: str) -> ExplorerProtocol:
        with self._lock:
            ex = self._explorers.get(category)
        if ex is None:
            ex = self._factory(category)
            with self._lock:
                ex = self._explorers.setdefault(category, ex)
        return ex

    def loaded(self, category: str) -> bool:
        """Whether the category's explorer is made already (a start need not wait on its load)."""
        with self._lock:
            return category in self._explorers

    def clear(self) -> None:
        with self._lock:
            self._explorers.clear()


class Cancelled(Exception):
    """The user cancelled the start (the engine's ExploreCancelled, whatever its class)."""


# --- thumbnails ---------------------------------------------------------------------------


def shaded_thumbnail(mesh: trimesh.Trimesh, size: int, category: str | None) -> np.ndarray:
    """A small shaded picture of a mesh, (size, size, 3) uint8 (a blank one when empty)."""
    from core.sketch import ShadedStyle, render_shaded

    if len(mesh.faces) == 0:
        return np.broadcast_to(np.array(ShadedStyle().background, np.uint8), (size, size, 3)).copy()
    return render_shaded(mesh, size=size, category=category)


def sketch_thumbnail(shape: Shape, size: int) -> np.ndarray:
    """A small rendered sketch of a Shape, (size, size) uint8: the browser's thumbnails."""
    from core.sketch import render_sketch

    return render_sketch(shape, size=size)


def print_sketch(started: Started | None, edits: tuple, sketch: np.ndarray, size: int) -> np.ndarray:
    """The edited sketch at ``size`` px for export: the input rendered again at that size with the
    canvas's edits replayed on it (:func:`app.sketch_edits.replay`); without a started input,
    ``sketch`` scaled up."""
    from app.sketch_edits import replay, scaled
    from core.shapes import Shape
    from core.sketch import render_sketch

    if started is None:
        return scaled(sketch, size)
    shown = started.obj if isinstance(started.obj, Shape) else started.start.input_mesh
    rendered = render_sketch(shown, size=size, category=started.category)
    return replay(edits, rendered, sketch.shape[0])


def display_ready(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Compute a decoded mesh's vertex normals here, on the worker (trimesh caches them on
    the mesh), so that the viewport's smooth shading costs the GUI thread nothing."""
    if len(mesh.faces):
        mesh.vertex_normals  # noqa: B018  (computed and cached)
    return mesh


# --- records ------------------------------------------------------------------------------


@dataclass(frozen=True)
class EngineInfo:
    """What the GUI needs to know about an explorer, fetched on the worker thread."""

    category: str
    attributes: tuple[str, ...]
    alpha_ranges: Mapping[str, tuple[float, float]]
    default_alphas: Mapping[str, float]


def engine_info(ex: ExplorerProtocol) -> EngineInfo:
    ranges = {m: ex.alpha_range(m) for m in MODES}
    return EngineInfo(
        category=ex.category,
        attributes=tuple(ex.attributes),
        alpha_ranges={m: (float(lo), float(hi)) for m, (lo, hi) in ranges.items()},
        default_alphas={m: float(ex.default_alpha(m)) for m in MODES},
    )


@dataclass(frozen=True)
class Demos:
    category: str
    shapes: list[Shape]
    thumbnails: list[np.ndarray]  # of the first shapes (all, or as many as asked for)
    engine_loaded: bool  # False: listed from the bundle's manifest, the engine still to load


DemoListing = Callable[[str, int], "list[Shape] | None"]  # (category, n) -> demos without the engine, or None


def demos_job(
    cache: ExplorerCache, category: str, n: int, thumb_size: int, first: int | None = None, listing: DemoListing | None = None
) -> Demos:
    """The category's demo shapes and the thumbnails of the first ``first`` of them (all when
    None; the window draws the rest with :func:`thumbnails_job`): from ``listing`` where it
    has them (the engine not loaded), else from the category's explorer (loading it)."""
    shapes = listing(category, n) if listing is not None else None
    loaded = shapes is None
    if shapes is None:
        shapes = list(cache.get(category).demo_shapes(n))
    thumbs = [sketch_thumbnail(s, thumb_size) for s in (shapes if first is None else shapes[:first])]
    return Demos(category, shapes, thumbs, loaded)


def load_engine_job(cache: ExplorerCache, category: str) -> str:
    """Load the category's explorer (torch, the bundle), so that the first start does not wait on it."""
    cache.get(category)
    return category


@dataclass(frozen=True)
class Thumbnails:
    category: str
    start: int  # index of the first shape drawn
    images: list[np.ndarray]


def thumbnails_job(category: str, shapes: list[Shape], start: int, size: int) -> Thumbnails:
    """Sketch thumbnails of ``shapes`` (no explorer call)."""
    return Thumbnails(category, start, [sketch_thumbnail(s, size) for s in shapes])


@dataclass(frozen=True)
class LoadedMesh:
    path: Path
    up: str
    mesh: trimesh.Trimesh  # normalised
    guesses: Mapping[str, float]  # category -> probability
    category: str  # the best guess (or the category asked for)


def load_mesh_job(cache: ExplorerCache, path: Path, up: str, guess_with: str, category: str | None = None) -> LoadedMesh:
    """Load a mesh file; unless ``category`` is given, guess it from the mesh's sketch."""
    from core.shapes.mesh import load_mesh

    mesh = load_mesh(path, up=up)
    up = str(mesh.metadata.get("up", up))  # "auto" resolved: the session keeps the axis used
    if category is not None:
        return LoadedMesh(Path(path), up, mesh, {category: 1.0}, category)
    ex = cache.get(guess_with)
    guesses = {str(k): float(v) for k, v in ex.guess_mesh_category(mesh).items()}
    best = max(guesses, key=lambda c: guesses[c]) if guesses else guess_with
    return LoadedMesh(Path(path), up, mesh, guesses, best)


def preview_sketch_job(shape: Shape) -> np.ndarray:
    """The sketch a start of ``shape`` shows (``core.explore.start``: the renderer at its 256 px),
    made without the engine, to show while it loads."""
    from core.sketch import render_sketch

    return render_sketch(shape, size=256, category=shape.category)


def preview_mesh_job(shape: Shape) -> trimesh.Trimesh:
    """The mesh a start of ``shape`` shows for its input (the same marching cubes at 128³), made
    without the engine, to show while it loads."""
    from core.shapes.mesh import shape_mesh

    return display_ready(shape_mesh(shape, 128))


@dataclass(frozen=True)
class Started:
    category: str
    obj: Shape | trimesh.Trimesh  # what was explored
    start: StartResult
    explorer: ExplorerProtocol
    info: EngineInfo


def start_job(
    cache: ExplorerCache,
    category: str,
    obj: Shape | trimesh.Trimesh,
    progress: Callable[[int, int, float], None],
    cancel: threading.Event,
) -> Started:
    ex = cache.get(category)
    info = engine_info(ex)
    if cancel.is_set():
        raise Cancelled()
    try:
        start = ex.start(obj, progress=progress, cancel=cancel, fit_later=True)  # shown before its fit: finish_start_job
    except Exception:
        if cancel.is_set():  # ExploreCancelled, or anything the cancel caused
            raise Cancelled() from None
        raise
    display_ready(start.reconstruction)
    return Started(category, obj, start, ex, info)


def finish_start_job(started: Started, cancel: threading.Event) -> Started:
    """The shown start's fit (the input fitted through D_S) and the figures that read it; nothing
    when another input was asked for since (``cancel``)."""
    if cancel.is_set():
        return started
    return dataclasses.replace(started, start=started.explorer.finish_start(started.start))


# --- directions and meshes ----------------------------------------------------------------


def apply_whole_shape(explorer: object, on: bool) -> None:
    """Tell the engine which results to make (the real engine's ``set_whole_shape``; a stand-in may lack it)."""
    setter = getattr(explorer, "set_whole_shape", None)
    if callable(setter):
        setter(on)


@dataclass(frozen=True)
class Explored:
    """A direction and the mesh at one alpha along it."""

    spec: DirectionSpec
    direction: Direction
    alpha: float
    resolution: str
    mesh: trimesh.Trimesh


def direction_job(ex: ExplorerProtocol, start: StartResult, spec: DirectionSpec, alpha: float, resolution: str) -> Explored:
    d = ex.direction(spec, start)
    mesh = display_ready(ex.mesh_at(start, d, float(alpha), resolution=resolution))
    return Explored(spec, d, float(alpha), resolution, mesh)


def warm_text_job(ex: ExplorerProtocol) -> None:
    """Load the text encoder ahead of the first text direction: the embedded backend loads
    it on first use (about 2 s), so the window asks for it when the user opens text mode.
    (The VL backend is the engine's own business, not part of the contract: looked up.)"""
    tower = getattr(getattr(ex, "vl", None), "text_tower", None)
    load = getattr(tower, "load", None)
    if callable(load):
        load()


@dataclass(frozen=True)
class MeshAt:
    direction: Direction
    alpha: float
    resolution: str
    mesh: trimesh.Trimesh


def mesh_job(ex: ExplorerProtocol, start: StartResult, direction: Direction, alpha: float, resolution: str) -> MeshAt:
    mesh = display_ready(ex.mesh_at(start, direction, float(alpha), resolution=resolution))
    return MeshAt(direction, float(alpha), resolution, mesh)


def exact_grid(ex: ExplorerProtocol, start: StartResult, direction: Direction, alpha: float) -> tuple[np.ndarray, dict]:
    """The exact preview grid at ``alpha`` (what ``mesh_at`` meshes) and the metadata its mesh
    would carry (the changed share, the loose pieces dropped, ...: empty for a whole-shape decode)."""
    result_at = getattr(ex, "result_at", None)
    if callable(result_at):
        try:
            grid, info = result_at(start, direction, float(alpha), "preview")
        except ExploreError:  # decoded whole (no input field, or the whole-shape setting): no composition to tell of
            pass
        else:
            return grid, {k: v for k, v in info.items() if k != "weights"}
    grid_at = getattr(ex, "grid_at")  # noqa: B009  (the engine's, not part of the contract: scrubbing needs it)
    return grid_at(start, direction, float(alpha), "preview"), {}


def exact_frame_job(
    ex: ExplorerProtocol, start: StartResult, direction: Direction, alpha: float, frames: FrameLattice
) -> trimesh.Trimesh | None:
    """The exact frame at frame α ``alpha``: the exact grid meshed as a frame, its display data
    made, its decode's metadata (None: the trajectory was dropped meanwhile)."""
    from app.frames import prebuild

    if frames.closed:
        return None
    grid, meta = exact_grid(ex, start, direction, alpha)
    if frames.closed:
        return None
    return prebuild(_frame(grid, {**meta, "blended": False}))


def _blended_frame(grids: TrajectoryGrids, alpha: float) -> trimesh.Trimesh | None:
    """The grids decoded ahead blended at ``alpha`` and meshed by :func:`app.frames.frame_mesh`,
    marked ``blended`` between lattice points (at one it is the exact grid: its decode's
    metadata instead); None: the grids were dropped meanwhile."""
    grid = grids.blend(float(alpha))
    return None if grid is None else _frame(grid, grids.frame_meta(float(alpha)))


def _frame(grid: np.ndarray, meta: Mapping) -> trimesh.Trimesh:
    """``grid`` meshed as a frame (:func:`app.frames.frame_mesh`), ``meta`` in its metadata."""
    from app.frames import frame_mesh  # VTK: loaded with the first frame, on the worker that makes it

    mesh = frame_mesh(grid)
    mesh.metadata.update(meta)
    return mesh


def frame_job(grids: TrajectoryGrids, direction: Direction, alpha: float) -> MeshAt | None:
    """A preview frame at ``alpha`` blended on demand (None: the grids were dropped meanwhile)."""
    mesh = _blended_frame(grids, alpha)
    return None if mesh is None else MeshAt(direction, float(alpha), "preview", mesh)


def frame_ahead_job(frames: FrameLattice, alpha: float) -> trimesh.Trimesh | None:
    """The frame at frame α ``alpha`` meshed ahead of the hand, its display data made too (None:
    its grids were dropped meanwhile)."""
    from app.frames import prebuild

    mesh = _blended_frame(frames.grids, alpha)
    return None if mesh is None else prebuild(mesh)


@dataclass(frozen=True)
class Compared:
    """The difference colours of ``mesh`` (the result compared) against the input."""

    mesh: trimesh.Trimesh
    added: np.ndarray
    removed: np.ndarray
    added_fraction: float
    removed_fraction: float


def difference_job(input_mesh: trimesh.Trimesh, result_mesh: trimesh.Trimesh) -> Compared:
    from core.explore.difference import difference

    d = difference(input_mesh, result_mesh)
    return Compared(result_mesh, d.added, d.removed, d.added_fraction, d.removed_fraction)


@dataclass(frozen=True)
class Candidates:
    direction: Direction
    items: list[Candidate]
    thumbnails: list[np.ndarray]
    auto_index: int | None = None  # the automatic choice, for sketches
    auto_alpha: float | None = None
    spec: DirectionSpec | None = None  # set when the job also (re)made the direction


def _thumbs(items: list[Candidate], size: int, category: str) -> list[np.ndarray]:
    for c in items:  # a picked candidate is shown in the viewport
        display_ready(c.mesh)
    return [shaded_thumbnail(c.mesh, size, category) for c in items]


def candidates_job(ex: ExplorerProtocol, start: StartResult, direction: Direction, n: int, thumb_size: int) -> Candidates:
    items = list(ex.candidates(start, direction, n=n, resolution="preview"))
    return Candidates(direction, items, _thumbs(items, thumb_size, ex.category))


def auto_alpha_job(ex: ExplorerProtocol, start: StartResult, spec: DirectionSpec, n: int, thumb_size: int) -> Candidates:
    """Sketch mode: the direction of the current edit, then the candidate closest to it."""
    if spec.sketch is None:
        raise ValueError("automatic α needs the edited sketch")
    d = ex.direction(spec, start)
    auto = ex.auto_alpha(start, d, spec.sketch, n=n)
    items = list(auto.candidates)
    return Candidates(d, items, _thumbs(items, thumb_size, ex.category), int(auto.index), float(auto.alpha), spec)
