"""Did an exploration do what it says? An exact judge from the generator's ground truth.

For a source shape S and an attribute A, the generator knows the edited shape
T = toggle(S, A) and the box of space the edit changes (``part_region``). A result R
*shows the edit* when, inside that box, it agrees better with T than with S (IoU of
occupancy at 64³). *Preservation* asks the same of every other attribute B, with T as
the reference: R keeps B when, in B's box, it agrees better with T than with
toggle(T, B). (T, not S: where the generator's rules make A and B exclusive, e.g. a
swivel base and stretchers, the true edit changes B too, and so may the result.)

The judge's own accuracy is measured on shape-space reconstructions: D_S(E_S(T)) must be
judged edited and D_S(E_S(S)) not.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from core.errors import ShapeError
from core.shape_space.metrics import PartRegions, occupancy_iou
from core.shapes import Shape, attributes, toggle

JUDGE_RESOLUTION = 65  # 64 cells per axis


class CaseJudge:
    """The judge of results of one edit: add or remove ``attribute`` on ``source``."""

    def __init__(self, source: Shape, attribute: str):
        self.attribute = attribute
        self.source = PartRegions(source, JUDGE_RESOLUTION)
        if self.source.toggled(attribute) is None:
            raise ShapeError(f"toggling {attribute} changes no voxel of this {source.category} at 64³: not an edit to judge")
        self.target = PartRegions(toggle(source, attribute), JUDGE_RESOLUTION)
        self.others = [b for b in attributes(source.category) if b != attribute]

    @staticmethod
    def _inside(result: np.ndarray) -> np.ndarray:
        r = np.asarray(result)
        if r.shape != (JUDGE_RESOLUTION,) * 3:
            raise ValueError(f"the judge takes {JUDGE_RESOLUTION}³ SDF grids, got shape {r.shape}")
        return r if r.dtype == bool else r < 0

    def region_scores(self, result: np.ndarray) -> tuple[float, float]:
        """(IoU with S, IoU with toggle(S, A)) inside the part region of A."""
        return self.source.region_scores(self._inside(result), self.attribute)

    def shows_edit(self, result: np.ndarray) -> bool:
        """True when the result looks like toggle(S, A) rather than S where A lives."""
        with_s, with_t = self.region_scores(result)
        return with_t > with_s

    def gt_iou(self, result: np.ndarray) -> float:
        """Volumetric IoU of the result with the ground-truth edit toggle(S, A) at 64³."""
        return occupancy_iou(self._inside(result), self.target.inside)

    def source_iou(self, result: np.ndarray) -> float:
        """Volumetric IoU of the result with the source S at 64³ (a reconstruction's fidelity)."""
        return occupancy_iou(self._inside(result), self.source.inside)

    def preservation(self, result: np.ndarray) -> float:
        """Fraction of the other attributes the result keeps as toggle(S, A) has them."""
        r = self._inside(result)
        kept = []
        for b in self.others:
            if self.target.toggled(b) is None:
                continue
            with_t, with_flipped = self.target.region_scores(r, b)
            kept.append(with_t >= with_flipped)
        return float(np.mean(kept)) if kept else 1.0

    def judge(self, result: np.ndarray) -> dict[str, Any]:
        """success, preservation and gt_iou of a result (a JUDGE_RESOLUTION³ SDF grid)."""
        r = self._inside(result)
        return {"success": bool(self.shows_edit(r)), "preservation": self.preservation(r), "gt_iou": self.gt_iou(r)}


def shows_edit(result_grid: np.ndarray, source: Shape, attribute: str) -> bool:
    """True when the result looks like toggle(S, A) rather than S where A lives."""
    return CaseJudge(source, attribute).shows_edit(result_grid)
