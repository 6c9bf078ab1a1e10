"""Stand-in shapes for the sketch tests: trimesh compositions in the world's conventions.

They let the renderer be tested without the procedural world (y up, front +z, unit cube)
and give exact control over one part (a chair's armrests) for the region tests.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh


def _box(center, extents) -> trimesh.Trimesh:
    m = trimesh.creation.box(extents=extents)
    m.apply_translation(center)
    return m


def _cylinder(a, b, radius) -> trimesh.Trimesh:
    return trimesh.creation.cylinder(radius=radius, segment=np.array([a, b], float), sections=24)


def box_chair(armrests: bool = True, stretchers: bool = True) -> trimesh.Trimesh:
    """A chair of boxes: seat at y=0, back behind (-z), legs down to y=-0.45."""
    parts = [_box((0, 0.0, 0), (0.42, 0.05, 0.4)), _box((0, 0.24, -0.18), (0.42, 0.44, 0.04))]
    for x in (-0.18, 0.18):
        for z in (-0.17, 0.17):
            parts.append(_box((x, -0.235, z), (0.04, 0.42, 0.04)))
    if stretchers:
        parts += [_box((x, -0.33, 0), (0.025, 0.025, 0.34)) for x in (-0.18, 0.18)]
    if armrests:
        for x in (-0.2, 0.2):
            parts.append(_box((x, 0.16, 0.0), (0.04, 0.03, 0.36)))
            parts.append(_box((x, 0.09, 0.15), (0.03, 0.14, 0.03)))
    return trimesh.util.concatenate(parts)


def chair_armrest_box() -> tuple[np.ndarray, np.ndarray]:
    """Bounding box (lo, hi) of :func:`box_chair`'s armrests."""
    return np.array([-0.22, 0.02, -0.18]), np.array([0.22, 0.175, 0.18])


def box_table() -> trimesh.Trimesh:
    parts = [_box((0, 0.2, 0), (0.9, 0.05, 0.6))]
    parts += [_box((x, -0.1, z), (0.05, 0.55, 0.05)) for x in (-0.4, 0.4) for z in (-0.25, 0.25)]
    parts.append(_box((0, -0.25, 0), (0.8, 0.03, 0.5)))
    return trimesh.util.concatenate(parts)


def standin_airplane() -> trimesh.Trimesh:
    body = trimesh.creation.capsule(height=0.7, radius=0.06, count=[16, 16])
    body.apply_translation((0, 0, -0.35))  # capsule runs along +z
    wing = _box((0, 0, 0.02), (0.9, 0.02, 0.16))
    tail = _box((0, 0, -0.36), (0.32, 0.015, 0.08))
    fin = _box((0, 0.09, -0.36), (0.015, 0.16, 0.08))
    engines = [_cylinder((x, -0.05, 0.14), (x, -0.05, -0.02), 0.03) for x in (-0.22, 0.22)]
    return trimesh.util.concatenate([body, wing, tail, fin, *engines])


def standin_car() -> trimesh.Trimesh:
    parts = [_box((0, -0.1, 0), (0.4, 0.16, 0.9)), _box((0, 0.04, -0.05), (0.36, 0.14, 0.45))]
    parts += [_cylinder((x - 0.03, -0.2, z), (x + 0.03, -0.2, z), 0.09) for x in (-0.2, 0.2) for z in (-0.3, 0.3)]
    return trimesh.util.concatenate(parts)


STANDINS = {"chair": box_chair, "table": box_table, "airplane": standin_airplane, "car": standin_car}


def sphere_sdf(resolution: int = 40, radius: float = 0.35) -> np.ndarray:
    axis = np.linspace(-0.5, 0.5, resolution)
    x, y, z = np.meshgrid(axis, axis, axis, indexing="ij")
    return (np.sqrt(x * x + y * y + z * z) - radius).astype(np.float32)


def shapes_or_skip():
    """The procedural world's API, or skip the test where it is not there (yet)."""
    shapes = pytest.importorskip("core.shapes")
    for name in ("generate", "toggle", "part_region"):
        if not hasattr(shapes, name):
            pytest.skip(f"core.shapes.{name} is not available yet")
    return shapes
