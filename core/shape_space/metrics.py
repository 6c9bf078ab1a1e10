"""Measures of the shape space: volumetric IoU, Chamfer-L1, part-region IoU and test, components."""

from __future__ import annotations

import numpy as np
import trimesh
from scipy import ndimage
from scipy.spatial import cKDTree

from core.errors import ShapeError
from core.shapes import Shape, part_region, sdf_grid, toggle

CHAMFER_POINTS = 10_000
PART_REGION_MARGIN = 0.03  # grow a part's box a little: decoded parts sit a voxel or two off


def occupancy_iou(a: np.ndarray, b: np.ndarray) -> float:
    """IoU of two boolean occupancy grids (1 when both are empty)."""
    union = np.count_nonzero(a | b)
    return float(np.count_nonzero(a & b) / union) if union else 1.0


def iou(pred: np.ndarray, truth: np.ndarray, region: np.ndarray | None = None) -> float:
    """IoU of the insides (negative values) of two grids, optionally within a mask."""
    a, b = pred < 0, truth < 0
    if region is not None:
        a, b = a & region, b & region
    return occupancy_iou(a, b)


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


class PartRegions:
    """The part-region test's references for one shape: its occupancy and, on demand, that of
    each of its one-attribute toggles with the (grown) box of space the toggle changes.

    A grid agrees with the shape rather than with toggle(shape, B) where B lives when its IoU
    with the shape inside B's box is the higher one (``region_scores``). ``inside`` may be
    given when the caller already has the shape's occupancy at ``resolution``.
    """

    def __init__(self, shape: Shape, resolution: int = 65, inside: np.ndarray | None = None):
        self.shape = shape
        self.resolution = resolution
        self.inside = sdf_grid(shape, resolution) < 0 if inside is None else inside
        self._toggled: dict[str, tuple[np.ndarray, np.ndarray] | None] = {}

    def toggled(self, attribute: str) -> tuple[np.ndarray, np.ndarray] | None:
        """(occupancy of toggle(shape, B), region mask of B), or None when toggling B changes no voxel."""
        if attribute not in self._toggled:
            try:
                lo, hi = part_region(self.shape, attribute, margin=PART_REGION_MARGIN)
            except ShapeError:
                self._toggled[attribute] = None
            else:
                other = sdf_grid(toggle(self.shape, attribute), self.resolution) < 0
                mask = region_mask(lo, hi, self.resolution)
                # an edit thinner than a voxel (or undone by the generator's rules) is invisible
                visible = bool(np.any((other ^ self.inside) & mask))
                self._toggled[attribute] = (other, mask) if visible else None
        return self._toggled[attribute]

    def region_scores(self, result: np.ndarray, attribute: str) -> tuple[float, float]:
        """(IoU with the shape, IoU with its toggle) of boolean ``result`` inside the part region of ``attribute``."""
        t = self.toggled(attribute)
        if t is None:
            raise ShapeError(f"toggling {attribute} changes no voxel of this {self.shape.category} at {self.resolution - 1}³")
        other, mask = t
        r = result & mask
        return occupancy_iou(r, self.inside & mask), occupancy_iou(r, other & mask)
