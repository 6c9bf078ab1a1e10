"""The confidence figure in the window, and the automatic up axis of the open dialog."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh
from app_harness import (  # noqa: F401  (make_window is a fixture)
    SIGNAL_TIMEOUT_MS,
    make_window,
    needs_display,
    recording_factory,
    start_demo,
    wait_demos,
    wait_fitted,
)
from PySide6.QtCore import Qt

from app.confidence import confidence_text, orientation_note
from core.explore.confidence import Calibration, confidence
from core.shapes import generate, primitive_mesh
from core.shapes.mesh import normalise_mesh

pytestmark = needs_display

REPO = Path(__file__).resolve().parents[2]
BUNDLE = REPO / "resources" / "bundles" / "chair" / "manifest.json"
REAL_TIMEOUT_MS = 60_000  # bundle load, calibration and a real start on a loaded 2-core machine
CAL = Calibration(iou_typical=0.8, distance_median=0.08, distance_edge=0.14, codes=1024)


def test_the_text_names_the_level_and_the_tooltip_explains_it():
    high = confidence("chair", 0.82, 0.83, 0.07, CAL)
    low = confidence("chair", 0.2, 0.21, 0.5, CAL)
    text, tip = confidence_text(high)
    assert "high" in text and f"{high.value:.2f}" in text
    assert high.message in tip and "test shapes" in tip and "training" in tip
    text, tip = confidence_text(low)
    assert "low" in text and "may not follow your edit" in tip
    assert confidence_text(None) == ("", "")
    mesh = trimesh.creation.box()
    mesh.metadata.update(up="z", turns=1)
    assert orientation_note(mesh) == "Input loaded with Z up, turned 90° about the up axis to face the model's front."


def test_a_start_shows_its_confidence_and_a_new_input_clears_it(qtbot, make_window):
    w = make_window()
    wait_demos(qtbot, w)
    assert not w.confidence_label.isVisible() or w.confidence_label.text() == ""
    started = start_demo(qtbot, w)
    conf = started.start.confidence
    assert conf.level == "high"
    assert w.confidence_label.plain_text() == f"Confidence: high ({conf.value:.2f})"
    assert w.confidence_label.isVisible()
    assert conf.message in w.confidence_label.toolTip()
    w._begin_input("chair", generate("chair", 5), {"kind": "shape", "shape": generate("chair", 5).to_json()})
    assert w.confidence_label.text() == ""  # the old figure does not stay beside a new input
    qtbot.waitUntil(lambda: w.state.started is not None, timeout=SIGNAL_TIMEOUT_MS)


@pytest.fixture
def z_up_table(tmp_path):
    mesh = primitive_mesh(generate("table", 3)).copy()
    mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))  # y up -> z up
    path = tmp_path / "table.obj"
    mesh.export(path)
    return path


def test_the_open_dialog_guesses_the_up_axis_by_default(qtbot, make_window, z_up_table):
    w = make_window()
    wait_demos(qtbot, w)
    assert w.browser.up_axis() == "auto"
    with qtbot.waitSignal(w.startFinished, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        w.open_mesh(z_up_table, category="table")
    started = blocker.args[0]
    assert started.obj.metadata["up"] == "z"
    assert w.session_state().source["up"] == "z"  # the axis used, so a restore needs no guess
    upright = normalise_mesh(primitive_mesh(generate("table", 3)))  # the same table, y up as generated
    np.testing.assert_allclose(started.obj.extents, upright.extents, atol=1e-6)
    assert w.confidence_label.plain_text().startswith("Confidence: ")
    assert "loaded with Z up" in w.confidence_label.toolTip()


@pytest.mark.skipif(not BUNDLE.is_file(), reason="the chair bundle (resources/bundles/chair) is not built")
def test_the_real_engine_gives_a_demo_chair_high_confidence(qtbot, make_window):
    import torch

    from core.explore import load_explorer

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        w = make_window(factory=recording_factory(load_explorer, {}))
        qtbot.waitUntil(lambda: w.browser.list.count() > 0, timeout=REAL_TIMEOUT_MS)
        with qtbot.waitSignal(w.startFinished, timeout=REAL_TIMEOUT_MS):
            qtbot.mouseClick(w.browser.list.viewport(), Qt.MouseButton.LeftButton, pos=w.browser.item_rect_center(0))
        assert w.confidence_label.plain_text() == "Confidence: fitting your shape…"  # shown before its fit
        wait_fitted(qtbot, w, REAL_TIMEOUT_MS)
        started = w.state.started
        conf = started.start.confidence
        assert conf.level == "high", conf
        assert w.confidence_label.plain_text() == f"Confidence: high ({conf.value:.2f})"
        assert "like the chairs the model was trained on" in w.confidence_label.toolTip()
    finally:
        torch.set_num_threads(threads)
