"""Meshes in and out of the shape world: SDF grid -> marching cubes, export, and real files -> SDF.

Real meshes (the user's OBJ/PLY/STL/OFF/GLB files, ShapeNet folders) are loaded with
trimesh, checked, normalised into the unit cube like the procedural shapes, and turned
into an SDF grid. The sign comes from a flood fill from outside on a voxelised surface,
which stays right for meshes that are not watertight or are made of many overlapping
parts (ray parity and winding numbers are not robust to open boundaries and are slower).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh
from scipy import ndimage
from scipy.spatial import cKDTree

from core.errors import MeshLoadError
from core.shapes.world import FIT_EXTENT, Shape, grid_axis, sdf_grid

MESH_FORMATS = ("obj", "ply", "stl", "off", "glb")
MAX_FACES = 2_000_000
MAX_FILE_BYTES = 512 * 1024 * 1024
UP_AXES = ("y", "z", "x", "-y", "-z", "-x")
MAX_WINDING_FIX_FACES = 400_000  # beyond this, trust the file's windings per part


@dataclass(frozen=True)
class MeshSDFConfig:
    """How a triangle mesh becomes an SDF grid."""

    resolution: int = 64
    sign_oversample: int = 2  # flood fill runs on a grid this many times finer
    surface_samples_per_voxel: float = 6.0  # surface points per voxel face area, for distances
    close_gaps_voxels: int = 1  # dilation that closes small holes before the flood fill
    truncation: float | None = 0.1


def grid_to_mesh(grid: np.ndarray, level: float = 0.0) -> trimesh.Trimesh:
    """Marching cubes (scikit-image) of an SDF grid sampled on ``grid_axis``, in unit-cube
    coordinates; an empty mesh when the level set does not cross the grid."""
    from skimage.measure import marching_cubes

    grid = np.asarray(grid, dtype=np.float32)
    if grid.ndim != 3 or min(grid.shape) < 2:
        raise ValueError(f"an SDF grid must be a 3D array of at least 2^3 samples, got shape {grid.shape}")
    if not (grid.min() < level < grid.max()):
        return trimesh.Trimesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), process=False)
    spacing = tuple(1.0 / (n - 1) for n in grid.shape)
    verts, faces, _, _ = marching_cubes(grid, level, spacing=spacing)
    return trimesh.Trimesh(verts - 0.5, faces, process=False)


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
    path = Path(path)
    if up not in UP_AXES:
        raise MeshLoadError(f"unknown up axis {up!r}: choose one of {', '.join(UP_AXES)}")
    if not path.is_file():
        raise MeshLoadError(f"mesh file not found: {path}")
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in MESH_FORMATS:
        raise MeshLoadError(
            f"unknown mesh format '.{fmt}' for {path.name}: open an OBJ, PLY, STL, OFF or GLB file"
        )
    if path.stat().st_size > MAX_FILE_BYTES:
        raise MeshLoadError(f"{path.name} is larger than {MAX_FILE_BYTES >> 20} MB; simplify it first")
    try:
        loaded = trimesh.load(path, file_type=fmt, force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for broken files
        raise MeshLoadError(f"cannot read {path.name} as {fmt.upper()}: {exc}") from None
    if isinstance(loaded, trimesh.Scene):
        geoms = [g for g in loaded.dump() if isinstance(g, trimesh.Trimesh)]
        loaded = trimesh.util.concatenate(geoms) if geoms else trimesh.Trimesh()
    if not isinstance(loaded, trimesh.Trimesh):
        raise MeshLoadError(f"{path.name} holds no triangle mesh (only points or lines?)")
    return normalise_mesh(loaded, up=up, max_faces=max_faces, name=path.name)


def normalise_mesh(mesh: trimesh.Trimesh, up: str = "y", max_faces: int = MAX_FACES, name: str = "mesh") -> trimesh.Trimesh:
    """Check a mesh and fit it into the unit cube (see :func:`load_mesh`)."""
    faces = np.asarray(mesh.faces)
    verts = np.asarray(mesh.vertices, dtype=np.float64)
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
    extent = float(np.max(hi - lo))
    if not extent > 0 or np.count_nonzero(hi - lo > 1e-9 * max(extent, 1e-30)) < 2:
        raise MeshLoadError(f"{name} is degenerate (all its faces lie on a point or a line)")
    rot = _up_rotation(up)
    verts = (verts - (lo + hi) / 2) @ rot.T
    lo, hi = verts[np.unique(faces)].min(axis=0), verts[np.unique(faces)].max(axis=0)
    scale = FIT_EXTENT / float(np.max(hi - lo))
    verts = (verts - (lo + hi) / 2) * scale
    out = trimesh.Trimesh(verts.astype(np.float64), faces, process=False)
    out.remove_unreferenced_vertices()
    return out


def _surface_voxels(res: int, samples: np.ndarray) -> np.ndarray:
    """Occupancy of the voxels (grid of ``res`` samples over the unit cube) the surface touches."""
    idx = np.rint((samples + 0.5) * (res - 1)).astype(np.int64)
    idx = np.clip(idx, 0, res - 1)
    occ = np.zeros((res, res, res), dtype=bool)
    occ[idx[:, 0], idx[:, 1], idx[:, 2]] = True
    return occ


def _sample_surface(mesh: trimesh.Trimesh, spacing: float, density: float, face_normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Deterministic dense surface points with their face normals.

    Area-proportional samples carry their face's normal; points along the edges (so thin
    slivers and needles still mark their voxels) carry a zero normal.
    """
    area = float(mesh.area)
    count = int(min(max(density * area / spacing**2, 1000), 4_000_000))
    rng = np.random.default_rng(0)
    if area > 0:
        areas = mesh.area_faces
        face_idx = rng.choice(len(areas), size=count, p=areas / areas.sum())
        r1, r2 = rng.random(count), rng.random(count)
        flip = r1 + r2 > 1
        r1[flip], r2[flip] = 1 - r1[flip], 1 - r2[flip]
        t = mesh.triangles[face_idx]
        pts = t[:, 0] + r1[:, None] * (t[:, 1] - t[:, 0]) + r2[:, None] * (t[:, 2] - t[:, 0])
        normals = face_normals[face_idx]
    else:
        pts = normals = np.zeros((0, 3))
    edges = mesh.vertices[mesh.edges_unique]
    lengths = np.linalg.norm(edges[:, 1] - edges[:, 0], axis=1)
    steps = np.clip(np.ceil(lengths / (0.5 * spacing)).astype(int), 1, 64)
    rep = np.repeat(np.arange(len(edges)), steps)
    frac = (np.arange(len(rep)) - np.repeat(np.cumsum(steps) - steps, steps)) / np.repeat(steps, steps)
    edge_pts = edges[rep, 0] + frac[:, None] * (edges[rep, 1] - edges[rep, 0])
    all_pts = np.concatenate([pts, edge_pts]).astype(np.float64)
    all_normals = np.concatenate([normals, np.zeros_like(edge_pts)])
    return all_pts, all_normals


def _outward_normals(mesh: trimesh.Trimesh) -> np.ndarray:
    """Face normals made consistent per connected part and pointing outwards.

    Real files mix parts with flipped windings; each part's winding is made consistent,
    then the part is flipped if its signed volume is negative.
    """
    fixed = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    if len(fixed.faces) <= MAX_WINDING_FIX_FACES:
        trimesh.repair.fix_winding(fixed)
    normals = fixed.face_normals.copy()
    labels = trimesh.graph.connected_component_labels(fixed.face_adjacency, node_count=len(fixed.faces))
    tri = fixed.triangles
    signed = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2]))
    volume = np.bincount(labels, weights=signed)
    normals[volume[labels] < 0] *= -1
    return normals


def _flood_fill_inside(surface: np.ndarray, close_gaps: int) -> np.ndarray:
    """Voxels that a flood fill from the grid's border cannot reach (after closing gaps)."""
    closed = ndimage.binary_dilation(surface, iterations=close_gaps) if close_gaps else surface
    labels, _ = ndimage.label(~closed)
    faces_of_cube = (labels[0], labels[-1], labels[:, 0], labels[:, -1], labels[:, :, 0], labels[:, :, -1])
    border = np.unique(np.concatenate([f.ravel() for f in faces_of_cube]))
    inside = ~np.isin(labels, border[border > 0])
    if close_gaps:  # take back the dilation's growth
        inside = ndimage.binary_erosion(inside, iterations=close_gaps, border_value=0)
    return inside


def mesh_to_sdf_grid(mesh: trimesh.Trimesh, config: MeshSDFConfig | None = None) -> np.ndarray:
    """SDF grid (negative inside) of a mesh already in the unit cube, on ``grid_axis``.

    Distance: exact to a dense deterministic sampling of the surface within a few voxels
    of it (where marching cubes needs precision), a distance transform beyond. Sign: a
    flood fill from outside on a finer grid, after a dilation that closes small gaps;
    points in the voxels the surface itself crosses, where a flood fill cannot decide,
    take the side of the nearest face's normal when the mesh's normals agree with the
    flood fill (else they count as inside, so thin open sheets become thin solids).
    """
    cfg = config or MeshSDFConfig()
    res, step = int(cfg.resolution), int(cfg.sign_oversample)
    fine = (res - 1) * step + 1  # every coarse grid point is a fine one
    samples, normals = _sample_surface(mesh, 1.0 / (fine - 1), cfg.surface_samples_per_voxel, _outward_normals(mesh))
    surface = _surface_voxels(fine, samples)
    inside = _flood_fill_inside(surface, cfg.close_gaps_voxels)[::step, ::step, ::step]
    shell = ndimage.binary_dilation(surface)[::step, ::step, ::step]

    near_voxels = 2.5
    dist = ndimage.distance_transform_edt(~shell).astype(np.float32) / (res - 1)
    near = np.nonzero(dist < near_voxels / (res - 1))
    ax = grid_axis(res)
    pts = np.stack([ax[near[0]], ax[near[1]], ax[near[2]]], axis=-1)
    tree = cKDTree(samples)
    d_near, nearest = tree.query(pts, workers=-1)
    dist[near] = d_near

    # which side of the nearest face each near point is on, from that face's normal
    face_tree_idx = np.nonzero(np.any(normals != 0, axis=1))[0]
    side = np.zeros(len(pts))
    if len(face_tree_idx):
        _, nf = cKDTree(samples[face_tree_idx]).query(pts, workers=-1)
        q = face_tree_idx[nf]
        side = np.einsum("ij,ij->i", pts - samples[q], normals[q])
    in_shell = shell[near]
    decided = ~in_shell & (np.abs(side) > 0)
    agree = np.mean((side[decided] < 0) == inside[near][decided]) if decided.any() else 0.0
    sign_inside = inside.copy()
    if agree >= 0.9:
        sign_inside[tuple(n[in_shell] for n in near)] = side[in_shell] < 0
    elif agree <= 0.1:  # consistently inward-facing normals
        sign_inside[tuple(n[in_shell] for n in near)] = side[in_shell] > 0
    else:
        sign_inside[tuple(n[in_shell] for n in near)] = True
    sdf = np.where(sign_inside, -dist, dist).astype(np.float32)
    if cfg.truncation is not None:
        np.clip(sdf, -cfg.truncation, cfg.truncation, out=sdf)
    return sdf
