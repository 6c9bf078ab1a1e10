"""The bundle pipeline's pieces that run without retraining anything."""

from __future__ import annotations

import numpy as np

from core.explore.build import evaluate_bundle
from core.explore.explorer import load_explorer
from core.shapes.dataset import build_dataset


def test_a_bundle_is_evaluated_before_it_has_metrics_of_its_own():
    # evaluate_bundle runs the engine on held-out shapes before the bundle (and so its
    # metrics, which the confidence figure reads) exists; it once refused to start
    ex = load_explorer("chair")
    shape = build_dataset("chair", 5000, seed=0).shapes("test")[0]
    metrics = evaluate_bundle("chair", ex.vl, ex.space, ex.mapper, [shape], ex._train_codes)
    assert metrics["eval_shapes"] == 1
    assert 0.5 < metrics["iou_encoder"] <= 1.0
    assert metrics["iou_co_optimized"] > metrics["iou_mapped"] - 0.05
    assert 0 < metrics["co_opt_iterations_mean"] <= 2000
    assert np.isfinite(metrics["start_seconds_median"])
