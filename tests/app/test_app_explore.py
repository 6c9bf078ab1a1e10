"""The window explores through the real widgets: demo shape, attributes + slider, text, sketch, candidates."""

from __future__ import annotations

import threading

import numpy as np
from app_harness import (  # noqa: F401  (make_window is a fixture)
    SIGNAL_TIMEOUT_MS,
    drag_slider,
    draw_stroke,
    explorer,
    make_window,
    needs_display,
    not_blank,
    settle,
    start_demo,
)
from PySide6.QtCore import Qt

pytestmark = needs_display


def test_a_demo_shape_starts_and_shows_input_beside_reconstruction(qtbot, make_window):
    w = make_window()
    started = start_demo(qtbot, w, 1)
    ex = explorer(w)
    shape = w.browser.shapes()[1]
    assert started.obj == shape
    # the canvas shows the rendered sketch of the input, the viewport its mesh and the reconstruction
    assert np.array_equal(w.canvas.sketch(), started.start.sketch)
    assert w.viewport.mesh("input") is started.start.input_mesh
    assert w.viewport.mesh("result") is started.start.reconstruction
    assert not_blank(w.viewport.screenshot())
    assert w.modes.source_edit.text() == f"a {started.category}"  # the neutral source, not the description
    assert started.start.description in w.modes.description_label.text()
    assert w.modes.attribute_names() == ex.attributes
    # the engine only ever ran on the worker thread
    assert threading.main_thread().name not in ex.threads()
    assert ex.count("start") == 1


def test_ticking_an_attribute_and_dragging_alpha_changes_the_shape(qtbot, make_window):
    w = make_window()
    start_demo(qtbot, w)
    before = w.viewport.screenshot()
    attribute = w.modes.attribute_names()[0]
    with qtbot.waitSignal(w.directionShown, timeout=SIGNAL_TIMEOUT_MS):
        w.modes.checkbox(attribute).click()
    settle(qtbot, w)
    at_default = w.viewport.mesh("result")
    assert at_default is not w.state.started.start.reconstruction

    with qtbot.waitSignal(w.meshShown, timeout=SIGNAL_TIMEOUT_MS, check_params_cb=lambda res, a: res == "final"):
        drag_slider(qtbot, w.slider, [0.3, 0.6, 0.95])
    settle(qtbot, w)
    moved = w.viewport.mesh("result")
    assert abs(w.slider.alpha() - w.slider.range()[1]) < 0.2
    assert not np.allclose(moved.bounds, at_default.bounds)  # the size changes with alpha
    ex = explorer(w)
    assert "mesh_at" in {n for n, _ in ex.calls}
    shot = w.viewport.screenshot()
    assert not_blank(shot)
    assert not np.array_equal(shot, before)


def test_a_text_target_gives_a_result(qtbot, make_window):
    w = make_window()
    start_demo(qtbot, w)
    w.modes.tabs.setCurrentIndex(1)
    qtbot.keyClicks(w.modes.target_edit, "a chair with armrests")
    with qtbot.waitSignal(w.directionShown, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        qtbot.keyClick(w.modes.target_edit, Qt.Key.Key_Return)
    assert blocker.args[0].mode == "text"
    settle(qtbot, w)
    assert w.viewport.mesh("result") is not w.state.started.start.reconstruction
    assert explorer(w).count("text_direction") == 1


def test_drawing_on_the_canvas_runs_sketch_mode(qtbot, make_window):
    w = make_window()
    start_demo(qtbot, w)
    w.modes.tabs.setCurrentIndex(2)
    original = w.canvas.sketch()
    with qtbot.waitSignal(w.directionShown, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        draw_stroke(qtbot, w.canvas, [(40, 200), (80, 190), (120, 200), (160, 190)])
    assert blocker.args[0].mode == "sketch"
    edited = w.canvas.sketch()
    assert edited.dtype == np.uint8 and edited.shape == original.shape
    assert (edited < 128).sum() > (original < 128).sum()
    settle(qtbot, w)
    assert explorer(w).count("sketch_direction") == 1


def test_auto_alpha_moves_the_slider_and_marks_the_choice(qtbot, make_window):
    w = make_window()
    start_demo(qtbot, w)
    w.modes.live_box.setChecked(False)
    w.modes.tabs.setCurrentIndex(2)
    w.slider.set_alpha(0.0)
    draw_stroke(qtbot, w.canvas, [(30, 30), (220, 30), (220, 60)])
    with qtbot.waitSignal(w.candidatesShown, timeout=SIGNAL_TIMEOUT_MS):
        qtbot.mouseClick(w.modes.auto_button, Qt.MouseButton.LeftButton)
    strip = w.strip
    assert strip.auto_index is not None
    assert strip.list.item(strip.auto_index).text().startswith("★")
    assert abs(w.slider.alpha() - strip.alphas()[strip.auto_index]) < 2e-3
    assert explorer(w).count("auto_alpha") == 1
    settle(qtbot, w)


def test_picking_a_candidate_shows_it_and_moves_the_slider(qtbot, make_window):
    w = make_window()
    start_demo(qtbot, w)
    w.modes.checkbox(w.modes.attribute_names()[0]).click()
    settle(qtbot, w)
    w.strip.set_count(5)
    with qtbot.waitSignal(w.candidatesShown, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        qtbot.mouseClick(w.strip.show_button, Qt.MouseButton.LeftButton)
    assert blocker.args[0] == 5 and w.strip.list.count() == 5
    settle(qtbot, w)
    with qtbot.waitSignal(w.meshShown, timeout=SIGNAL_TIMEOUT_MS, check_params_cb=lambda res, a: res == "final"):
        qtbot.mouseClick(w.strip.list.viewport(), Qt.MouseButton.LeftButton, pos=w.strip.item_rect_center(3))
    assert w.strip.picked == 3
    assert abs(w.slider.alpha() - w.strip.alphas()[3]) < 2e-3
    assert w.session_state().picked_candidate == 3
    settle(qtbot, w)
    assert len(w.viewport.mesh("result").faces) > len(w.state.started.start.input_mesh.faces)  # the final resolution


def test_canvas_undo_and_redo(qtbot, make_window):
    w = make_window()
    start_demo(qtbot, w)
    w.modes.live_box.setChecked(False)
    original = w.canvas.sketch()
    draw_stroke(qtbot, w.canvas, [(20, 20), (100, 100)])
    one = w.canvas.sketch()
    draw_stroke(qtbot, w.canvas, [(200, 20), (120, 100)])
    two = w.canvas.sketch()
    assert not np.array_equal(one, original) and not np.array_equal(two, one)
    w.activateWindow()
    qtbot.waitUntil(w.isActiveWindow)
    w.canvas.setFocus()
    qtbot.keyClick(w.canvas, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert np.array_equal(w.canvas.sketch(), one)
    qtbot.keyClick(w.canvas, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert np.array_equal(w.canvas.sketch(), original)
    qtbot.keyClick(w.canvas, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier | Qt.KeyboardModifier.ShiftModifier)
    assert np.array_equal(w.canvas.sketch(), one)
    w.reset_sketch_action.trigger()
    assert np.array_equal(w.canvas.sketch(), original)
    w.undo_action.trigger()
    assert np.array_equal(w.canvas.sketch(), one)


def test_the_whole_shape_setting_reaches_the_engine_on_its_thread(qtbot, make_window):
    w = make_window()
    start_demo(qtbot, w)
    ex = explorer(w)
    assert not w.whole_shape_action.isChecked()
    with qtbot.waitSignal(w.directionShown, timeout=SIGNAL_TIMEOUT_MS):
        w.modes.checkbox(w.modes.attribute_names()[0]).click()
    settle(qtbot, w)
    assert getattr(ex, "whole_shape", False) is False
    with qtbot.waitSignal(w.meshShown, timeout=SIGNAL_TIMEOUT_MS, check_params_cb=lambda res, a: res == "final"):
        w.whole_shape_action.trigger()  # View ▸ Regenerate the whole shape: the shape on screen is made again
    settle(qtbot, w)
    assert w.whole_shape_action.isChecked() and ex.whole_shape is True
    assert threading.main_thread().name not in ex.threads()
    assert not w.other_facing_action.isEnabled()  # a procedural shape has no facing to doubt


def test_a_piece_left_out_of_the_edit_is_said_in_the_status_bar(qtbot, make_window):
    w = make_window()
    start_demo(qtbot, w)
    ex = explorer(w)
    with qtbot.waitSignal(w.directionShown, timeout=SIGNAL_TIMEOUT_MS):
        w.modes.checkbox(w.modes.attribute_names()[0]).click()
    settle(qtbot, w)
    assert "Left out" not in w.statusBar().currentMessage()
    ex.left_out_from = 0.8
    with qtbot.waitSignal(w.meshShown, timeout=SIGNAL_TIMEOUT_MS, check_params_cb=lambda res, a: res == "final"):
        drag_slider(qtbot, w.slider, [0.5, 0.95])
    settle(qtbot, w)
    assert "Left out a piece of the edit that did not join your shape" in w.statusBar().currentMessage()
