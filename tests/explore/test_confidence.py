"""The confidence figure: its arithmetic, and on the real chair bundle, high for held-out
procedural chairs and lower for shapes no chair resembles (the paper's third limitation)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh

from core.explore import BUNDLES_DIR
from core.explore.confidence import Calibration, ConfidenceConfig, calibrate, confidence, distance_score, fit_score
from core.shapes.mesh import export_mesh

CAL = Calibration(iou_typical=0.8, distance_median=0.08, distance_edge=0.14, codes=1024)
needs_chair = pytest.mark.skipif(not (BUNDLES_DIR / "chair" / "manifest.json").exists(), reason="no shipped chair bundle")


def test_scores_are_one_where_held_out_and_training_shapes_are_and_fall_beyond():
    cfg = ConfidenceConfig()
    assert fit_score(0.8, CAL) == fit_score(0.95, CAL) == 1.0
    assert fit_score(cfg.poor_iou_fraction * 0.8, CAL) == fit_score(0.0, CAL) == 0.0
    assert 0.0 < fit_score(0.5, CAL) < fit_score(0.6, CAL) < 1.0
    assert distance_score(0.05, CAL) == distance_score(0.14, CAL) == 1.0
    assert distance_score(0.28, CAL) == pytest.approx(0.25)  # twice the edge
    assert 0.0 < distance_score(0.5, CAL) < distance_score(0.2, CAL) < 1.0


def test_calibration_from_codes_is_their_nearest_neighbour_distances():
    codes = np.array([[0.0, 0.0], [1.0, 0.0], [3.0, 0.0], [3.0, 4.0]], np.float32)
    cal = calibrate(0.7, codes, ConfidenceConfig(edge_percentile=100.0))
    assert cal.iou_typical == 0.7 and cal.codes == 4
    assert cal.distance_median == pytest.approx(np.median([1.0, 1.0, 2.0, 4.0]))
    assert cal.distance_edge == pytest.approx(4.0)


def test_the_figure_its_level_and_its_sentence():
    high = confidence("chair", 0.85, 0.86, 0.07, CAL)
    assert high.value == 1.0 and high.level == "high" and "like the chairs" in high.message
    far = confidence("chair", 0.85, 0.86, 0.25, CAL)  # fits, but the code is far from the training codes
    assert far.level != "high" and "far from the chairs the model was trained on" in far.message
    poor = confidence("chair", 0.3, 0.3, 0.09, CAL)  # the shape space cannot hold it
    assert poor.level == "low" and "30%" in poor.message and "may not follow your edit" in poor.message
    assert far.value > poor.value
    record = poor.to_json()
    assert json.loads(json.dumps(record)) == record and record["calibration"]["codes"] == 1024
    assert set(record) >= {"value", "level", "message", "reconstruction_iou", "encoder_iou", "code_distance"}


@pytest.fixture(scope="module")
def chair_explorer():
    import torch

    from core.explore import load_explorer

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield load_explorer("chair")
    torch.set_num_threads(threads)


@needs_chair
def test_calibration_comes_from_the_bundles_own_data(chair_explorer):
    cal = chair_explorer.confidence_calibration()
    assert cal.iou_typical == chair_explorer.manifest["metrics"]["iou_co_optimized"]
    assert cal.codes == len(chair_explorer._train_codes)
    assert 0.0 < cal.distance_median <= cal.distance_edge
    assert chair_explorer.confidence_calibration() is cal  # computed once


@needs_chair
def test_a_held_out_chair_is_trusted_and_a_torus_is_not(chair_explorer, tmp_path):
    from core.explore.headless import run_explore

    ex = chair_explorer
    shape = ex.demo_shapes(24)[-1]  # held out, and not one the calibration measured
    start = ex.start(shape)
    conf = start.confidence
    assert conf.level == "high", conf
    assert start.fit["reconstruction_iou"] > 0.6 and start.fit["encoder_iou"] > 0.6
    torus = tmp_path / "torus.obj"
    export_mesh(trimesh.creation.torus(0.35, 0.1), torus)
    summary = run_explore("chair", str(torus), tmp_path / "out", attribute=["armrests"], resolution="preview")
    written = json.loads((tmp_path / "out" / "summary.json").read_text())
    figure = written["confidence"]
    assert figure == summary["confidence"]
    assert figure["level"] != "high" and figure["value"] < conf.value - 0.3, figure
    assert figure["reconstruction_iou"] < start.fit["reconstruction_iou"]
    assert {"value", "level", "message", "code_distance", "calibration"} <= set(figure)
    assert written["orientation"]["up_asked"] == "auto" and written["orientation"]["up"] in ("x", "y", "z", "-x", "-y", "-z")
    assert np.isfinite(written["fit"]["sketch_code_distance"])
