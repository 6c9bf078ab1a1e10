"""Did an exploration do what it says? An exact judge from the generator's ground truth.

For a source shape S and an attribute A, the generator knows the edited shape
T = toggle(S, A) and the box of space the edit changes (``part_region``). A result R
*shows the edit* when, inside that box, it agrees better with T than with S (IoU of
occupancy at 64³). The judge's own accuracy is measured on shape-space reconstructions:
D_S(E_S(T)) must be judged as T and D_S(E_S(S)) as S.
"""

from __future__ import annotations

import numpy as np

from core.errors import ShapeError
from core.shape_space.metrics import iou, region_mask
from core.shapes import Shape, part_region, sdf_grid, toggle

JUDGE_RESOLUTION = 65  # 64 cells per axis
REGION_MARGIN = 0.03  # grow the part's box a little: decoded parts sit a voxel or two off


def region_scores(result_grid: np.ndarray, source: Shape, attribute: str) -> tuple[float, float]:
    """(IoU with S, IoU with toggle(S, A)) inside the part region of A."""
    target = toggle(source, attribute)
    lo, hi = part_region(source, attribute, margin=REGION_MARGIN)
    mask = region_mask(lo, hi, JUDGE_RESOLUTION)
    return (iou(result_grid, sdf_grid(source, JUDGE_RESOLUTION), mask),
            iou(result_grid, sdf_grid(target, JUDGE_RESOLUTION), mask))


def shows_edit(result_grid: np.ndarray, source: Shape, attribute: str) -> bool:
    """True when the result looks like toggle(S, A) rather than S where A lives."""
    with_s, with_t = region_scores(result_grid, source, attribute)
    return with_t > with_s


def gt_iou(result_grid: np.ndarray, source: Shape, attribute: str) -> float:
    """Volumetric IoU of the result with the ground-truth edit toggle(S, A) at 64³."""
    return iou(result_grid, sdf_grid(toggle(source, attribute), JUDGE_RESOLUTION))


def preservation(result_grid: np.ndarray, source: Shape, attribute: str, others: list[str]) -> float:
    """Fraction of the other attributes the result keeps as S has them (by the same judge)."""
    kept = []
    for b in others:
        if b == attribute:
            continue
        try:
            kept.append(not shows_edit(result_grid, source, b))
        except ShapeError:  # an attribute whose toggle changes nothing on S is not judged
            continue
    return float(np.mean(kept)) if kept else 1.0
