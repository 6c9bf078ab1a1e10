"""Meshes in and out of the shape world: SDF grid -> marching cubes, export, and real files in.

Real meshes (the user's OBJ/PLY/STL/OFF/GLB files, ShapeNet folders) are loaded with
trimesh, checked, normalised into the unit cube like the procedural shapes and stood up
(the file's up axis, given or guessed); :mod:`core.shapes.mesh_sdf` turns them into SDF grids.
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from core.errors import MeshLoadError
from core.shapes.facing import quarter_turn
from core.shapes.mesh_budget import check_declared_sizes
from core.shapes.world import FIT_EXTENT, Shape, sdf_grid

if TYPE_CHECKING:  # trimesh (and scipy with it) is imported where used: the window opens sooner
    import trimesh

MESH_FORMATS = ("obj", "ply", "stl", "off", "glb")
MAX_FACES = 1_000_000  # a 1 M-face file loads and grids in about 15 s and 1 GB; 2 M took 30 s and 2 GB
MAX_FILE_BYTES = 512 * 1024 * 1024
UP_AXES = ("y", "z", "x", "-y", "-z", "-x")
UP_CHOICES = ("auto", *UP_AXES)  # "auto": guess_up_axis picks one


def grid_to_mesh(grid: np.ndarray, level: float = 0.0) -> trimesh.Trimesh:
    """Marching cubes (scikit-image) of an SDF grid sampled on ``grid_axis``, in unit-cube
    coordinates; an empty mesh when the level set does not cross the grid."""
    import trimesh
    from skimage.measure import marching_cubes

    grid = np.asarray(grid, dtype=np.float32)
    if grid.ndim != 3 or min(grid.shape) < 2:
        raise ValueError(f"an SDF grid must be a 3D array of at least 2^3 samples, got shape {grid.shape}")
    if not (grid.min() < level < grid.max()):
        return trimesh.Trimesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), process=False)
    spacing = tuple(1.0 / (n - 1) for n in grid.shape)
    verts, faces, _, _ = marching_cubes(grid, level, spacing=spacing)
    return trimesh.Trimesh(verts - 0.5, faces, process=False)


def grid_mesh_with_normals(grid: np.ndarray, level: float = 0.0) -> trimesh.Trimesh:
    """:func:`grid_to_mesh` of ``grid`` with the SDF gradient as vertex normals."""
    import trimesh
    from skimage.measure import marching_cubes

    grid = np.require(grid, np.float32, ["C", "W"])  # scikit-image's memory views need a writable array
    if grid.ndim != 3 or min(grid.shape) < 2 or not (grid.min() < level < grid.max()):
        return grid_to_mesh(grid, level)  # its errors and its empty mesh
    spacing = tuple(1.0 / (n - 1) for n in grid.shape)
    verts, faces, normals, _ = marching_cubes(grid, level, spacing=spacing)
    mesh = trimesh.Trimesh(verts - 0.5, faces, process=False)
    # scikit-image's point down the gradient (into the shape); trimesh's vertex_normals is a
    # cached property with a setter, which its annotations present as a method
    mesh.vertex_normals = -normals  # type: ignore[method-assign]
    return mesh


def shape_mesh(shape: Shape, resolution: int = 128) -> trimesh.Trimesh:
    """A watertight mesh of a procedural shape (marching cubes of its SDF grid)."""
    return grid_to_mesh(sdf_grid(shape, resolution))


def export_mesh(mesh: trimesh.Trimesh, path: str | os.PathLike) -> Path:
    """Write ``mesh`` as OBJ, PLY, STL or GLB, chosen by the file's extension."""
    path = Path(path)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in ("obj", "ply", "stl", "glb", "off"):
        raise MeshLoadError(f"cannot export {path.name}: choose .obj, .ply, .stl, .off or .glb")
    path.parent.mkdir(parents=True, exist_ok=True)
    mesh.export(path, file_type=fmt)
    return path


def _up_rotation(up: str) -> np.ndarray:
    """Rotation taking the file's ``up`` axis to +y (the world's up)."""
    sign = -1.0 if up.startswith("-") else 1.0
    axis = up.lstrip("-")
    if axis == "y":
        return np.diag([1.0, sign, sign])  # -y: turn over about x
    if axis == "z":  # z-up: (x, y, z) -> (x, z, -y)
        rot = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], dtype=float)
    else:  # x-up: (x, y, z) -> (-y, x, z)
        rot = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]], dtype=float)
    return rot if sign > 0 else np.diag([1.0, -1.0, -1.0]) @ rot


def load_mesh(path: str | os.PathLike, up: str = "y", max_faces: int = MAX_FACES) -> trimesh.Trimesh:
    """Load a mesh file, check it, and normalise it into the unit cube (y up, centred,
    longest side ``FIT_EXTENT``) as the procedural shapes are.

    Raises :class:`MeshLoadError` with a message for the user for a missing file, an
    unknown format, a file trimesh cannot parse, no faces, NaN/inf vertices, a degenerate
    (zero-extent) mesh, or more than ``max_faces`` faces.
    """
    import trimesh

    path = Path(path)
    if up not in UP_CHOICES:
        raise MeshLoadError(f"unknown up axis {up!r}: choose one of {', '.join(UP_CHOICES)}")
    fmt = path.suffix.lower().lstrip(".")
    try:
        st = path.stat()
        if stat.S_ISDIR(st.st_mode):
            raise MeshLoadError(f"{path} is a folder, not a mesh file: open the OBJ, PLY, STL, OFF or GLB file inside it")
        if not stat.S_ISREG(st.st_mode):
            raise MeshLoadError(f"{path} is not a regular file (a device or a pipe?): open a mesh file")
        if fmt not in MESH_FORMATS:
            raise MeshLoadError(f"unknown mesh format '.{fmt}' for {path.name}: open an OBJ, PLY, STL, OFF or GLB file")
        size = st.st_size
        if size > MAX_FILE_BYTES:
            raise MeshLoadError(f"{path.name} is larger than {MAX_FILE_BYTES >> 20} MB; simplify it first")
        with open(path, "rb"):  # readable at all? (a permission error here, not inside a parser)
            pass
        check_declared_sizes(path, fmt, size, max_faces)
    except FileNotFoundError:
        raise MeshLoadError(f"mesh file not found: {path}") from None
    except PermissionError:
        raise MeshLoadError(f"cannot read {path}: permission denied (check the file's permissions)") from None
    except OSError as exc:  # a symlink loop, a name too long, an I/O error
        raise MeshLoadError(f"cannot read {path}: {exc.strerror or exc}") from None
    try:
        loaded = trimesh.load(path, file_type=fmt, force="mesh", process=False)
        if isinstance(loaded, trimesh.Scene):
            geoms = [g for g in loaded.dump() if isinstance(g, trimesh.Trimesh)]
            loaded = trimesh.util.concatenate(geoms) if geoms else trimesh.Trimesh()
    except MemoryError:
        raise MeshLoadError(
            f"the computer ran out of memory reading {path.name}: decimate the mesh or close other programs"
        ) from None
    except OSError as exc:
        raise MeshLoadError(f"cannot read {path}: {exc.strerror or exc}") from None
    except Exception as exc:  # trimesh raises many types for broken files
        if isinstance(exc, IndexError) and fmt in ("obj", "off", "ply"):
            raise MeshLoadError(f"{path.name} has faces that point at missing vertices: repair the file") from None
        detail = " ".join(str(exc).split())[:200] or type(exc).__name__
        raise MeshLoadError(
            f"cannot read {path.name} as {fmt.upper()}: the file is damaged, truncated or not {fmt.upper()} ({detail})"
        ) from None
    if not isinstance(loaded, trimesh.Trimesh):
        raise MeshLoadError(f"{path.name} holds no triangle mesh (only points or lines?)")
    return normalise_mesh(loaded, up=up, max_faces=max_faces, name=path.name)


def normalise_mesh(mesh: trimesh.Trimesh, up: str = "y", max_faces: int = MAX_FACES, name: str = "mesh") -> trimesh.Trimesh:
    """Check a mesh and fit it into the unit cube (see :func:`load_mesh`)."""
    import trimesh

    faces = np.asarray(mesh.faces)
    verts = np.asarray(mesh.vertices, dtype=np.float64)
    if (
        verts.ndim != 2
        or verts.shape[1] != 3
        or faces.ndim != 2
        or faces.shape[1] != 3
        or (len(faces) and not np.issubdtype(faces.dtype, np.integer))
    ):
        raise MeshLoadError(f"{name} has malformed vertex or face rows (not x y z / three corners): repair the file")
    if len(faces) == 0:
        raise MeshLoadError(f"{name} has no faces: export the object as a surface mesh")
    if len(faces) > max_faces:
        raise MeshLoadError(f"{name} has {len(faces):,} faces, more than the {max_faces:,} allowed: decimate it first")
    if not np.all(np.isfinite(verts)):
        raise MeshLoadError(f"{name} has NaN or infinite vertex coordinates: repair the file")
    if faces.min() < 0 or faces.max() >= len(verts):
        raise MeshLoadError(f"{name} has faces that point at missing vertices")
    used = verts[np.unique(faces)]
    lo, hi = used.min(axis=0), used.max(axis=0)
    with np.errstate(over="ignore", invalid="ignore"):
        extent = float(np.max(hi - lo))
    if not np.isfinite(extent):
        raise MeshLoadError(f"{name} has vertex coordinates too large to handle: rescale it")
    if not extent > 0:
        raise MeshLoadError(f"{name} is degenerate (all its faces lie on a point or a line)")
    if up == "auto":
        up = guess_up_axis(trimesh.Trimesh(verts, faces, process=False))
    rot = _up_rotation(up)
    verts = (verts - (lo / 2 + hi / 2)) @ rot.T  # halves first: lo + hi may overflow
    lo, hi = verts[np.unique(faces)].min(axis=0), verts[np.unique(faces)].max(axis=0)
    scale = FIT_EXTENT / float(np.max(hi - lo))
    verts = (verts - (lo / 2 + hi / 2)) * scale
    tri = verts[faces]
    area = 0.5 * float(np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum())
    if not area > 1e-9:  # in the fitted unit cube: every face is a point or a sliver on one line
        raise MeshLoadError(f"{name} is degenerate (all its faces lie on a point or a line)")
    out = trimesh.Trimesh(verts.astype(np.float64), faces, process=False)
    out.remove_unreferenced_vertices()
    out.metadata["up"] = up  # the file's up axis, as given or as guessed
    # back to the file's own frame and units: v_file = (v / scale + c2) @ rot + c1
    c1, c2 = (used.min(axis=0) / 2 + used.max(axis=0) / 2), (lo / 2 + hi / 2)
    to_file = np.eye(4)
    to_file[:3, :3] = rot.T / scale
    to_file[:3, 3] = c2 @ rot + c1
    out.metadata["to_file"] = to_file.tolist()
    return out


def file_transform(mesh: trimesh.Trimesh) -> np.ndarray | None:
    """The 4×4 transform from the frame a loaded mesh is explored in (normalised by
    :func:`normalise_mesh`, turned by :func:`core.shapes.facing.turned_mesh`) back to its
    file's own axes and units; None for a mesh that came from no file."""
    to_file = mesh.metadata.get("to_file")
    if to_file is None:
        return None
    unturn = np.eye(4)
    unturn[:3, :3] = quarter_turn(int(mesh.metadata.get("turns", 0))).T  # the turn undone
    return np.asarray(to_file, np.float64) @ unturn


@dataclass(frozen=True)
class UpGuessConfig:
    """How :func:`guess_up_axis` scores the six ways a file can stand.

    Furniture and vehicles stand on legs, a base or wheels: seen from the floor, the
    points within ``support_slab`` of the lowest plane span a wide footprint (their
    convex hull against the bounding box's) while touching little of it (legs and tyres,
    not a table top or a chair's back lying flat). Their big surfaces are seats, tops
    and roofs, so more area lies high than low and more faces are horizontal. Files are
    mostly +Y or +Z up, so those two get a small head start.
    """

    samples: int = 20_000
    support_slab: float = 0.01  # of the longest side
    contact_cell: float = 0.01  # footprint raster cell, of the longest side
    top_weight: float = 0.6  # × (area-weighted mean height − ½), height in [0, 1]
    horizontal_weight: float = 0.25  # × share of the area facing along the axis
    convention_weight: float = 0.15
    conventional: tuple[str, ...] = ("y", "z")


def up_axis_scores(mesh: trimesh.Trimesh, config: UpGuessConfig | None = None) -> dict[str, float]:
    """Score of each candidate up axis (``UP_AXES``) of a mesh in its file's frame; higher is likelier."""
    from scipy.spatial import ConvexHull, QhullError

    cfg = config or UpGuessConfig()
    rng = np.random.default_rng(0)
    areas = mesh.area_faces
    if not areas.sum() > 0:
        return {axis: 0.0 for axis in UP_AXES}
    n = cfg.samples
    face_idx, pts = area_samples(mesh, n, rng)
    normals = mesh.face_normals[face_idx]
    verts = np.asarray(mesh.vertices)[np.unique(mesh.faces)]
    if len(verts) > n:
        verts = verts[rng.choice(len(verts), size=n, replace=False)]
    every = np.concatenate([pts, verts])  # vertices: the tips of legs and the bottoms of tyres
    longest = float(np.ptp(every, axis=0).max())
    scores = {}
    for axis in UP_AXES:
        k, sign = "xyz".index(axis[-1]), (-1.0 if axis.startswith("-") else 1.0)
        others = [i for i in range(3) if i != k]
        height = sign * every[:, k]
        low = height.min()
        foot = every[height < low + cfg.support_slab * longest][:, others]
        box = float(np.prod(np.ptp(every[:, others], axis=0)))
        try:
            hull = float(ConvexHull(foot).volume) if len(foot) >= 3 else 0.0
        except (QhullError, ValueError):  # all on a line
            hull = 0.0
        cell = cfg.contact_cell * longest
        touched = len(np.unique(np.floor(foot / cell).astype(np.int64), axis=0)) * cell**2
        spread = hull / box if box > 0 else 0.0
        sparse = 1.0 - min(touched / hull, 1.0) if hull > 0 else 0.0
        top = (height[:n].mean() - low) / max(float(np.ptp(height)), 1e-12) - 0.5
        horizontal = float(np.mean(np.abs(normals[:, k]) > 0.9))
        scores[axis] = (
            spread * sparse
            + cfg.top_weight * top
            + cfg.horizontal_weight * horizontal
            + (cfg.convention_weight if axis in cfg.conventional else 0.0)
        )
    return scores


def guess_up_axis(mesh: trimesh.Trimesh, config: UpGuessConfig | None = None) -> str:
    """The likeliest up axis of a mesh in its file's frame (see :class:`UpGuessConfig`)."""
    scores = up_axis_scores(mesh, config)
    return max(UP_AXES, key=lambda axis: scores[axis])


def area_samples(mesh: trimesh.Trimesh, count: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``count`` points uniform over the surface (faces drawn by area, then a uniform point
    in each), with the index of the face each lies on. The mesh must have some area."""
    areas = mesh.area_faces
    face_idx = rng.choice(len(areas), size=count, p=areas / areas.sum())
    r1, r2 = rng.random(count), rng.random(count)
    flip = r1 + r2 > 1
    r1[flip], r2[flip] = 1 - r1[flip], 1 - r2[flip]
    tri = mesh.triangles[face_idx]
    return face_idx, tri[:, 0] + r1[:, None] * (tri[:, 1] - tri[:, 0]) + r2[:, None] * (tri[:, 2] - tri[:, 0])
