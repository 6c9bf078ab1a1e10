"""Measures of the shape space: volumetric IoU, Chamfer-L1, part-region IoU, components."""

from __future__ import annotations

import numpy as np
import trimesh
from scipy import ndimage
from scipy.spatial import cKDTree

CHAMFER_POINTS = 10_000


def iou(pred: np.ndarray, truth: np.ndarray, region: np.ndarray | None = None) -> float:
    """IoU of the insides (negative values) of two grids, optionally within a mask."""
    a, b = pred < 0, truth < 0
    if region is not None:
        a, b = a & region, b & region
    union = np.count_nonzero(a | b)
    return float(np.count_nonzero(a & b) / union) if union else 1.0


def chamfer_l1(a: trimesh.Trimesh, b: trimesh.Trimesh, n: int = CHAMFER_POINTS, seed: int = 0) -> float:
    """Symmetric mean nearest-neighbour distance between surface samples (unit cube)."""
    if len(a.faces) == 0 or len(b.faces) == 0:
        return float("inf")
    pa = trimesh.sample.sample_surface(a, n, seed=seed)[0]
    pb = trimesh.sample.sample_surface(b, n, seed=seed + 1)[0]
    da, _ = cKDTree(pb).query(pa)
    db, _ = cKDTree(pa).query(pb)
    return float(0.5 * (da.mean() + db.mean()))


def dominant_component_fraction(grid: np.ndarray) -> float:
    """Share of the inside volume held by its largest 26-connected component."""
    inside = grid < 0
    labels, n = ndimage.label(inside, structure=np.ones((3, 3, 3)))
    if n == 0:
        return 0.0
    sizes = np.bincount(labels.ravel())[1:]
    return float(sizes.max() / sizes.sum())


def region_mask(lo: np.ndarray, hi: np.ndarray, resolution: int) -> np.ndarray:
    ax = np.linspace(-0.5, 0.5, resolution)
    inside = [(ax >= lo[i]) & (ax <= hi[i]) for i in range(3)]
    return inside[0][:, None, None] & inside[1][None, :, None] & inside[2][None, None, :]
