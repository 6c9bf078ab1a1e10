"""Headless triangle rasteriser (no GL): depth, normal and triangle id per pixel, bit-exact.

Why not OpenGL/Open3D: sketches must be identical on every machine and render without a
display or GPU, thousands of times during training. This rasteriser is vectorised over
triangles with numpy:

* vertices are projected by a :class:`~core.sketch.views.View` (orthographic) and snapped
  to a fixed-point grid of 1/256 pixel, so inside tests are exact integer arithmetic (no
  cracks, no platform-dependent rounding);
* every triangle is cut into rows, and each row into the exact run (span) of pixel
  centres inside it, found by integer division of its three edge functions; spans
  expand to pixels with ``np.repeat``. (Testing each triangle's whole power-of-two
  bounding box at once, the other vectorised scheme, tests 4-8x more pixels than it
  keeps and loops over size buckets; spans were 2-4x faster here.)
* the z-buffer is one scatter-min (``np.minimum.at``) over int64 keys
  ``depth << id_bits | triangle id``, so depth test and triangle id come out together
  and ties are broken the same way everywhere.

Everything is single-threaded numpy on purpose: torch's intra-op thread pool (the
other candidate, ``scatter_reduce(..., "amin")``) stalls badly on a two-core machine
whose other core is busy, the batch renderer runs one process per core anyway, and
worker processes start faster without torch. All float work is plain IEEE elementwise
arithmetic in a fixed order (no BLAS reductions), so results do not depend on the CPU's
vector width.

Normals are interpolated per pixel from a :class:`ShadingNormals` model;
:func:`crease_normals` makes it smooth over cylinders and spheres, sharp at box edges.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np

from core.sketch.views import View

SUBPIXEL_BITS = 8  # vertex positions snap to 1/256 px
MAX_COORD_PX = 1 << 16  # faces reaching further off-image than this are dropped
DEPTH_BITS = 20  # vertex depths quantised to this many bits over the mesh's depth range
DEPTH_FRACTION_BITS = 12  # extra bits kept from the interpolated depth
EDGES = ((1, 2), (2, 0), (0, 1))  # edge a -> b opposite each vertex k
EMPTY_KEY = np.iinfo(np.int64).max
UNBOUNDED = np.iinfo(np.int64).max // 4
WELD_RATIO = 1.5  # more vertices than this per face: a triangle soup, weld before smoothing
WELD_BITS = 21


@dataclass
class Raster:
    """Per-pixel buffers of one rendering; row 0 is the top of the image.

    ``face``: triangle index or -1; ``depth``: distance along the view (smaller is nearer,
    +inf on background); ``normal``: unit normal in camera coordinates (x right, y up,
    z towards the viewer), turned towards the camera (zero on background).
    """

    face: np.ndarray
    depth: np.ndarray
    normal: np.ndarray
    view: View
    size: int

    @property
    def mask(self) -> np.ndarray:
        return self.face >= 0

    def world_normal(self) -> np.ndarray:
        """Normals in world coordinates."""
        return self.normal @ self.view.basis().astype(np.float32)

    def crop(self, rows: slice, cols: slice) -> Raster:
        """The buffers of a sub-rectangle (views, not copies); ``size`` stays the full image's."""
        return Raster(self.face[rows, cols], self.depth[rows, cols], self.normal[rows, cols], self.view, self.size)

    def bbox(self, pad: int = 0) -> tuple[slice, slice] | None:
        """Row and column slices around the covered pixels (grown by ``pad``), None if empty."""
        rows = np.flatnonzero(self.mask.any(axis=1))
        if len(rows) == 0:
            return None
        cols = np.flatnonzero(self.mask.any(axis=0))
        r0, r1 = max(rows[0] - pad, 0), min(rows[-1] + pad + 1, self.size)
        c0, c1 = max(cols[0] - pad, 0), min(cols[-1] + pad + 1, self.size)
        return slice(r0, r1), slice(c0, c1)


@dataclass(frozen=True)
class ShadingNormals:
    """Normals to interpolate: corner k of face f uses ``table[:, ref[k, f]]``.

    ``table`` is (3, T) unit vectors, ``ref`` (3, F) indices: flat shading points every
    corner at its face's normal, smooth shading at its vertex's, crease-aware shading at
    one of the vertex's smooth groups.
    """

    table: np.ndarray
    ref: np.ndarray

    def corners(self) -> np.ndarray:
        """(F, 3, 3) per-corner normals."""
        return np.ascontiguousarray(self.table[:, self.ref].transpose(2, 1, 0))


def _soa(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    vt = np.ascontiguousarray(np.asarray(vertices, dtype=np.float64).reshape(-1, 3).T)
    ft = np.ascontiguousarray(np.asarray(faces, dtype=np.int64).reshape(-1, 3).T)
    return vt, ft


def _normalised(v: np.ndarray) -> np.ndarray:
    norm = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    return v / np.maximum(norm, np.finfo(np.float64).tiny)


def _face_cross(vt: np.ndarray, ft: np.ndarray) -> np.ndarray:
    """(3, F) cross products (twice the area times the unit normal)."""
    x0, x1, x2 = (vt[0][ft[k]] for k in range(3))
    y0, y1, y2 = (vt[1][ft[k]] for k in range(3))
    z0, z1, z2 = (vt[2][ft[k]] for k in range(3))
    ax, ay, az = x1 - x0, y1 - y0, z1 - z0
    bx, by, bz = x2 - x0, y2 - y0, z2 - z0
    return np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx])


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit face normals (F, 3); degenerate faces get a zero normal."""
    vt, ft = _soa(vertices, faces)
    return np.ascontiguousarray(_normalised(_face_cross(vt, ft)).T)


def flat_normals(vertices: np.ndarray, faces: np.ndarray) -> ShadingNormals:
    """Every corner shaded with its face's normal."""
    vt, ft = _soa(vertices, faces)
    n = ft.shape[1]
    return ShadingNormals(_normalised(_face_cross(vt, ft)), np.tile(np.arange(n, dtype=np.int64), (3, 1)))


def vertex_normals(normals: np.ndarray, faces: np.ndarray) -> ShadingNormals:
    """Smooth shading from given per-vertex normals (e.g. marching cubes' gradients)."""
    table = _normalised(np.ascontiguousarray(np.asarray(normals, dtype=np.float64).reshape(-1, 3).T))
    return ShadingNormals(table, np.ascontiguousarray(np.asarray(faces, dtype=np.int64).reshape(-1, 3).T))


def _welded_ids(vt: np.ndarray) -> np.ndarray:
    """Index of each vertex among the distinct positions."""
    lo = vt.min(axis=1, keepdims=True)
    extent = float(np.max(vt.max(axis=1, keepdims=True) - lo)) or 1.0
    q = np.rint((vt - lo) * (((1 << WELD_BITS) - 1) / extent)).astype(np.int64)
    key = (q[0] << (2 * WELD_BITS)) | (q[1] << WELD_BITS) | q[2]
    _, inverse = np.unique(key, return_inverse=True)
    return inverse.reshape(-1)


def _corner_sums(vid: list[np.ndarray], cross: np.ndarray, n_vert: int, pick: list[np.ndarray] | None = None) -> np.ndarray:
    """Per-vertex sums (3, V) of the area-weighted face normals at each (picked) corner."""
    out = np.zeros((3, n_vert))
    for k in range(3):
        ids = vid[k] if pick is None else vid[k][pick[k]]
        for c in range(3):
            w = cross[c] if pick is None else cross[c][pick[k]]
            out[c] += np.bincount(ids, w, minlength=n_vert)
    return out


def _agree(unit: np.ndarray, mean: np.ndarray, vid: np.ndarray, cos_limit: float) -> np.ndarray:
    return unit[0] * mean[0][vid] + unit[1] * mean[1][vid] + unit[2] * mean[2][vid] >= cos_limit


def _crease_normals(vt: np.ndarray, ft: np.ndarray, smooth_deg: float) -> tuple[ShadingNormals, np.ndarray]:
    """:func:`crease_normals` on (3, V) / (3, F) arrays; also returns the face cross products."""
    n_faces, n_vert = ft.shape[1], vt.shape[1]
    cross = _face_cross(vt, ft)
    unit = _normalised(cross)
    if n_vert > WELD_RATIO * n_faces:
        ids = _welded_ids(vt)
        vid = [ids[ft[k]] for k in range(3)]
        n_vert = int(ids.max()) + 1
    else:
        vid = [ft[k] for k in range(3)]
    cos_limit = math.cos(math.radians(smooth_deg))

    total = _corner_sums(vid, cross, n_vert)
    mean = _normalised(total)
    in_first = [_agree(unit, mean, vid[k], cos_limit) for k in range(3)]
    # Corners off the mean are few on smooth meshes: sum only those, and get the smooth
    # group's own sum by subtraction.
    rest = [np.flatnonzero(~m) for m in in_first]
    rest_sum = _corner_sums(vid, cross, n_vert, rest)
    first, second = _normalised(total - rest_sum), _normalised(rest_sum)
    face = np.arange(n_faces, dtype=np.int64) + 2 * n_vert
    ref = []
    for k in range(3):
        r = np.where(in_first[k], vid[k], face)
        own = rest[k][_agree(unit[:, rest[k]], second, vid[k][rest[k]], cos_limit)]
        r[own] = vid[k][own] + n_vert
        ref.append(r)
    table = np.concatenate([first, second, unit], axis=1)
    return ShadingNormals(table, np.stack(ref)), cross


def crease_normals(vertices: np.ndarray, faces: np.ndarray, smooth_deg: float) -> ShadingNormals:
    """Crease-aware shading normals: smooth across gentle angles, sharp at creases.

    At each vertex the incident faces are split in (at most) two smooth groups: those
    within ``smooth_deg`` of the area-weighted mean normal, then those within
    ``smooth_deg`` of the mean of the rest; a corner in a group gets the group's own
    (re-averaged) mean, any other corner its face normal. That is a few bincounts,
    linear in the mesh size, and it gets the cases that matter right: a cylinder's side
    is smooth and its rim sharp, a box stays a box, a marching-cubes surface is smooth.
    Triangle soups (many more vertices than faces) are welded by position first.
    """
    vt, ft = _soa(vertices, faces)
    if ft.shape[1] == 0:
        return ShadingNormals(np.zeros((3, 0)), np.zeros((3, 0), np.int64))
    return _crease_normals(vt, ft, smooth_deg)[0]


def signed_volume(vertices: np.ndarray, faces: np.ndarray, cross: np.ndarray | None = None) -> float:
    """Signed volume of a closed mesh: positive when its faces are wound outwards."""
    vt, ft = _soa(vertices, faces)
    if cross is None:
        cross = _face_cross(vt, ft)
    v0 = [vt[c][ft[0]] for c in range(3)]
    return float((v0[0] * cross[0] + v0[1] * cross[1] + v0[2] * cross[2]).sum()) / 6.0


def prepare_mesh(
    vertices: np.ndarray, faces: np.ndarray, smooth_deg: float, check_closed: bool = True
) -> tuple[ShadingNormals, bool]:
    """Shading normals and whether back faces may be culled (closed, consistently wound outwards)."""
    vt, ft = _soa(vertices, faces)
    if ft.shape[1] == 0:
        return ShadingNormals(np.zeros((3, 0)), np.zeros((3, 0), np.int64)), False
    normals, cross = _crease_normals(vt, ft, smooth_deg)
    closed = check_closed and is_closed_oriented(ft.T, vt.shape[1]) and signed_volume(vt.T, ft.T, cross) > 0
    return normals, closed


def corner_normals(vertices: np.ndarray, faces: np.ndarray, smooth_deg: float) -> np.ndarray:
    """Crease-aware per-corner normals (F, 3, 3); see :func:`crease_normals`."""
    return crease_normals(vertices, faces, smooth_deg).corners()


def is_closed_oriented(faces: np.ndarray, n_vertices: int) -> bool:
    """Whether every directed edge a -> b is matched by a b -> a (as many times).

    Then the surface is closed and consistently wound, and (if it faces outwards, as
    generated and marching-cubes meshes do) faces turned away from the camera are
    always hidden, so the rasteriser may skip them. A few sorts, no topology library.
    """
    ft = np.asarray(faces, dtype=np.int64).reshape(-1, 3).T
    if ft.shape[1] == 0:
        return False
    src = ft.reshape(-1)
    dst = np.concatenate([ft[1], ft[2], ft[0]])
    n = int(n_vertices)
    return bool(np.array_equal(np.sort(src * n + dst), np.sort(dst * n + src)))


def _ceil_div(a: np.ndarray, b) -> np.ndarray:
    return -((-a) // b)


def _blank(view: View, size: int) -> Raster:
    return Raster(
        face=np.full((size, size), -1, np.int32),
        depth=np.full((size, size), np.inf, np.float32),
        normal=np.zeros((size, size, 3), np.float32),
        view=view,
        size=size,
    )


_scratch = threading.local()


def _key_buffer(n: int) -> np.ndarray:
    """A reused z-buffer of n int64 keys, reset to empty (fresh pages cost more than the fill)."""
    buf = getattr(_scratch, "keys", None)
    if buf is None or len(buf) != n:
        buf = np.empty(n, np.int64)
        _scratch.keys = buf
    buf.fill(EMPTY_KEY)
    return buf


def _ranges(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For counts c_i: the owner i of each of sum(c) items and its rank 0..c_i-1 within i."""
    owner = np.repeat(np.arange(len(counts)), counts)
    starts = np.cumsum(counts) - counts
    rank = np.arange(len(owner)) - starts[owner]
    return owner, rank


def _floor_div(e: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Exact floor(e / d) for int64 e and positive int64 d below 2^53.

    A float division is correctly rounded, so it can only land on the next integer when
    the true quotient sits just below it; one integer check undoes that.
    """
    q = np.floor(e / d).astype(np.int64)
    q -= q * d > e
    return q


def rasterize(
    vertices: np.ndarray,
    faces: np.ndarray,
    view: View,
    size: int,
    normals: ShadingNormals | None = None,
    cull_back: bool = False,
) -> Raster:
    """Rasterise a triangle mesh seen from ``view`` into ``size`` x ``size`` buffers.

    Without ``normals`` each pixel gets its face's normal. ``cull_back`` skips faces
    wound away from the camera: only for closed, outward-wound meshes (see
    :func:`is_closed_oriented`); otherwise every face is drawn (meshes from files are
    often inconsistently wound) and normals are turned towards the camera. Faces with
    non-finite or far off-screen vertices are skipped.
    """
    size = int(size)
    vt, ft = _soa(vertices, faces)
    n_faces = ft.shape[1]
    if n_faces == 0 or vt.shape[1] == 0:
        return _blank(view, size)
    sub = 1 << SUBPIXEL_BITS
    half = sub // 2

    px, py, pz = view.project(vt.T, size)
    ok_v = np.isfinite(px) & np.isfinite(py) & np.isfinite(pz)
    ok_v &= (np.abs(px) < MAX_COORD_PX) & (np.abs(py) < MAX_COORD_PX)
    if not ok_v.any():
        return _blank(view, size)
    gx = np.rint(np.where(ok_v, px, 0.0) * sub).astype(np.int64)
    gy = np.rint(np.where(ok_v, py, 0.0) * sub).astype(np.int64)
    z_lo, z_hi = float(pz[ok_v].min()), float(pz[ok_v].max())
    z_scale = ((1 << DEPTH_BITS) - 1) / max(z_hi - z_lo, 1e-12)
    qz = np.rint((np.where(ok_v, pz, z_lo) - z_lo) * z_scale)

    fx = [gx[ft[k]] for k in range(3)]
    fy = [gy[ft[k]] for k in range(3)]
    area2 = (fx[1] - fx[0]) * (fy[2] - fy[0]) - (fy[1] - fy[0]) * (fx[2] - fx[0])
    xmin = np.minimum(np.minimum(fx[0], fx[1]), fx[2])
    xmax = np.maximum(np.maximum(fx[0], fx[1]), fx[2])
    ymin = np.minimum(np.minimum(fy[0], fy[1]), fy[2])
    ymax = np.maximum(np.maximum(fy[0], fy[1]), fy[2])
    i0 = np.maximum(_ceil_div(xmin - half, sub), 0)
    i1 = np.minimum((xmax - half) // sub, size - 1)
    j0 = np.maximum(_ceil_div(ymin - half, sub), 0)
    j1 = np.minimum((ymax - half) // sub, size - 1)
    keep = ok_v[ft[0]] & ok_v[ft[1]] & ok_v[ft[2]] & (i1 >= i0) & (j1 >= j0)
    # In image coordinates (y down) a face wound counter-clockwise towards the camera has area2 < 0.
    keep &= (area2 < 0) if cull_back else (area2 != 0)
    tri = np.flatnonzero(keep)
    if len(tri) == 0:
        return _blank(view, size)

    # From here on, triangles are numbered 0..n-1 among the kept ones (tri maps back).
    fx = [c[tri] for c in fx]
    fy = [c[tri] for c in fy]
    area2, i0, j0 = area2[tri], i0[tri], j0[tri]
    width, height = i1[tri] - i0 + 1, j1[tri] - j0 + 1
    zk = [qz[ft[k][tri]] for k in range(3)]

    # Edge function of the edge a -> b opposite vertex k, at the triangle's first pixel
    # centre (i0, j0), and its steps per pixel in x and y; the inside is E >= 0 for every
    # k whatever the winding. E_k / |area| are the barycentric weights.
    sign = np.sign(area2)
    cx0, cy0 = i0 * sub + half, j0 * sub + half
    base, step_x, step_y = [], [], []
    for a, b in EDGES:
        ca = (fy[a] - fy[b]) * sign
        cb = (fx[b] - fx[a]) * sign
        base.append(ca * (cx0 - fx[a]) + cb * (cy0 - fy[a]))
        step_x.append(ca * sub)
        step_y.append(cb * sub)
    area_abs = np.abs(area2).astype(np.float64)
    dz_dx = (step_x[0] * zk[0] + step_x[1] * zk[1] + step_x[2] * zk[2]) / area_abs

    # Spans: for every row of every triangle, the exact run of pixel centres inside it:
    # e + a x >= 0 gives x >= -floor(e / a) where a > 0, x <= floor(e / -a) where a < 0.
    row_tri, dj = _ranges(height)
    lo = np.zeros(len(row_tri), np.int64)
    hi = width[row_tri] - 1
    for k in range(3):
        e = base[k][row_tri] + step_y[k][row_tri] * dj
        a = step_x[k][row_tri]
        flat = a == 0
        m = _floor_div(e, np.abs(a) + flat)
        np.maximum(lo, -m, out=lo, where=a > 0)
        np.minimum(hi, m, out=hi, where=a < 0)
        hi[flat & (e < 0)] = -1  # a row entirely outside this edge
    count = np.maximum(hi - lo + 1, 0)
    # Depth along a row is linear: start value and slope from the triangle's plane.
    z0 = (base[0] * zk[0] + base[1] * zk[1] + base[2] * zk[2]) / area_abs
    dz_dy = (step_y[0] * zk[0] + step_y[1] * zk[1] + step_y[2] * zk[2]) / area_abs
    dzx = dz_dx[row_tri]
    first_z = z0[row_tri] + dz_dy[row_tri] * dj + dzx * lo
    first_pix = (j0 * size + i0)[row_tri] + dj * size + lo

    owner, rank = _ranges(count)
    pix = first_pix[owner] + rank
    z = np.maximum(first_z[owner] + dzx[owner] * rank, 0.0)
    id_bits = max(1, len(tri).bit_length())
    key = ((z * (1 << DEPTH_FRACTION_BITS)).astype(np.int64) << id_bits) | row_tri[owner]
    keys = _key_buffer(size * size)
    np.minimum.at(keys, pix, key)

    covered = np.flatnonzero(keys != EMPTY_KEY)
    kv = keys[covered]
    t = kv & ((1 << id_bits) - 1)  # local triangle index
    f = tri[t]
    out = _blank(view, size)
    out.face.reshape(-1)[covered] = f
    out.depth.reshape(-1)[covered] = (kv >> id_bits) / float(1 << DEPTH_FRACTION_BITS) / z_scale + z_lo

    # Per-pixel normals: exact barycentrics (the edge functions again) times corner normals.
    if normals is None:
        table = _normalised(_face_cross(vt, ft[:, f]))
        refs = [np.arange(len(f))] * 3
    else:
        table = normals.table
        refs = [normals.ref[k][f] for k in range(3)]
    di = covered % size - i0[t]
    dj_pix = covered // size - j0[t]
    n = np.zeros((3, len(covered)), np.float64)
    for k in range(3):
        w = (base[k][t] + step_x[k][t] * di + step_y[k][t] * dj_pix).astype(np.float64)
        for c in range(3):
            n[c] += w * table[c][refs[k]]
    n = _normalised(n)
    basis = view.basis()
    n = np.stack([basis[r, 0] * n[0] + basis[r, 1] * n[1] + basis[r, 2] * n[2] for r in range(3)])  # camera
    n[:, n[2] < 0] *= -1.0
    out.normal.reshape(-1, 3)[covered] = n.T
    return out
