"""A real mesh as an SDF grid over the unit cube (:func:`mesh_to_sdf_grid`).

The sign comes from a flood fill from outside on a voxelised surface, which stays right for
meshes that are not watertight or are made of many overlapping parts (ray parity and winding
numbers are not robust to open boundaries and are slower). Up to 65³ the fill runs on a grid
twice as fine and distances come from surface samples; above, the fill runs on the grid itself
and near-surface distances are exact point-to-triangle distances found by a local search.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy import ndimage
from scipy.spatial import cKDTree

from core.shapes.mesh import area_samples
from core.shapes.world import grid_axis

MAX_WINDING_FIX_FACES = 400_000  # beyond this, trust the file's windings per part


@dataclass(frozen=True)
class MeshSDFConfig:
    """How a triangle mesh becomes an SDF grid."""

    resolution: int = 64
    # the flood fill runs on a grid this many times finer (None: 2 up to 65³, else 1: on
    # the grid itself, see mesh_to_sdf_grid; 2 at 129³ takes seconds)
    sign_oversample: int | None = None
    # surface points per fine voxel face area; with sign_oversample 1 they are no finer
    # than the grid and the near distances are exact to the triangles instead
    surface_samples_per_voxel: float = 6.0
    close_gaps_voxels: int = 1  # dilation (fine voxels) that closes small holes before the flood fill
    truncation: float | None = 0.1
    # a part (connected piece of the mesh) that the grid holds poorly, i.e. whose inside
    # grid points are fewer than ``thin_part_ratio`` of those within min_thickness_voxels / 2
    # of its surface, is thickened to about min_thickness_voxels (None: never)
    min_thickness_voxels: float | None = 1.2
    thin_part_ratio: float = 0.25


def _voxel_cells(res: int, samples: np.ndarray) -> np.ndarray:
    """The voxel (grid of ``res`` samples over the unit cube) each sample lies in, (n, 3)."""
    return np.clip(np.rint((samples + 0.5) * (res - 1)).astype(np.int64), 0, res - 1)


def _surface_voxels(res: int, cells: np.ndarray, margin: int = 0, step: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Occupancy of the voxels the surface touches (``cells``: the samples' voxels, of a
    grid of ``res`` samples), in the box around them: ``margin`` voxels more on each side
    (within the grid), widened to start and end on multiples of ``step``. Returns the
    box's occupancy and its first voxel."""
    lo = np.maximum(cells.min(axis=0) - margin, 0) // step * step
    hi = np.minimum(-(-(cells.max(axis=0) + margin) // step) * step, res - 1)
    occ = np.zeros(tuple(int(n) for n in hi - lo + 1), dtype=bool)
    rel = cells - lo
    occ[rel[:, 0], rel[:, 1], rel[:, 2]] = True
    return occ, lo


def _shifted_pairs(axis: int) -> tuple[tuple[slice, ...], tuple[slice, ...]]:
    """Index pairs (``lower``, ``upper``) taking each voxel to its neighbour one further along ``axis``."""
    lower, upper = [slice(None)] * 3, [slice(None)] * 3
    lower[axis], upper[axis] = slice(None, -1), slice(1, None)
    return tuple(lower), tuple(upper)


def _dilate(grid: np.ndarray, iterations: int = 1) -> np.ndarray:
    """``ndimage.binary_dilation(grid, iterations=iterations)`` (6-neighbours, nothing
    beyond the border), by shifted ORs: the same voxels, several times faster."""
    for _ in range(iterations):
        grown = grid.copy()
        for axis in range(3):
            lower, upper = _shifted_pairs(axis)
            grown[lower] |= grid[upper]
            grown[upper] |= grid[lower]
        grid = grown
    return grid


def _erode(grid: np.ndarray, iterations: int = 1) -> np.ndarray:
    """``ndimage.binary_erosion(grid, iterations=iterations, border_value=0)`` by shifted ANDs."""
    for _ in range(iterations):
        kept = grid.copy()
        for axis in range(3):
            lower, upper = _shifted_pairs(axis)
            kept[lower] &= grid[upper]
            kept[upper] &= grid[lower]
            ends = [slice(None)] * 3
            ends[axis] = slice(None, None, max(grid.shape[axis] - 1, 1))
            kept[tuple(ends)] = False
        grid = kept
    return grid


def _shell_distance(distance: np.ndarray) -> np.ndarray:
    """The distance transform of a grid's surface voxels made that of the voxels next to
    them too (their ``_dilate``): the least of each voxel's and its six neighbours'."""
    out = distance.copy()
    for axis in range(3):
        lower, upper = _shifted_pairs(axis)
        np.minimum(out[lower], distance[upper], out=out[lower])
        np.minimum(out[upper], distance[lower], out=out[upper])
    return out


def _sample_surface(
    mesh: trimesh.Trimesh, spacing: float, density: float, face_normals: np.ndarray, face_labels: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Deterministic dense surface points with their face normals, part labels and faces.

    Area-proportional samples carry their face's normal; points along the edges (so thin
    slivers and needles still mark their voxels) carry a zero normal. Every point carries
    a face it lies on and that face's label (``face_labels``).
    """
    if face_labels is None:
        face_labels = np.zeros(len(mesh.faces), np.int64)
    area = float(mesh.area)
    count = int(min(max(density * area / spacing**2, 1000), 4_000_000))
    rng = np.random.default_rng(0)
    if area > 0:
        face_idx, pts = area_samples(mesh, count, rng)
        normals = face_normals[face_idx]
    else:
        pts = normals = np.zeros((0, 3))
        face_idx = np.zeros(0, np.int64)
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
    all_faces = np.concatenate([face_idx, edge_face[rep]])
    return all_pts, all_normals, face_labels[all_faces], all_faces


def _outward_normals(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Face normals made consistent per connected part and pointing outwards, each
    face's part (connected component) label, and the pairs of faces sharing an edge.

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
    return normals, labels, fixed.face_adjacency


def _flood_fill_inside(closed: np.ndarray, close_gaps: int) -> np.ndarray:
    """Voxels of a box that a flood fill from its border cannot reach through the free
    (not ``closed``) voxels, the dilation that closed the gaps (``close_gaps`` voxels)
    taken back. The box is the whole grid, or one that leaves a free layer around the
    closed voxels (all that lies beyond it is reached)."""
    labels, count = ndimage.label(~closed)
    faces_of_box = (labels[0], labels[-1], labels[:, 0], labels[:, -1], labels[:, :, 0], labels[:, :, -1])
    reached = np.zeros(count + 1, dtype=bool)
    reached[np.concatenate([f.ravel() for f in faces_of_box])] = True
    reached[0] = False  # the closed voxels
    inside = ~reached[labels]
    return _erode(inside, close_gaps) if close_gaps else inside


def _walled_fill(near: tuple[np.ndarray, ...], walls: np.ndarray, box: tuple[int, ...]) -> np.ndarray:
    """Flood fill of a box whose walls are the ``near`` grid points marked in ``walls``."""
    grid = np.zeros(box, dtype=bool)
    grid[tuple(n[walls] for n in near)] = True
    return _flood_fill_inside(grid, 0)


def _face_neighbours(adjacency: np.ndarray, face_count: int, width: int = 3) -> np.ndarray:
    """Up to ``width`` faces sharing an edge with each face (``adjacency``: the pairs), -1 for none."""
    pairs = np.concatenate([adjacency, adjacency[:, ::-1]]).astype(np.int64)
    pairs = pairs[np.argsort(pairs[:, 0], kind="stable")]
    counts = np.bincount(pairs[:, 0], minlength=face_count)
    rank = np.arange(len(pairs)) - (np.cumsum(counts) - counts)[pairs[:, 0]]
    keep = rank < width
    neighbours = np.full((face_count, width), -1, np.int64)
    neighbours[pairs[keep, 0], rank[keep]] = pairs[keep, 1]
    return neighbours


def _triangle_table(triangles: np.ndarray, outward: np.ndarray) -> np.ndarray:
    """Per-face constants for :func:`_triangle_distance2`, a float32 row each: a corner,
    the edges from it, their dot products, the inverse Gram determinant (0 for a sliver),
    the unit plane normal, the third edge, the inverse squared edge lengths (0 for none)
    and the outward normal."""
    a, ab, ac = triangles[:, 0], triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]
    bc = ac - ab
    d00, d01, d11 = (ab * ab).sum(1), (ab * ac).sum(1), (ac * ac).sum(1)
    det = d00 * d11 - d01 * d01
    solid = det > 1e-12 * d00 * d11
    cross = np.cross(ab, ac)
    unit = np.where(solid[:, None], cross, 0.0) / np.where(solid, np.linalg.norm(cross, axis=1), 1.0)[:, None]

    def inverse(x: np.ndarray, valid: np.ndarray) -> np.ndarray:
        return np.where(valid, 1.0 / np.where(valid, x, 1.0), 0.0)[:, None]

    length2 = [d00, (bc * bc).sum(1), d11]
    columns = [a, ab, ac, d00[:, None], d01[:, None], d11[:, None], inverse(det, solid), unit, bc]
    columns += [inverse(x, x > 0) for x in length2] + [outward]
    return np.concatenate(columns, axis=1).astype(np.float32)


def _triangle_distance2(p: np.ndarray, table: np.ndarray, faces: np.ndarray, chunk: int = 16384) -> tuple[np.ndarray, np.ndarray]:
    """Squared distance from each point ``p[i]`` to the triangle ``faces[i]`` (rows of
    :func:`_triangle_table`), and the offset from the triangle's nearest point to ``p``
    along its outward normal (which side of the triangle ``p`` is on). In float32 and in
    chunks that stay in the cache."""
    dist2, side = np.empty(len(faces), np.float32), np.empty(len(faces), np.float32)
    for i in range(0, len(faces), chunk):
        t = np.take(table, faces[i : i + chunk], axis=0).T.copy()
        ap = p[i : i + chunk].T.astype(np.float32) - t[0:3]
        ab, ac, unit, bc, outward = t[3:6], t[6:9], t[13:16], t[16:19], t[22:25]
        d00, d01, d11, inv_det = t[9], t[10], t[11], t[12]
        d20, d21, height = (ap * ab).sum(0), (ap * ac).sum(0), (ap * unit).sum(0)
        v, w = (d11 * d20 - d01 * d21) * inv_det, (d00 * d21 - d01 * d20) * inv_det
        foot = (v >= 0) & (w >= 0) & (v + w <= 1) & (inv_det > 0)
        best2 = np.where(foot, height * height, np.float32(np.inf))
        off = height * unit  # from the foot on the plane
        bp = ap - ab
        for start, edge, along in ((ap, ab, d20 * t[19]), (bp, bc, (bp * bc).sum(0) * t[20]), (ap, ac, d21 * t[21])):
            r = start - np.clip(along, 0, 1) * edge
            r2 = (r * r).sum(0)
            closer = r2 < best2
            np.copyto(best2, r2, where=closer)
            np.copyto(off, r, where=closer)
        dist2[i : i + chunk], side[i : i + chunk] = best2, (off * outward).sum(0)
    return dist2, side


def _sample_distances(
    pts: np.ndarray, samples: np.ndarray, normals: np.ndarray, labels: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Distance of each point to the nearest sample and that sample's part; and its side
    of the nearest area sample's face (signed distance to its plane) and that one's part."""
    d_near, nearest = cKDTree(samples).query(pts, workers=-1)
    face_tree_idx = np.nonzero(np.any(normals != 0, axis=1))[0]
    side = np.zeros(len(pts))
    side_part = np.zeros(len(pts), np.int64)
    if len(face_tree_idx):
        _, nf = cKDTree(samples[face_tree_idx]).query(pts, workers=-1)
        q = face_tree_idx[nf]
        side = np.einsum("ij,ij->i", pts - samples[q], normals[q])
        side_part = labels[q]
    return d_near, labels[nearest], side, side_part


def _start_faces(
    cells: np.ndarray, sample_faces: np.ndarray, face_groups: np.ndarray, box: tuple[int, ...], voxels: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where each point's search for its nearest triangle starts: the faces that samples
    show crossing its voxel of ``voxels`` (3, n; voxels the samples' ``cells`` (n, 3)
    hold, in a ``box`` of the grid), one of each group of faces there (``face_groups``:
    part and main normal direction, so another part or the other side of a thin plate is
    not missed). Returns the faces of all the voxels, and each point's first and count."""
    groups = int(face_groups.max(initial=0)) + 1
    cell_keys = (cells[:, 0] * box[1] + cells[:, 1]) * box[2] + cells[:, 2]
    cell_group, first = np.unique(cell_keys * groups + face_groups[sample_faces], return_index=True)
    cell, face = cell_group // groups, sample_faces[first]  # the first sample's face of each group in a voxel
    begin = np.flatnonzero(np.r_[True, cell[1:] != cell[:-1]])
    count = np.diff(np.r_[begin, len(cell)])
    slot = np.zeros(int(np.prod(box)), np.int32)
    slot[cell[begin]] = np.arange(len(begin))
    at = slot[(voxels[0].astype(np.int64) * box[1] + voxels[1]) * box[2] + voxels[2]]
    return face, begin[at], count[at]


def _grid_neighbours(near: tuple[np.ndarray, ...], box: tuple[int, ...]) -> np.ndarray:
    """For each of the ``near`` grid points of a box, the index of its six axis
    neighbours among them (n, 6), -1 where a neighbour is not one of them."""
    index = np.full(box, -1, np.int32)
    index[near] = np.arange(len(near[0]))
    out = np.full((len(near[0]), 6), -1, np.int64)
    for axis in range(3):
        for j, delta in enumerate((-1, 1)):
            coords = list(near)
            coords[axis] = near[axis] + delta
            ok = (coords[axis] >= 0) & (coords[axis] < box[axis])
            out[ok, 2 * axis + j] = index[tuple(c[ok] for c in coords)]
    return out


def _triangle_distances(
    pts: np.ndarray,
    start: tuple[np.ndarray, np.ndarray, np.ndarray],
    table: np.ndarray,
    neighbours: np.ndarray,
    grid_neighbours: np.ndarray,
    face_labels: np.ndarray,
    passes: int = 3,
    steps: int = 6,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """As :func:`_sample_distances`, but exact to the triangles, found by a local search:
    from the nearest of its ``start`` faces (see :func:`_start_faces`), each point walks
    to a triangle sharing an edge while one is nearer (at most ``steps`` steps), then
    tries the faces its grid neighbours found (where two surfaces are about as near, one
    may have found the nearer) and walks on from those, ``passes`` times at most.
    Samples no denser than the grid do: they only show where to start."""
    n = len(pts)
    has_normal = np.any(table[:, 22:25] != 0, axis=1)
    dist2, side_d2 = np.full(n, np.inf, np.float32), np.full(n, np.inf, np.float32)
    faces, first, count = start
    best, side_face, side = faces[first], faces[first], np.zeros(n, np.float32)

    def offer(who: np.ndarray, tried: np.ndarray) -> np.ndarray:
        """Try the faces ``tried`` for the points ``who``; the points whose nearest face it became."""
        e2, s = _triangle_distance2(pts[who], table, tried)
        closer = e2 < dist2[who]
        dist2[who[closer]], best[who[closer]] = e2[closer], tried[closer]
        facing = (e2 < side_d2[who]) & has_normal[tried]
        side_d2[who[facing]], side_face[who[facing]], side[who[facing]] = e2[facing], tried[facing], s[facing]
        return who[closer]

    for j in range(int(count.max(initial=0))):
        fresh = np.nonzero(count > j)[0]
        offer(fresh, faces[first[fresh] + j])
    everyone = np.arange(n)
    moved = everyone
    for _ in range(passes):
        active = moved
        changed = np.zeros(n, bool)
        changed[moved] = True  # what they start this pass from is news to their neighbours
        for _ in range(steps):  # walk on the mesh
            stepped = np.zeros(n, bool)
            cand = neighbours[best[active]]
            for j in range(cand.shape[1]):
                ok = np.nonzero(cand[:, j] >= 0)[0]
                stepped[offer(active[ok], cand[ok, j])] = True
            changed |= stepped
            active = np.nonzero(stepped)[0]
            if not len(active):
                break
        # the faces the grid neighbours that changed have found
        fresh = np.zeros(n, bool)
        for j in range(grid_neighbours.shape[1]):
            nb = grid_neighbours[:, j]
            who = np.nonzero((nb >= 0) & changed[np.maximum(nb, 0)])[0]
            who = who[best[nb[who]] != best[who]]
            fresh[offer(who, best[nb[who]])] = True
        moved = np.nonzero(fresh)[0]
        if not len(moved):
            break
    return np.sqrt(dist2), face_labels[best], side, face_labels[side_face]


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

    Beyond 65³ (``sign_oversample`` 1; 2 would take seconds at 129³) the samples are only
    as dense as the grid: they show where a local search for the nearest triangle starts
    (:func:`_triangle_distances`) and the near distances are exact to the triangles. The
    flood fill runs on the grid itself (as 65³'s does), walled by the points within ¾ of a
    voxel of the surface, as far as the finer fill's closing reached; those points, and
    any that only walls that wide enclose (a slit, a crack), take the nearest face's side.
    """
    cfg = config or MeshSDFConfig()
    res = int(cfg.resolution)
    step = int(cfg.sign_oversample) if cfg.sign_oversample is not None else (2 if res <= 65 else 1)
    fine = (res - 1) * step + 1  # every coarse grid point is a fine one
    close_gaps = int(cfg.close_gaps_voxels)
    face_normals, face_labels, adjacency = _outward_normals(mesh)
    samples, normals, labels, sample_faces = _sample_surface(
        mesh, 1.0 / (fine - 1), cfg.surface_samples_per_voxel, face_normals, face_labels
    )
    # all is computed in a box of the grid around the surface, wide enough to hold all
    # within the truncation and a free layer around the flood fill's walls; beyond it the
    # grid is outside and at least the truncation away
    cells = _voxel_cells(fine, samples)
    surface, fine_lo = _surface_voxels(fine, cells, margin=close_gaps + 1, step=step)
    near_voxels = 2.5
    margin = int(np.ceil(cfg.truncation * (res - 1))) + 2 if cfg.truncation is not None else res
    margin = max(margin, int(np.ceil(near_voxels)) + close_gaps + 2)
    fill_shape = (np.array(surface.shape) - 1) // step + 1
    lo = np.maximum(fine_lo // step - margin, 0)
    hi = np.minimum(fine_lo // step + fill_shape + margin, res)
    box = tuple(int(n) for n in hi - lo)
    fill_at = tuple(slice(int(a), int(a + n)) for a, n in zip(fine_lo // step - lo, fill_shape, strict=True))
    ax = grid_axis(res)

    if step > 1:  # a flood fill on the finer grid; distances to the samples
        closed = _dilate(surface, close_gaps)
        inside, shell = np.zeros(box, dtype=bool), np.zeros(box, dtype=bool)
        inside[fill_at] = _flood_fill_inside(closed, close_gaps)[::step, ::step, ::step]
        shell[fill_at] = (closed if close_gaps == 1 else _dilate(surface))[::step, ::step, ::step]
        dist = ndimage.distance_transform_edt(~shell).astype(np.float32) / (res - 1)
        near = np.nonzero(dist < near_voxels / (res - 1))
        pts = np.stack([ax[near[0] + lo[0]], ax[near[1] + lo[1]], ax[near[2] + lo[2]]], axis=-1)
        d_near, near_part, side, side_part = _sample_distances(pts, samples, normals, labels)
        in_shell = shell[near]
    else:  # distances to the triangles; a flood fill on the grid walled by the points nearest the surface
        occupied = np.zeros(box, dtype=bool)
        occupied[fill_at] = surface
        edt, nearest_cell = ndimage.distance_transform_edt(~occupied, return_indices=True)
        dist = _shell_distance(edt).astype(np.float32) / (res - 1)  # from the dilated surface, as above
        near = np.nonzero(dist < near_voxels / (res - 1))
        pts = np.stack([ax[near[0] + lo[0]], ax[near[1] + lo[1]], ax[near[2] + lo[2]]], axis=-1)
        main_axis = np.argmax(np.abs(face_normals), axis=1)
        groups = face_labels * 6 + 2 * main_axis + (face_normals[np.arange(len(main_axis)), main_axis] > 0)
        start = _start_faces(cells - lo, sample_faces, groups, box, nearest_cell[(slice(None), *near)])
        table = _triangle_table(mesh.triangles, face_normals)
        d_near, near_part, side, side_part = _triangle_distances(
            pts, start, table, _face_neighbours(adjacency, len(mesh.faces)), _grid_neighbours(near, box), face_labels
        )
        # the fill's walls: the grid points as near the surface as the finer fill's closing
        # reached (a sample's fine voxel, a quarter voxel, and close_gaps fine voxels of half
        # a voxel); half a voxel is the least that no 6-connected path slips through
        reach = max(0.25 + 0.5 * close_gaps, 0.5)
        in_shell = d_near <= reach / (res - 1)
        inside = _walled_fill(near, in_shell, box)
        if reach > 0.5:  # where only the wider walls enclose (a slit, or a crack in the surface)
            in_shell |= inside[near] & ~_walled_fill(near, d_near <= 0.5 / (res - 1), box)[near]
        d_near = np.maximum(d_near, 1e-7)  # a point on the surface keeps the sign it is given
    dist[near] = d_near

    # which side of the nearest face each near point is on, from that face's normal
    decided = ~in_shell & (np.abs(side) > 0)
    rule = _normal_rules(side_part, decided, (side < 0) == inside[near], np.bincount(face_labels))
    shell_inside = np.where(rule > 0, side < 0, np.where(rule < 0, side > 0, True))
    sign_inside = inside.copy()
    sign_inside[tuple(n[in_shell] for n in near)] = shell_inside[in_shell]
    sdf_box = np.where(sign_inside, -dist, dist).astype(np.float32)
    if cfg.min_thickness_voxels:
        _thicken_thin_parts(sdf_box, near, near_part, 0.5 * cfg.min_thickness_voxels / (res - 1), cfg.thin_part_ratio)
    if cfg.truncation is None:
        return sdf_box
    np.clip(sdf_box, -cfg.truncation, cfg.truncation, out=sdf_box)
    sdf = np.full((res, res, res), cfg.truncation, dtype=np.float32)
    sdf[tuple(slice(int(a), int(b)) for a, b in zip(lo, hi, strict=True))] = sdf_box
    return sdf
