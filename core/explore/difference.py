"""Where a result differs from its input: the surface it gained and the surface it lost.

A vertex of one mesh has *changed* when no point of the other mesh's surface lies within
``tolerance`` of it (about one cell of the 65³ preview grid, so that re-meshing the same shape
changes nothing). On the result, changed vertices mark added material (or surface moved out);
on the input, they mark material the result no longer has. The other surface is sampled
evenly by area (a seeded draw, so the same meshes give the same colours) plus its vertices.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from core.shapes.mesh import area_samples

DIFFERENCE_TOLERANCE = 0.02  # in the unit cube's units: 1.3 cells of the 65³ preview grid
SURFACE_SAMPLES = 40_000


@dataclass(frozen=True)
class Difference:
    """``added``: the result's vertices far from the input's surface; ``removed``: the input's
    vertices far from the result's surface (boolean, one per vertex)."""

    added: np.ndarray
    removed: np.ndarray

    @property
    def added_fraction(self) -> float:
        return float(self.added.mean()) if len(self.added) else 0.0

    @property
    def removed_fraction(self) -> float:
        return float(self.removed.mean()) if len(self.removed) else 0.0


def surface_points(mesh: trimesh.Trimesh, n: int = SURFACE_SAMPLES, seed: int = 0) -> np.ndarray:
    """(M, 3) points on ``mesh``'s surface: its vertices and ``n`` seeded area-weighted samples."""
    vertices = np.asarray(mesh.vertices, np.float64)
    if len(mesh.faces) == 0 or float(mesh.area) <= 0:
        return vertices
    _faces, samples = area_samples(mesh, n, np.random.default_rng(seed))
    return np.concatenate([vertices, samples])


def far_from(points: np.ndarray, surface: np.ndarray, tolerance: float = DIFFERENCE_TOLERANCE) -> np.ndarray:
    """Which ``points`` have no ``surface`` point within ``tolerance``."""
    points = np.asarray(points, np.float64)
    if len(points) == 0:
        return np.zeros(0, bool)
    if len(surface) == 0:
        return np.ones(len(points), bool)
    distance, _ = cKDTree(surface).query(points, k=1, distance_upper_bound=tolerance)
    return np.asarray(~np.isfinite(distance), bool)


def difference(source: trimesh.Trimesh, result: trimesh.Trimesh, tolerance: float = DIFFERENCE_TOLERANCE) -> Difference:
    """What ``result`` gained against ``source`` and what of ``source`` it lost."""
    added = far_from(result.vertices, surface_points(source), tolerance)
    removed = far_from(source.vertices, surface_points(result), tolerance)
    return Difference(added, removed)
