"""Solid primitives with exact signed distance functions, the bricks of the shape world.

Every primitive is a small frozen record with a ``part`` label (the PartNet-style name of
the part it belongs to), an exact, vectorised float32 SDF (negative inside), a conservative
axis-aligned bounding box, a similarity transform (used to normalise a shape into the unit
cube) and a triangle mesh for rendering. Formulas follow Inigo Quilez's catalogue of
distance functions; each is exact, so the union (minimum) of primitives is exact outside
the solid and a bound inside it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # trimesh (and scipy with it) is imported where used: the window opens sooner
    import trimesh

Array = np.ndarray

# Triangle budget for round primitives' render meshes: enough facets to read as round in a
# 256 px sketch, few enough to keep a whole chair under ~20k triangles.
CYLINDER_SECTIONS = 24
CAPSULE_COUNT = (10, 16)
MESH_VOXELS_MAX = 40  # marching-cubes resolution cap for primitives meshed from their SDF
MESH_VOXELS_MIN = 3
MESH_POINTS_MAX = 40000
# Roundings below this (unit-cube units, under half a pixel in a 256 px sketch) are not meshed: the
# render mesh is a plain box, the SDF keeps the rounding
RENDER_ROUNDING_MIN = 0.002


def _f32(x) -> Array:
    return np.asarray(x, dtype=np.float32)


def _length(v: Array) -> Array:
    return np.sqrt(np.einsum("...i,...i->...", v, v))


def rotation(yaw: float = 0.0, pitch: float = 0.0, roll: float = 0.0) -> Array:
    """Rotation matrix R = Ry(yaw) @ Rx(pitch) @ Rz(roll) (radians; y is up)."""
    cy, sy = np.cos(yaw), np.sin(yaw)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cr, sr = np.cos(roll), np.sin(roll)
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rx = np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    rz = np.array([[cr, -sr, 0], [sr, cr, 0], [0, 0, 1]])
    return (ry @ rx @ rz).astype(np.float64)


class Primitive:
    """Interface shared by all primitives (see the module docstring)."""

    part: str

    def sdf(self, p: Array) -> Array:  # (N, 3) float32 -> (N,) float32
        raise NotImplementedError

    def aabb(self) -> tuple[Array, Array]:
        raise NotImplementedError

    def transformed(self, scale: float, offset: Array) -> Primitive:
        """The primitive after x -> scale * x + offset (a similarity: the SDF scales too)."""
        raise NotImplementedError

    def key(self) -> tuple:
        """A hashable identity: two primitives with equal keys are the same solid."""
        raise NotImplementedError

    def mesh(self) -> trimesh.Trimesh:
        return _sdf_mesh(self)


def _key(*values) -> tuple:
    out = []
    for v in values:
        if isinstance(v, str):
            out.append(v)
        else:
            out.extend(np.round(np.ravel(np.asarray(v, dtype=np.float64)), 7).tolist())
    return tuple(out)


@dataclass(frozen=True, eq=False)
class Box(Primitive):
    """A (rounded) box: centre, half extents, optional rotation, edge rounding radius."""

    center: Array
    half: Array
    part: str
    rot: Array = field(default_factory=lambda: np.eye(3))
    rounding: float = 0.0

    def sdf(self, p: Array) -> Array:
        local = (p - _f32(self.center)) @ _f32(self.rot)
        q = np.abs(local) - (_f32(self.half) - np.float32(self.rounding))
        outside = _length(np.maximum(q, 0.0))
        inside = np.minimum(q.max(axis=-1), 0.0)
        return (outside + inside - np.float32(self.rounding)).astype(np.float32)

    def corners(self) -> Array:
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return np.asarray(self.center) + (signs * np.asarray(self.half)) @ np.asarray(self.rot).T

    def aabb(self):
        c = self.corners()
        return c.min(axis=0), c.max(axis=0)

    def transformed(self, scale, offset):
        return replace(
            self,
            center=scale * np.asarray(self.center) + offset,
            half=scale * np.asarray(self.half),
            rounding=scale * self.rounding,
        )

    def key(self):
        return _key("box", self.part, self.center, self.half, self.rot, self.rounding)

    def mesh(self):
        import trimesh

        if self.rounding > RENDER_ROUNDING_MIN:
            return _sdf_mesh(self)
        m = trimesh.creation.box(extents=2 * np.asarray(self.half))
        tf = np.eye(4)
        tf[:3, :3] = self.rot
        tf[:3, 3] = self.center
        m.apply_transform(tf)
        return m


@dataclass(frozen=True, eq=False)
class Slab(Primitive):
    """A vertical extrusion (along y) of a 2D rounded rectangle: table tops, seats, disks.

    ``corner`` is the 2D corner radius: 0 gives a box, min(half_x, half_z) a stadium, and
    equal half extents with that radius a disk.
    """

    center: Array
    half: Array  # (hx, hy, hz)
    part: str
    corner: float = 0.0

    def sdf(self, p: Array) -> Array:
        local = p - _f32(self.center)
        hx, hy, hz = (np.float32(v) for v in self.half)
        r = np.float32(self.corner)
        qx = np.abs(local[:, 0]) - hx + r
        qz = np.abs(local[:, 2]) - hz + r
        d2 = np.sqrt(np.maximum(qx, 0) ** 2 + np.maximum(qz, 0) ** 2) + np.minimum(np.maximum(qx, qz), 0) - r
        dy = np.abs(local[:, 1]) - hy
        outside = np.sqrt(np.maximum(d2, 0) ** 2 + np.maximum(dy, 0) ** 2)
        return (outside + np.minimum(np.maximum(d2, dy), 0)).astype(np.float32)

    def aabb(self):
        c, h = np.asarray(self.center), np.asarray(self.half)
        return c - h, c + h

    def transformed(self, scale, offset):
        return replace(
            self,
            center=scale * np.asarray(self.center) + offset,
            half=scale * np.asarray(self.half),
            corner=scale * self.corner,
        )

    def key(self):
        return _key("slab", self.part, self.center, self.half, self.corner)

    def mesh(self):
        if self.corner <= 1e-9:
            return Box(self.center, self.half, self.part).mesh()
        return _extruded_mesh(self)


@dataclass(frozen=True, eq=False)
class _Segment(Primitive):
    """A primitive around the segment a-b with one radius (cylinders, capsules)."""

    a: Array
    b: Array
    radius: float
    part: str

    def aabb(self):
        ends = np.stack([self.a, self.b])
        return ends.min(axis=0) - self.radius, ends.max(axis=0) + self.radius

    def transformed(self, scale, offset):
        return replace(
            self,
            a=scale * np.asarray(self.a) + offset,
            b=scale * np.asarray(self.b) + offset,
            radius=scale * self.radius,
        )


@dataclass(frozen=True, eq=False)
class Cylinder(_Segment):
    """A capped cylinder between two points."""

    def sdf(self, p: Array) -> Array:
        a, b = _f32(self.a), _f32(self.b)
        ba = b - a
        pa = p - a
        baba = np.float32(ba @ ba)
        paba = pa @ ba
        x = _length(pa * baba - paba[:, None] * ba) - np.float32(self.radius) * baba
        y = np.abs(paba - baba * 0.5) - baba * 0.5
        x2 = x * x
        y2 = y * y * baba
        d = np.where(
            np.maximum(x, y) < 0,
            -np.minimum(x2, y2),
            np.where(x > 0, x2, 0) + np.where(y > 0, y2, 0),
        )
        return (np.sign(d) * np.sqrt(np.abs(d)) / baba).astype(np.float32)

    def key(self):
        return _key("cyl", self.part, self.a, self.b, self.radius)

    def mesh(self):
        import trimesh

        return trimesh.creation.cylinder(
            radius=self.radius,
            segment=np.stack([self.a, self.b]),
            sections=CYLINDER_SECTIONS,
        )


@dataclass(frozen=True, eq=False)
class Capsule(_Segment):
    """A segment swept by a sphere; a == b gives a sphere."""

    def sdf(self, p: Array) -> Array:
        a, b = _f32(self.a), _f32(self.b)
        pa = p - a
        ba = b - a
        denom = np.float32(max(float(ba @ ba), 1e-12))
        h = np.clip((pa @ ba) / denom, 0.0, 1.0)
        return (_length(pa - h[:, None] * ba) - np.float32(self.radius)).astype(np.float32)

    def key(self):
        return _key("cap", self.part, self.a, self.b, self.radius)

    def mesh(self):
        import trimesh

        a, b = np.asarray(self.a, float), np.asarray(self.b, float)
        length = float(np.linalg.norm(b - a))
        if length < 1e-9:
            m = trimesh.creation.icosphere(subdivisions=2, radius=self.radius)
            m.apply_translation(a)
            return m
        m = trimesh.creation.capsule(height=length, radius=self.radius, count=CAPSULE_COUNT)
        # trimesh's capsule is centred on the origin along z
        tf = trimesh.geometry.align_vectors([0, 0, 1], (b - a) / length)
        tf[:3, 3] = (a + b) / 2
        m.apply_transform(tf)
        return m


@dataclass(frozen=True, eq=False)
class RoundCone(Primitive):
    """Two spheres of radii r1 (at a) and r2 (at b) and the cone tangent to both."""

    a: Array
    b: Array
    r1: float
    r2: float
    part: str

    def sdf(self, p: Array) -> Array:
        a, b = _f32(self.a), _f32(self.b)
        r1, r2 = np.float32(self.r1), np.float32(self.r2)
        ba = b - a
        l2 = np.float32(ba @ ba)
        rr = r1 - r2
        a2 = l2 - rr * rr
        il2 = np.float32(1.0) / l2
        pa = p - a
        y = pa @ ba
        z = y - l2
        v = pa * l2 - y[:, None] * ba
        x2 = np.einsum("ij,ij->i", v, v)
        y2 = y * y * l2
        z2 = z * z * l2
        k = np.sign(rr) * rr * rr * x2
        d_b = np.sqrt(x2 + z2) * il2 - r2
        d_a = np.sqrt(x2 + y2) * il2 - r1
        d_side = (np.sqrt(x2 * a2 * il2) + y * rr) * il2 - r1
        out = np.where(np.sign(z) * a2 * z2 > k, d_b, np.where(np.sign(y) * a2 * y2 < k, d_a, d_side))
        return out.astype(np.float32)

    def aabb(self):
        lo = np.minimum(np.asarray(self.a) - self.r1, np.asarray(self.b) - self.r2)
        hi = np.maximum(np.asarray(self.a) + self.r1, np.asarray(self.b) + self.r2)
        return lo, hi

    def transformed(self, scale, offset):
        return replace(
            self,
            a=scale * np.asarray(self.a) + offset,
            b=scale * np.asarray(self.b) + offset,
            r1=scale * self.r1,
            r2=scale * self.r2,
        )

    def key(self):
        return _key("rcone", self.part, self.a, self.b, self.r1, self.r2)


@dataclass(frozen=True, eq=False)
class Torus(Primitive):
    """A torus around a local y axis, placed by centre and rotation."""

    center: Array
    major: float
    minor: float
    part: str
    rot: Array = field(default_factory=lambda: np.eye(3))

    def sdf(self, p: Array) -> Array:
        local = (p - _f32(self.center)) @ _f32(self.rot)
        qx = np.sqrt(local[:, 0] ** 2 + local[:, 2] ** 2) - np.float32(self.major)
        return (np.sqrt(qx * qx + local[:, 1] ** 2) - np.float32(self.minor)).astype(np.float32)

    def aabb(self):
        r = self.major + self.minor
        c = np.asarray(self.center)
        return c - r, c + r

    def transformed(self, scale, offset):
        return replace(
            self,
            center=scale * np.asarray(self.center) + offset,
            major=scale * self.major,
            minor=scale * self.minor,
        )

    def key(self):
        return _key("torus", self.part, self.center, self.major, self.minor, self.rot)


@dataclass(frozen=True, eq=False)
class Prism(Primitive):
    """A convex polygon extruded into a slab, with rounded edges: tapered and delta wings, raked cabins.

    ``outline`` (K, 2) lists the polygon's corners (local x, local z) in order, either way
    round; the slab is ``2 * half_y`` thick along local y; ``rot`` places the local frame
    (world = center + rot @ local, as for :class:`Box`). ``rounding`` rounds every edge
    inwards, so the solid keeps its outline and thickness: the exact SDF is that of the
    polygon inset by ``rounding`` (its edges moved in, corners re-intersected), extruded
    and grown back by ``rounding``. The rounding must stay below half the thickness and
    the polygon's inradius.
    """

    center: Array
    outline: Array
    half_y: float
    part: str
    rot: Array = field(default_factory=lambda: np.eye(3))
    rounding: float = 0.0

    def sdf(self, p: Array) -> Array:
        local = (p - _f32(self.center)) @ _f32(self.rot)
        r = np.float32(self.rounding)
        d2 = _convex_polygon_sdf(_f32(_inset_polygon(self.outline, self.rounding)), local[:, [0, 2]])
        dy = np.abs(local[:, 1]) - (np.float32(self.half_y) - r)
        outside = np.sqrt(np.maximum(d2, 0.0) ** 2 + np.maximum(dy, 0.0) ** 2)
        return (outside + np.minimum(np.maximum(d2, dy), 0.0) - r).astype(np.float32)

    def corners(self) -> Array:
        xz = np.asarray(self.outline, dtype=np.float64)
        local = np.concatenate([np.column_stack([xz[:, 0], np.full(len(xz), s * self.half_y), xz[:, 1]]) for s in (-1, 1)])
        return np.asarray(self.center) + local @ np.asarray(self.rot).T

    def aabb(self):
        c = self.corners()
        return c.min(axis=0), c.max(axis=0)

    def transformed(self, scale, offset):
        return replace(
            self,
            center=scale * np.asarray(self.center) + offset,
            outline=scale * np.asarray(self.outline),
            half_y=scale * self.half_y,
            rounding=scale * self.rounding,
        )

    def key(self):
        return _key("prism", self.part, self.center, self.outline, self.half_y, self.rot, self.rounding)

    def mesh(self):
        import trimesh

        if self.rounding > RENDER_ROUNDING_MIN:
            # marching cubes in the slab's own frame, where its thickness is the thin side of
            # the grid: a thin wing turned by sweep and dihedral would slip between voxels
            local = replace(self, center=np.zeros(3), rot=np.eye(3))
            m = _sdf_mesh(local)
            tf = np.eye(4)
            tf[:3, :3] = self.rot
            tf[:3, 3] = self.center
            m.apply_transform(tf)
            return m
        xz = _counter_clockwise(np.asarray(self.outline, dtype=np.float64))
        n = len(xz)
        bottom = np.column_stack([xz[:, 0], np.full(n, -self.half_y), xz[:, 1]])
        top = bottom * [1.0, -1.0, 1.0]
        verts = np.vstack([bottom, top]) @ np.asarray(self.rot).T + np.asarray(self.center)
        i = np.arange(n)
        j = (i + 1) % n
        sides = np.concatenate([np.column_stack([i, j, n + j]), np.column_stack([i, n + j, n + i])])
        fan = np.arange(1, n - 1)
        caps = np.concatenate(
            [np.column_stack([np.zeros(n - 2, int), fan, fan + 1]), np.column_stack([np.full(n - 2, n), n + fan + 1, n + fan])]
        )
        mesh = trimesh.Trimesh(verts, np.concatenate([sides, caps]), process=False)
        mesh.fix_normals()
        return mesh


# local (x, y, z) -> world (y, z, x): a Prism's outline (local x, z) becomes a side
# profile (world z, y) and its thickness (local y) runs across the shape (world x)
SIDE_ON = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])


def side_prism(profile, half_x: float, part: str, rounding: float = 0.0, x: float = 0.0) -> Prism:
    """A convex side profile, corners (z, y) in world units, extruded across ``x +- half_x``.

    A car's raked greenhouse or a light aircraft's cabin: shapes drawn from the side.
    """
    return Prism(np.array([x, 0.0, 0.0]), np.asarray(profile, dtype=np.float64), half_x, part, SIDE_ON, rounding)


def _counter_clockwise(xz: Array) -> Array:
    """The polygon's corners in counter-clockwise order (positive area in the (x, z) plane)."""
    x, z = xz[:, 0], xz[:, 1]
    area = float(np.sum(x * np.roll(z, -1) - np.roll(x, -1) * z))
    return xz if area > 0 else xz[::-1]


def _inset_polygon(outline, distance: float) -> Array:
    """A convex polygon with every edge moved ``distance`` inwards (corners re-intersected)."""
    xz = _counter_clockwise(np.asarray(outline, dtype=np.float64))
    if distance <= 0.0:
        return xz
    edges = np.roll(xz, -1, axis=0) - xz
    normals = np.column_stack([-edges[:, 1], edges[:, 0]]) / np.linalg.norm(edges, axis=1)[:, None]  # inward
    offsets = np.einsum("ij,ij->i", normals, xz) + distance
    prev_n, prev_c = np.roll(normals, 1, axis=0), np.roll(offsets, 1)
    # corner k joins edge k-1 and edge k: solve both offset lines n . x = c
    det = prev_n[:, 0] * normals[:, 1] - prev_n[:, 1] * normals[:, 0]
    x = (prev_c * normals[:, 1] - offsets * prev_n[:, 1]) / det
    z = (prev_n[:, 0] * offsets - normals[:, 0] * prev_c) / det
    return np.column_stack([x, z])


def _convex_polygon_sdf(verts: Array, q: Array) -> Array:
    """Exact signed distance in 2D from points ``q`` (N, 2) to a counter-clockwise convex polygon."""
    d2 = np.full(len(q), np.inf, dtype=np.float32)
    inside = np.ones(len(q), dtype=bool)
    for k in range(len(verts)):
        a, e = verts[k], verts[(k + 1) % len(verts)] - verts[k]
        w = q - a
        t = np.clip((w @ e) / np.float32(e @ e), 0.0, 1.0)
        b = w - t[:, None] * e
        np.minimum(d2, np.einsum("ij,ij->i", b, b), out=d2)
        inside &= e[0] * w[:, 1] - e[1] * w[:, 0] >= 0
    d = np.sqrt(d2)
    return np.where(inside, -d, d).astype(np.float32)


def _sdf_mesh(prim: Primitive) -> trimesh.Trimesh:
    """Mesh a primitive by marching cubes on a small grid around it (round shapes)."""
    import trimesh
    from skimage.measure import marching_cubes

    lo, hi = prim.aabb()
    extent = np.asarray(hi) - np.asarray(lo)
    # at least MESH_VOXELS_MIN across the thinnest side (thin plates stay smooth), at
    # least MESH_VOXELS_MAX along the longest, within a budget of grid points
    voxel = min(float(extent.min()) / MESH_VOXELS_MIN, float(extent.max()) / MESH_VOXELS_MAX)
    voxel = max(voxel, float(np.prod(extent) / MESH_POINTS_MAX) ** (1 / 3))
    pad = 1.5 * voxel
    lo, hi = np.asarray(lo) - pad, np.asarray(hi) + pad
    counts = np.maximum(np.ceil((hi - lo) / voxel).astype(int) + 1, 3)
    axes = [np.linspace(lo[i], hi[i], counts[i], dtype=np.float32) for i in range(3)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    vol = prim.sdf(pts).reshape(counts)
    spacing = tuple(float(a[1] - a[0]) for a in axes)
    verts, faces, _, _ = marching_cubes(vol, 0.0, spacing=spacing)
    return trimesh.Trimesh(verts + lo, faces, process=False)


@lru_cache(maxsize=64)
def _unit_rounded_rect(ratio_x: float, ratio_z: float, segments: int) -> Array:
    """Outline of a rounded rectangle with half extents (rx, rz) and corner radius 1."""
    pts = []
    for cx, cz, start in ((1, 1, 0.0), (-1, 1, 0.5), (-1, -1, 1.0), (1, -1, 1.5)):
        ang = np.pi * (start + np.linspace(0, 0.5, segments))
        pts.append(np.stack([cx * (ratio_x - 1) + np.cos(ang), cz * (ratio_z - 1) + np.sin(ang)], -1))
    return np.concatenate(pts)


def _extruded_mesh(slab: Slab) -> trimesh.Trimesh:
    import trimesh

    hx, hy, hz = (float(v) for v in slab.half)
    r = min(float(slab.corner), hx, hz)
    outline = _unit_rounded_rect(round(hx / r, 6), round(hz / r, 6), 10) * r
    n = len(outline)
    bottom = np.column_stack([outline[:, 0], np.full(n, -hy), outline[:, 1]])
    top = bottom.copy()
    top[:, 1] = hy
    verts = np.vstack([bottom, top, [[0, -hy, 0], [0, hy, 0]]]) + np.asarray(slab.center)
    i = np.arange(n)
    j = (i + 1) % n
    sides = np.concatenate([np.column_stack([i, j, n + j]), np.column_stack([i, n + j, n + i])])
    caps_b = np.column_stack([np.full(n, 2 * n), j, i])
    caps_t = np.column_stack([np.full(n, 2 * n + 1), n + i, n + j])
    faces = np.concatenate([sides[:, ::-1], caps_b[:, ::-1], caps_t[:, ::-1]])
    mesh = trimesh.Trimesh(verts, faces, process=False)
    mesh.fix_normals()
    return mesh


CHAIN_MESH_SECTIONS = 16  # facets around a profiled leg's render mesh
CHAIN_MESH_MIN_RINGS = 2  # rings along each of its cones, at least
CHAIN_MESH_MAX_RINGS = 8  # and at most (a cone's side is straight)
CHAIN_MESH_CAP_RINGS = 5  # rings over each round end


@dataclass(frozen=True, eq=False)
class Chain(Primitive):
    """A union of primitives that make one part (a turned or curved leg): one primitive."""

    pieces: tuple[Primitive, ...]
    part: str

    def sdf(self, p):
        out = self.pieces[0].sdf(p)
        for piece in self.pieces[1:]:
            out = np.minimum(out, piece.sdf(p))
        return out.astype(np.float32)

    def aabb(self):
        boxes = [piece.aabb() for piece in self.pieces]
        return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)

    def transformed(self, scale, offset):
        return replace(self, pieces=tuple(piece.transformed(scale, offset) for piece in self.pieces))

    def key(self):
        return ("chain", self.part, *(k for piece in self.pieces for k in piece.key()))

    def mesh(self):
        # the run of round cones is swept as one tube (marching cubes on each small cone
        # would cost tens of thousands of triangles a leg); other pieces mesh themselves
        import trimesh

        cones = [piece for piece in self.pieces if isinstance(piece, RoundCone)]
        meshes = [piece.mesh() for piece in self.pieces if not isinstance(piece, RoundCone)]
        if cones:
            meshes.append(_cone_run_mesh(cones))
        return meshes[0] if len(meshes) == 1 else trimesh.util.concatenate(meshes)


def _section_radius(cone: RoundCone, x: np.ndarray) -> np.ndarray:
    """The radius of a round cone's cross-section through points ``x`` (across its axis)."""
    a, b = np.asarray(cone.a, float), np.asarray(cone.b, float)
    length = max(float(np.linalg.norm(b - a)), 1e-12)
    u = (b - a) / length
    h = (x - a) @ u
    sin_t = float(np.clip((cone.r1 - cone.r2) / length, -1.0, 1.0))
    cos_t = np.sqrt(1.0 - sin_t**2)
    ha, hb = cone.r1 * sin_t, length + cone.r2 * sin_t  # where the cone touches its spheres
    side = cone.r1 * cos_t + (h - ha) * (cone.r2 - cone.r1) * cos_t / max(hb - ha, 1e-12)
    sphere_a = np.sqrt(np.maximum(cone.r1**2 - h**2, 0.0))
    sphere_b = np.sqrt(np.maximum(cone.r2**2 - (h - length) ** 2, 0.0))
    return np.where(h < ha, sphere_a, np.where(h > hb, sphere_b, side))


def _cone_run_mesh(cones: list[RoundCone]) -> trimesh.Trimesh:
    """A closed tube through a run of round cones joined end to end, round at both ends."""
    import trimesh

    centers, tangents, owner = [], [], []
    for i, cone in enumerate(cones):
        a, b = np.asarray(cone.a, float), np.asarray(cone.b, float)
        length = max(float(np.linalg.norm(b - a)), 1e-12)
        u = (b - a) / length
        n = int(np.clip(np.ceil(length / (0.5 * max(cone.r1, cone.r2))), CHAIN_MESH_MIN_RINGS, CHAIN_MESH_MAX_RINGS))
        hs = np.linspace(0.0, length, n + 1)[(0 if i == 0 else 1) :]
        cap = np.cos(np.linspace(0.0, np.pi / 2, CHAIN_MESH_CAP_RINGS + 1))[:-1]  # 1 .. near 0
        if i == 0:
            hs = np.concatenate([-cone.r1 * cap, hs])
        if i == len(cones) - 1:
            hs = np.concatenate([hs, length + cone.r2 * cap[::-1]])
        centers.append(a + hs[:, None] * u)
        tangents.append(np.repeat(u[None], len(hs), axis=0))
        owner.append(np.full(len(hs), i))
    c, tan, own = np.concatenate(centers), np.concatenate(tangents), np.concatenate(owner)
    radius = np.zeros(len(c))
    for j, cone in enumerate(cones):
        near = np.abs(own - j) <= 1
        radius[near] = np.maximum(radius[near], _section_radius(cone, c[near]))
    radius[0] = radius[-1] = 0.0  # the poles close the tube
    # rings in frames carried along the run (parallel transport), so a curved leg does not twist
    ref = np.array([1.0, 0.0, 0.0]) if abs(tan[0][0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    normal = np.cross(tan[0], ref)
    normal /= np.linalg.norm(normal)
    ang = 2 * np.pi * np.arange(CHAIN_MESH_SECTIONS) / CHAIN_MESH_SECTIONS
    rings = []
    for k in range(len(c)):
        normal = normal - (normal @ tan[k]) * tan[k]
        normal /= np.linalg.norm(normal)
        binormal = np.cross(tan[k], normal)
        rings.append(c[k] + radius[k] * (np.cos(ang)[:, None] * normal + np.sin(ang)[:, None] * binormal))
    verts = np.concatenate(rings)
    s = CHAIN_MESH_SECTIONS
    ring, around = np.meshgrid(np.arange(len(c) - 1), np.arange(s), indexing="ij")
    v00, v01 = ring * s + around, ring * s + (around + 1) % s
    v10, v11 = v00 + s, v01 + s
    faces = np.concatenate([np.stack([v00, v10, v11], -1).reshape(-1, 3), np.stack([v00, v11, v01], -1).reshape(-1, 3)])
    mesh = trimesh.Trimesh(verts, faces, process=False)
    mesh.merge_vertices()  # the poles' rings collapse to one point each
    mesh.update_faces(mesh.nondegenerate_faces())
    if mesh.volume < 0:
        mesh.invert()
    return mesh
