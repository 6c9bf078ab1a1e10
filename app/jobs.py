"""The engine calls the window makes, as plain functions that run on the worker thread.

Each job takes what it needs as arguments (the explorer, the start result, the
direction), calls ``core.explore`` through the ``Explorer`` interface (core/explore/api.md)
and returns a small result record. Nothing here touches Qt or VTK; the window posts these
functions to :class:`app.workers.EngineQueue` and receives the records on the GUI thread.
The GUI thread never calls an Explorer method itself, not even a cheap one: the engine
takes one caller at a time.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

MODES = ("attribute", "text", "sketch")
Explorer = Any  # core.explore.Explorer (duck-typed: the app codes against api.md, not the class)


class ExplorerCache:
    """One explorer per category, built on first use by the injected factory (worker thread)."""

    def __init__(self, factory: Callable[[str], Explorer]) -> None:
        self._factory = factory
        self._lock = threading.Lock()
        self._explorers: dict[str, Explorer] = {}

    def get(self, category: str) -> Explorer:
        with self._lock:
            ex = self._explorers.get(category)
        if ex is None:
            ex = self._factory(category)
            with self._lock:
                ex = self._explorers.setdefault(category, ex)
        return ex

    def clear(self) -> None:
        with self._lock:
            self._explorers.clear()


class Cancelled(Exception):
    """The user cancelled the start (the engine's ExploreCancelled, whatever its class)."""


# --- thumbnails ---------------------------------------------------------------------------


def shaded_thumbnail(mesh: Any, size: int, category: str | None) -> np.ndarray:
    """A small shaded picture of a mesh or Shape, (size, size, 3) uint8 (a blank one when empty)."""
    from core.sketch import ShadedStyle, render_shaded

    faces = getattr(mesh, "faces", None)
    if faces is not None and len(faces) == 0:
        return np.broadcast_to(np.array(ShadedStyle().background, np.uint8), (size, size, 3)).copy()
    return render_shaded(mesh, size=size, category=category)


def sketch_thumbnail(shape: Any, size: int) -> np.ndarray:
    """A small rendered sketch of a Shape, (size, size) uint8: the browser's thumbnails."""
    from core.sketch import render_sketch

    return render_sketch(shape, size=size)


def display_ready(mesh: Any) -> Any:
    """Compute a decoded mesh's vertex normals here, on the worker (trimesh caches them on
    the mesh), so that the viewport's smooth shading costs the GUI thread nothing."""
    faces = getattr(mesh, "faces", None)
    if faces is not None and len(faces) and hasattr(mesh, "vertex_normals"):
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


def engine_info(ex: Explorer) -> EngineInfo:
    return EngineInfo(
        category=str(ex.category),
        attributes=tuple(ex.attributes),
        alpha_ranges={m: tuple(float(v) for v in ex.alpha_range(m)) for m in MODES},
        default_alphas={m: float(ex.default_alpha(m)) for m in MODES},
    )


@dataclass(frozen=True)
class Demos:
    category: str
    shapes: list[Any]
    thumbnails: list[np.ndarray]  # of the first shapes (all, or as many as asked for)
    info: EngineInfo


def demos_job(cache: ExplorerCache, category: str, n: int, thumb_size: int, first: int | None = None) -> Demos:
    """The category's demo shapes (loading its explorer) and the thumbnails of the first
    ``first`` of them (all when None; the window draws the rest with :func:`thumbnails_job`)."""
    ex = cache.get(category)
    shapes = list(ex.demo_shapes(n))
    thumbs = [sketch_thumbnail(s, thumb_size) for s in (shapes if first is None else shapes[:first])]
    return Demos(category, shapes, thumbs, engine_info(ex))


@dataclass(frozen=True)
class Thumbnails:
    category: str
    start: int  # index of the first shape drawn
    images: list[np.ndarray]


def thumbnails_job(category: str, shapes: list[Any], start: int, size: int) -> Thumbnails:
    """Sketch thumbnails of ``shapes`` (no explorer call)."""
    return Thumbnails(category, start, [sketch_thumbnail(s, size) for s in shapes])


@dataclass(frozen=True)
class LoadedMesh:
    path: Path
    up: str
    mesh: Any  # trimesh.Trimesh, normalised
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
    guesses = {str(k): float(v) for k, v in ex.guess_category(ex.render_sketch(mesh)).items()}
    best = max(guesses, key=guesses.get) if guesses else guess_with
    return LoadedMesh(Path(path), up, mesh, guesses, best)


@dataclass(frozen=True)
class Started:
    category: str
    obj: Any  # the Shape or trimesh that was explored
    start: Any  # StartResult
    explorer: Explorer
    info: EngineInfo


def start_job(
    cache: ExplorerCache,
    category: str,
    obj: Any,
    progress: Callable[[int, int, float], None],
    cancel: threading.Event,
) -> Started:
    ex = cache.get(category)
    info = engine_info(ex)
    if cancel.is_set():
        raise Cancelled()
    try:
        start = ex.start(obj, progress=progress, cancel=cancel)
    except Exception:
        if cancel.is_set():  # ExploreCancelled, or anything the cancel caused
            raise Cancelled() from None
        raise
    display_ready(start.reconstruction)
    return Started(category, obj, start, ex, info)


# --- directions and meshes ----------------------------------------------------------------


@dataclass(frozen=True)
class DirectionSpec:
    """What the user asked for in one mode, as plain data (compared to skip repeats)."""

    mode: str
    weights: Mapping[str, float] = field(default_factory=dict)  # attribute mode
    target: str = ""  # text mode
    source: str = ""
    sketch: np.ndarray | None = field(default=None, repr=False, compare=False)  # sketch mode


@dataclass(frozen=True)
class Explored:
    """A direction and the mesh at one alpha along it."""

    spec: DirectionSpec
    direction: Any  # Direction
    alpha: float
    resolution: str
    mesh: Any


def make_direction(ex: Explorer, start: Any, spec: DirectionSpec) -> Any:
    if spec.mode == "attribute":
        return ex.attribute_direction(dict(spec.weights))
    if spec.mode == "text":
        return ex.text_direction(target=spec.target, source=spec.source or None)
    if spec.mode == "sketch":
        return ex.sketch_direction(start, spec.sketch)
    raise ValueError(f"unknown mode {spec.mode!r}")


def direction_job(ex: Explorer, start: Any, spec: DirectionSpec, alpha: float, resolution: str) -> Explored:
    d = make_direction(ex, start, spec)
    mesh = display_ready(ex.mesh_at(start, d, float(alpha), resolution=resolution))
    return Explored(spec, d, float(alpha), resolution, mesh)


def warm_text_job(ex: Explorer) -> None:
    """Load the text encoder ahead of the first text direction: the embedded backend loads
    it on first use (about 2 s), so the window asks for it when the user opens text mode."""
    tower = getattr(getattr(ex, "vl", None), "text_tower", None)
    load = getattr(tower, "load", None)
    if callable(load):
        load()


@dataclass(frozen=True)
class MeshAt:
    direction: Any
    alpha: float
    resolution: str
    mesh: Any


def mesh_job(ex: Explorer, start: Any, direction: Any, alpha: float, resolution: str) -> MeshAt:
    mesh = display_ready(ex.mesh_at(start, direction, float(alpha), resolution=resolution))
    return MeshAt(direction, float(alpha), resolution, mesh)


@dataclass(frozen=True)
class Candidates:
    direction: Any
    items: list[Any]  # Candidate(alpha, mesh, code)
    thumbnails: list[np.ndarray]
    auto_index: int | None = None  # the automatic choice, for sketches
    auto_alpha: float | None = None
    spec: DirectionSpec | None = None  # set when the job also (re)made the direction


def _thumbs(items: list[Any], size: int, category: str) -> list[np.ndarray]:
    for c in items:  # a picked candidate is shown in the viewport
        display_ready(c.mesh)
    return [shaded_thumbnail(c.mesh, size, category) for c in items]


def candidates_job(ex: Explorer, start: Any, direction: Any, n: int, thumb_size: int) -> Candidates:
    items = list(ex.candidates(start, direction, n=n, resolution="preview"))
    return Candidates(direction, items, _thumbs(items, thumb_size, ex.category))


def auto_alpha_job(ex: Explorer, start: Any, spec: DirectionSpec, n: int, thumb_size: int) -> Candidates:
    """Sketch mode: the direction of the current edit, then the candidate closest to it."""
    d = make_direction(ex, start, spec)
    auto = ex.auto_alpha(start, d, spec.sketch, n=n)
    items = list(auto.candidates)
    index = getattr(auto, "index", None)  # not in api.md's AutoAlpha: fall back to the nearest alpha
    if index is None and items:
        alphas = np.array([c.alpha for c in items], dtype=float)
        index = int(np.argmin(np.abs(alphas - float(auto.alpha))))
    index = int(index) if index is not None else None
    return Candidates(d, items, _thumbs(items, thumb_size, ex.category), index, float(auto.alpha), spec)
