"""Render any shape to a sketch (the paper's I = sketch(S)) or a shaded picture, one or a batch.

``render_sketch`` accepts what the rest of the engine holds: a ``trimesh.Trimesh`` (or
``Scene``), a signed-distance grid (3D array, negative inside, sampled on
``np.linspace(-0.5, 0.5, R)`` per axis and indexed [x, y, z]), a ``(vertices, faces)``
pair, or a procedural :class:`core.shapes.Shape` (anything with ``primitives``, drawn
from ``core.shapes.primitive_mesh``). Output: a (size, size) uint8 image, paper 255, ink 0.

Bad input never kills a batch: an empty mesh, an SDF grid with no surface, NaN vertices
or a shape out of view give a blank sketch and an :class:`EmptySketchWarning` (partly
bad input: a :class:`SketchWarning` and a sketch of the rest). Wrong types raise
``TypeError``.
"""

from __future__ import annotations

import math
import multiprocessing
import sys
import warnings
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from core.sketch.errors import EmptySketchWarning, SketchWarning
from core.sketch.lines import sketch_from_raster
from core.sketch.memory import keep_freed_memory
from core.sketch.raster import Raster, ShadingNormals, prepare_mesh, rasterize, signed_volume, vertex_normals
from core.sketch.style import DEFAULT_STYLE, ShadedStyle, SketchStyle
from core.sketch.views import View, canonical_view

UNIT_HALF = 0.5  # the unit cube is [-0.5, 0.5]^3
FIT_EXTENT = 0.9  # longest side after normalize=True, as in the shape world
FIT_TOLERANCE = 0.05  # how far a mesh may stick out of the unit cube before auto-fitting
CHUNKS_PER_WORKER = 8  # jobs go out in this many chunks per worker: few round trips, balanced ends
POOL_MIN_JOBS = 64  # spawning workers costs ~1.5 s, the time of ~150 sketches: smaller batches run here


@dataclass
class MeshInput:
    """A renderable mesh: arrays, shading normals, and the category if the input knew it."""

    vertices: np.ndarray
    faces: np.ndarray
    normals: ShadingNormals | None
    category: str | None
    problem: str | None = None  # why it is empty, if it is
    closed: bool = False  # closed and outward-wound: back faces may be culled


def _blank(size: int, style: SketchStyle) -> np.ndarray:
    return np.full((size, size), style.paper, np.uint8)


def _sdf_mesh(grid: np.ndarray) -> MeshInput:
    """Marching cubes at level 0 on an SDF grid over the unit cube, padded so it closes."""
    from skimage.measure import marching_cubes

    grid = np.asarray(grid)
    if not np.issubdtype(grid.dtype, np.floating):
        raise TypeError(f"an SDF grid must hold floating-point distances, got dtype {grid.dtype} (an image?)")
    grid = grid.astype(np.float32, copy=False)
    if grid.ndim != 3 or min(grid.shape) < 2:
        raise ValueError(f"an SDF grid needs at least 2 samples per axis, got shape {grid.shape}")
    bad = ~np.isfinite(grid)
    problem = None
    if bad.any():
        warnings.warn(
            f"SDF grid has {int(bad.sum())} non-finite values; treating them as outside",
            SketchWarning,
            stacklevel=4,
        )
        finite = np.abs(grid[~bad])
        grid = np.where(bad, np.float32(finite.max() if finite.size else 1.0), grid)
    if not (grid <= 0).any():
        problem = "SDF grid has no inside (no value <= 0): no surface to draw"
        return MeshInput(np.zeros((0, 3)), np.zeros((0, 3), np.int64), None, None, problem)
    spacing = np.array([2 * UNIT_HALF / (n - 1) for n in grid.shape])
    outside = np.float32(max(float(grid.max()), float(spacing.max())))
    padded = np.pad(grid, 1, mode="constant", constant_values=outside)
    verts, faces, normals, _ = marching_cubes(padded, 0.0, spacing=tuple(spacing), allow_degenerate=False)
    verts = verts - UNIT_HALF - spacing  # the pad moved the origin one cell out
    faces = faces.astype(np.int64)
    if signed_volume(verts, faces) < 0:  # wind outwards whatever skimage's convention
        faces = faces[:, ::-1]
    return MeshInput(verts, faces, vertex_normals(normals, faces), None, closed=True)


def _clean(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, str | None]:
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or (faces.size and (faces.ndim != 2 or faces.shape[1] != 3)):
        raise ValueError(f"mesh arrays must be (V, 3) vertices and (F, 3) faces, got {vertices.shape} and {faces.shape}")
    faces = faces.reshape(-1, 3).astype(np.int64)
    if len(faces) == 0:
        return vertices, faces, "mesh has no faces"
    if faces.min() < 0 or faces.max() >= len(vertices):
        in_range = ((faces >= 0) & (faces < len(vertices))).all(axis=1)
        warnings.warn(f"dropped {int((~in_range).sum())} faces with out-of-range vertex indices", SketchWarning, stacklevel=4)
        faces = faces[in_range]
    if not np.isfinite(vertices.sum()):  # one reduction: NaN or inf anywhere
        finite = np.isfinite(vertices).all(axis=1)
        usable = finite[faces].all(axis=1)
        if usable.any() and not usable.all():
            warnings.warn(f"dropped {int((~usable).sum())} faces with non-finite vertices", SketchWarning, stacklevel=4)
        faces = faces[usable]
        vertices = np.where(finite[:, None], vertices, 0.0)
        if len(faces) == 0:
            return vertices, faces, "mesh has only non-finite (NaN/inf) vertices"
    if len(faces) == 0:
        return vertices, faces, "mesh has no valid faces"
    return vertices, faces, None


def _fit(vertices: np.ndarray, faces: np.ndarray, normalize: bool | None) -> np.ndarray:
    """Centre and scale into the unit cube when asked (or, for None, when it sticks out)."""
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)  # unused vertices are rare; NaNs were zeroed
    if normalize is None:
        normalize = bool((lo < -UNIT_HALF - FIT_TOLERANCE).any() or (hi > UNIT_HALF + FIT_TOLERANCE).any())
    if not normalize:
        return vertices
    extent = float((hi - lo).max())
    if extent <= 0:
        return vertices - (lo + hi) / 2
    return (vertices - (lo + hi) / 2) * (FIT_EXTENT / extent)


def as_mesh(obj: Any, style: SketchStyle = DEFAULT_STYLE, normalize: bool | None = None) -> MeshInput:
    """Turn any accepted input into arrays the rasteriser takes (see the module docstring)."""
    import trimesh

    category = None
    trusted = False  # generated meshes are closed and outward-wound by construction
    # Duck-typed on the class, so a Shape's lazily built primitives are not built just to ask.
    if hasattr(type(obj), "primitives") and not isinstance(obj, (np.ndarray, trimesh.Trimesh)):
        from core.shapes import primitive_mesh

        category = getattr(obj, "category", None)
        obj = primitive_mesh(obj)
        trusted = True
    if isinstance(obj, trimesh.Scene):
        obj = obj.to_geometry() if len(obj.geometry) else trimesh.Trimesh()
        if not isinstance(obj, trimesh.Trimesh):
            raise TypeError(f"the scene holds {type(obj).__name__}, not triangles: nothing to sketch")
    vertices: np.ndarray
    faces: np.ndarray
    if isinstance(obj, trimesh.Trimesh):
        vertices, faces = obj.vertices, obj.faces
    elif isinstance(obj, tuple) and len(obj) == 2:
        vertices, faces = obj
    elif _is_grid(obj):
        mesh = _sdf_mesh(obj.detach().cpu().numpy() if hasattr(obj, "detach") else np.asarray(obj))
        if mesh.problem is None and normalize:
            mesh.vertices = _fit(mesh.vertices, mesh.faces, True)
        return mesh
    else:
        raise TypeError(
            "render_sketch takes a trimesh.Trimesh or Scene, an SDF grid (3D numpy array), a "
            f"(vertices, faces) pair or a core.shapes Shape, got {type(obj).__name__}"
        )
    vertices, faces, problem = _clean(vertices, faces)
    if problem:
        return MeshInput(vertices, faces, None, category, problem)
    vertices = _fit(vertices, faces, normalize)
    normals, closed = prepare_mesh(vertices, faces, style.smooth_deg, check_closed=not trusted)
    return MeshInput(vertices, faces, normals, category, closed=closed or trusted)


def _is_grid(obj: Any) -> bool:
    if isinstance(obj, np.ndarray):
        return obj.ndim == 3
    torch = sys.modules.get("torch")  # a tensor implies torch is loaded; never import it here
    return torch is not None and isinstance(obj, torch.Tensor) and obj.dim() == 3


def _resolve(view: View | None, category: str | None, mesh: MeshInput) -> View:
    if view is not None:
        if not isinstance(view, View):
            raise TypeError(f"view must be a core.sketch.View, got {type(view).__name__}")
        return view
    return canonical_view(category if category is not None else mesh.category)


def _check_size(size: int) -> int:
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)):
        raise TypeError(f"size must be an int number of pixels, got {type(size).__name__}")
    if size < 16:
        raise ValueError(f"size must be at least 16 px, got {size}")
    return int(size)


def _rasterize_input(obj, view, size, supersample, category, normalize, style, what: str) -> Raster | None:
    """Mesh the input, pick its view and rasterise it; None (with a warning) when there is
    nothing to draw. Shared by :func:`render_sketch` and :func:`render_shaded`."""
    mesh = as_mesh(obj, style, normalize)
    view = _resolve(view, category, mesh)
    if mesh.problem:
        warnings.warn(f"{mesh.problem}; returning a blank {what}", EmptySketchWarning, stacklevel=3)
        return None
    return rasterize(mesh.vertices, mesh.faces, view, size * supersample, mesh.normals, mesh.closed)


def render_sketch(
    obj: Any,
    view: View | None = None,
    size: int = 256,
    style: SketchStyle | None = None,
    category: str | None = None,
    *,
    normalize: bool | None = None,
) -> np.ndarray:
    """The sketch of a shape: (size, size) uint8, paper 255, ink 0; deterministic.

    Parameters
    ----------
    obj
        Mesh, SDF grid, (vertices, faces) pair or procedural Shape (module docstring).
    view
        Camera; default: the canonical view of ``category`` (or of the Shape's own
        category), the default three-quarter view when no category is known.
    size
        Side of the square image in pixels.
    style
        Line style; :data:`core.sketch.style.DEFAULT_STYLE` when None.
    normalize
        Fit the mesh into the unit cube (centred, longest side 0.9). ``None``: only when it
        sticks out of the cube by more than 5% (a raw file in centimetres). Shapes and
        SDF grids are already in unit-cube coordinates.
    """
    style = style or DEFAULT_STYLE
    if not isinstance(style, SketchStyle):
        raise TypeError(f"style must be a SketchStyle, got {type(style).__name__}")
    size = _check_size(size)
    keep_freed_memory()
    raster = _rasterize_input(obj, view, size, style.supersample, category, normalize, style, "sketch")
    if raster is None:
        return _blank(size, style)
    if not raster.mask.any():
        warnings.warn("the shape is entirely out of view; returning a blank sketch", EmptySketchWarning, stacklevel=2)
        return _blank(size, style)
    return sketch_from_raster(raster, size, style)


def render_shaded(
    obj: Any,
    view: View | None = None,
    size: int = 256,
    shading: ShadedStyle | None = None,
    category: str | None = None,
    *,
    normalize: bool | None = None,
) -> np.ndarray:
    """A shaded picture (size, size, 3) uint8: Lambert plus ambient on a light background.

    For contact sheets and the app's thumbnails; takes the same inputs as
    :func:`render_sketch`, anti-aliased by supersampling.
    """
    shading = shading or ShadedStyle()
    size = _check_size(size)
    background = np.array(shading.background, np.float32)
    raster = _rasterize_input(obj, view, size, shading.supersample, category, normalize, DEFAULT_STYLE, "picture")
    if raster is None:
        return np.broadcast_to(background.astype(np.uint8), (size, size, 3)).copy()
    light = np.asarray(shading.light, np.float64)
    light = light / np.linalg.norm(light)
    lambert = np.clip(raster.normal @ light.astype(np.float32), 0.0, 1.0)
    intensity = shading.ambient + shading.diffuse * lambert
    colour = np.array(shading.colour, np.float32)
    img = np.where(raster.mask[..., None], colour * intensity[..., None], background)
    img = cv2.resize(img, (size, size), interpolation=cv2.INTER_AREA)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


# --- batches -----------------------------------------------------------------------------


def _init_worker() -> None:
    """One thread per worker process: the pool already uses every core."""
    cv2.setNumThreads(1)


def _render_job(job: tuple) -> tuple[np.ndarray, list[tuple[str, type]]]:
    obj, view, size, style, category, normalize = job
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        img = render_sketch(obj, view, size, style, category, normalize=normalize)
    return img, [(str(w.message), w.category) for w in caught]


def render_sketches(
    objs: Sequence[Any],
    view: View | Sequence[View] | None = None,
    size: int = 256,
    style: SketchStyle | None = None,
    category: str | None = None,
    *,
    workers: int = 2,
    normalize: bool | None = None,
    chunksize: int | None = None,
) -> np.ndarray:
    """Sketches of many shapes, (N, size, size) uint8 in input order, same pixels as one by one.

    ``view`` is one view for all, one per object, or None (each object's canonical
    view). ``workers`` > 1 renders in that many spawned processes (one per core is
    right; each runs single-threaded) once there are ``POOL_MIN_JOBS`` objects or more.
    Warnings are re-issued here, prefixed with the object's index.
    """
    objs = list(objs)
    n = len(objs)
    if isinstance(view, View) or view is None:
        views = [view] * n
    else:
        views = list(view)
        if len(views) != n:
            raise ValueError(f"got {len(views)} views for {n} objects")
    size = _check_size(size)
    jobs = [(o, v, size, style, category, normalize) for o, v in zip(objs, views, strict=True)]
    out = np.empty((n, size, size), np.uint8)
    workers = max(1, int(workers))
    if workers == 1 or n < max(POOL_MIN_JOBS, 2 * workers):
        results = map(_render_job, jobs)
        _collect(results, out)
        return out
    chunksize = chunksize or max(1, math.ceil(n / (workers * CHUNKS_PER_WORKER)))
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker) as pool:
        _collect(pool.map(_render_job, jobs, chunksize=chunksize), out)
    return out


def _collect(results, out: np.ndarray) -> None:
    for i, (img, caught) in enumerate(results):
        out[i] = img
        for message, category in caught:
            warnings.warn(f"sketch {i}: {message}", category, stacklevel=3)
