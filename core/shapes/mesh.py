"""Meshes in and out of the shape world: SDF grid -> marching cubes, export, and real files -> SDF.

Real meshes (the user's OBJ/PLY/STL/OFF/GLB files, ShapeNet folders) are loaded with
trimesh, checked, normalised into the unit cube like the procedural shapes, and turned
into an SDF grid. The sign comes from a flood fill from outside on a voxelised surface,
which stays right for meshes that are not watertight or are made of many overlapping
parts (ray parity and winding numbers are not robust to open boundaries and are slower).
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh
from scipy import ndimage
from scipy.spatial import cKDTree

from core.errors import MeshLoadError
from core.shapes.mesh_budget import check_declared_sizes
from core.shapes.world import FIT_EXTENT, Shape, grid_axis, sdf_grid

MESH_FORMATS = ("obj", "ply", "stl", "off", "glb")
MAX_FACES = 1_000_000  # a 1 M-face file loads and grids in about 15 s and 1 GB; 2 M took 30 s and 2 GB
MAX_FILE_BYTES = 512 * 1024 * 1024
UP_AXES = ("y", "z", "x", "-y", "-z", "-x")
UP_CHOICES = ("auto", *UP_AXES)  # "auto": guess_up_axis picks one
MAX_WINDING_FIX_FACES = 400_000  # beyond this, trust the file's windings per part


@dataclass(frozen=True)
class MeshSDFConfig:
    """How a triangle mesh becomes an SDF grid."""

    resolution: int = 64
    sign_oversample: int = 2  # flood fill runs on a grid this many times finer
    surface_samples_per_voxel: float = 6.0  # surface points per voxel face area, for distances
    close_gaps_voxels: int = 1  # dilation that closes small holes before the flood fill
    truncation: float | None = 0.1
    # a part (connected piece of the mesh) that the grid holds poorly, i.e. whose inside
    # grid points are fewer than ``thin_part_ratio`` of those within min_thickness_voxels / 2
    # of its surface, is thickened to about min_thickness_voxels (None: never)
    min_thickness_voxels: float | None = 1.2
    thin_part_ratio: float = 0.25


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
    return out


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
    face_idx, pts = _area_samples(mesh, n, rng)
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


def _area_samples(mesh: trimesh.Trimesh, count: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``count`` points uniform over the surface (faces drawn by area, then a uniform point
    in each), with the index of the face each lies on. The mesh must have some area."""
    areas = mesh.area_faces
    face_idx = rng.choice(len(areas), size=count, p=areas / areas.sum())
    r1, r2 = rng.random(count), rng.random(count)
    flip = r1 + r2 > 1
    r1[flip], r2[flip] = 1 - r1[flip], 1 - r2[flip]
    tri = mesh.triangles[face_idx]
    return face_idx, tri[:, 0] + r1[:, None] * (tri[:, 1] - tri[:, 0]) + r2[:, None] * (tri[:, 2] - tri[:, 0])


def _surface_voxels(res: int, samples: np.ndarray) -> np.ndarray:
    """Occupancy of the voxels (grid of ``res`` samples over the unit cube) the surface touches."""
    idx = np.rint((samples + 0.5) * (res - 1)).astype(np.int64)
    idx = np.clip(idx, 0, res - 1)
    occ = np.zeros((res, res, res), dtype=bool)
    occ[idx[:, 0], idx[:, 1], idx[:, 2]] = True
    return occ


def _sample_surface(
    mesh: trimesh.Trimesh, spacing: float, density: float, face_normals: np.ndarray, face_labels: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Deterministic dense surface points with their face normals and part labels.

    Area-proportional samples carry their face's normal; points along the edges (so thin
    slivers and needles still mark their voxels) carry a zero normal. Every point carries
    the label (``face_labels``) of a face it lies on.
    """
    if face_labels is None:
        face_labels = np.zeros(len(mesh.faces), np.int64)
    area = float(mesh.area)
    count = int(min(max(density * area / spacing**2, 1000), 4_000_000))
    rng = np.random.default_rng(0)
    if area > 0:
        face_idx, pts = _area_samples(mesh, count, rng)
        normals = face_normals[face_idx]
        labels = face_labels[face_idx]
    else:
        pts = normals = np.zeros((0, 3))
        labels = np.zeros(0, np.int64)
    edges = mesh.vertices[mesh.edges_unique]
    lengths = np.linalg.norm(edges[:, 1] - edges[:, 0], axis=1)
    steps = np.clip(np.ceil(lengths / (0.5 * spacing)).astype(int), 1, 64)
    rep = np.repeat(np.arange(len(edges)), steps)
    frac = (np.arange(len(rep)) - np.repeat(np.cumsum(steps) - steps, steps)) / np.repeat(steps, steps)
    edge_pts = edges[rep, 0] + frac[:, None] * (edges[rep, 1] - edges[rep, 0])
    edge_face = np.zeros(len(edges), np.int64)
    edge_face[mesh.edges_unique_inverse] = mesh.edges_face
    all_pts = np.concatenate([pts, edge_pts]).astype(np.float64)
    all_normals = np.concatenate([normals, np.zeros_like(edge_pts)])
    all_labels = np.concatenate([labels, face_labels[edge_face[rep]]])
    return all_pts, all_normals, all_labels


def _outward_normals(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """Face normals made consistent per connected part and pointing outwards, and each
    face's part (connected component) label.

    Real files mix parts with flipped windings; each part's winding is made consistent,
    then the part is flipped if its signed volume is negative. Vertices at the same place
    are merged first (OBJ files split them along texture seams, which would cut every
    part into open patches); the faces keep their order.
    """
    fixed = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    fixed.merge_vertices()
    if len(fixed.faces) <= MAX_WINDING_FIX_FACES:
        trimesh.repair.fix_winding(fixed)
    normals = fixed.face_normals.copy()
    labels = trimesh.graph.connected_component_labels(fixed.face_adjacency, node_count=len(fixed.faces))
    tri = fixed.triangles
    signed = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2]))
    volume = np.bincount(labels, weights=signed)
    normals[volume[labels] < 0] *= -1
    return normals, labels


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


def _normal_rules(
    part: np.ndarray, decided: np.ndarray, agrees: np.ndarray, part_faces: np.ndarray, min_points: int = 50, min_faces: int = 8
) -> np.ndarray:
    """How each near point's side is read from its nearest face's normal, part by part.

    Where the flood fill decided the sign, a part's normals agree with it (``agrees``) or
    not. A part whose normals agree at 90% or more is trusted (1), one that disagrees as
    often faces inwards and is read flipped (-1), any other counts its shell as inside (0).
    Parts with fewer than ``min_points`` decided points or ``min_faces`` faces (the loose
    triangles of a soup, whose windings say nothing) follow the whole mesh's rule. (One
    badly wound part, a car's windows, no longer makes the whole body blocky.)
    """

    def rule(share: np.ndarray) -> np.ndarray:
        return np.where(share >= 0.9, 1, np.where(share <= 0.1, -1, 0))

    overall = float(np.mean(agrees[decided])) if decided.any() else 0.0
    counts = np.bincount(part[decided], minlength=part.max(initial=0) + 1)
    hits = np.bincount(part[decided], weights=agrees[decided], minlength=len(counts))
    faces = np.zeros(len(counts), np.int64)
    faces[: min(len(part_faces), len(counts))] = part_faces[: len(counts)]
    own = (counts >= min_points) & (faces >= min_faces)
    per_part = np.where(own, rule(hits / np.maximum(counts, 1)), rule(np.array(overall)))
    return per_part[part]


def _thicken_thin_parts(sdf: np.ndarray, near: tuple, part: np.ndarray, radius: float, ratio: float) -> None:
    """Give the parts the grid holds poorly a thickness of ``2 * radius``, in place.

    A seat panel or a rod thinner than the grid spacing has few or no grid points inside
    it, so marching cubes drops it or riddles it with holes. For each part (the nearest
    surface point's connected piece of the mesh), the near grid points inside it are
    counted against those that a shell of ``radius`` around its surface would add; where
    they are fewer than ``ratio`` of them, the part becomes the union with that shell.
    A part that is a voxel thick or more keeps its exact SDF.
    """
    values = sdf[near]
    exact = np.bincount(part, weights=values < 0)
    shell = np.bincount(part, weights=values - radius < 0)
    thin = exact < ratio * np.maximum(shell, 1)
    sel = thin[part]
    values[sel] = np.minimum(values[sel], np.abs(values[sel]) - radius)
    sdf[near] = values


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
    face_normals, face_labels = _outward_normals(mesh)
    samples, normals, labels = _sample_surface(mesh, 1.0 / (fine - 1), cfg.surface_samples_per_voxel, face_normals, face_labels)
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
    side_part = np.zeros(len(pts), np.int64)
    if len(face_tree_idx):
        _, nf = cKDTree(samples[face_tree_idx]).query(pts, workers=-1)
        q = face_tree_idx[nf]
        side = np.einsum("ij,ij->i", pts - samples[q], normals[q])
        side_part = labels[q]
    in_shell = shell[near]
    decided = ~in_shell & (np.abs(side) > 0)
    rule = _normal_rules(side_part, decided, (side < 0) == inside[near], np.bincount(face_labels))
    shell_inside = np.where(rule > 0, side < 0, np.where(rule < 0, side > 0, True))
    sign_inside = inside.copy()
    sign_inside[tuple(n[in_shell] for n in near)] = shell_inside[in_shell]
    sdf = np.where(sign_inside, -dist, dist).astype(np.float32)
    if cfg.min_thickness_voxels:
        _thicken_thin_parts(sdf, near, labels[nearest], 0.5 * cfg.min_thickness_voxels / (res - 1), cfg.thin_part_ratio)
    if cfg.truncation is not None:
        np.clip(sdf, -cfg.truncation, cfg.truncation, out=sdf)
    return sdf
