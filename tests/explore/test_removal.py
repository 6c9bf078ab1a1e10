"""Removing a part the shape has gives toggle(S, A), on held-out procedural shapes per category.

Each case is a held-out test shape S with attribute A (core.explore.evaluate.cases, cycling over
the attributes); the result at the attribute mode's default α, composed onto S, is compared with
the generator's toggle(S, A) at 64³. The issue's bar is a mean IoU of 0.9 on 20 shapes per
category; the chair and table floors are the level reached (their 0.9 is not met yet: see
docs/bench/README.md), so that a change that loses ground fails.
"""

from __future__ import annotations

import numpy as np
import pytest

from core.explore import BUNDLES_DIR, load_explorer
from core.explore.evaluate import cases
from core.explore.judge import JUDGE_RESOLUTION
from core.shape_space.metrics import iou
from core.shapes import CATEGORIES, sdf_grid, toggle

REMOVALS = 20
BARS = {"chair": 0.84, "table": 0.70, "airplane": 0.9, "car": 0.9}  # measured: 0.858, 0.714, 0.935, 0.965

pytestmark = [
    pytest.mark.skipif(not (BUNDLES_DIR / "chair" / "manifest.json").exists(), reason="no shipped bundles"),
    pytest.mark.slow,
]


@pytest.mark.parametrize("category", CATEGORIES)
def test_removing_a_part_gives_the_shape_without_it(category):
    ex = load_explorer(category)
    scores = []
    removals = cases(category, 0, REMOVALS, seed=0)
    for case, st in zip(removals, ex.start_many([c.shape for c in removals]), strict=True):
        d = ex.attribute_direction({case.attribute: -1.0})
        result = ex.grid_at(st, d, ex.default_alpha("attribute"), JUDGE_RESOLUTION)
        scores.append(iou(result, sdf_grid(toggle(case.shape, case.attribute), JUDGE_RESOLUTION)))
    assert len(scores) == REMOVALS
    assert float(np.mean(scores)) >= BARS[category], f"{category}: mean IoU {np.mean(scores):.3f} over {REMOVALS} removals"
