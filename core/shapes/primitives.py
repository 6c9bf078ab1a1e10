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

import numpy as np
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


def _sdf_mesh(prim: Primitive) -> trimesh.Trimesh:
    """Mesh a primitive by marching cubes on a small grid around it (round shapes)."""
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
