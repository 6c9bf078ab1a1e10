"""The widgets one by one, and the window's smaller promises (keys, view toggles, settings, errors)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import trimesh
from app_harness import (  # noqa: F401
    SIGNAL_TIMEOUT_MS,
    draw_stroke,
    explorer,
    make_window,
    needs_display,
    settle,
    start_demo,
    wait_demos,
)
from PySide6.QtCore import QSettings, Qt

from app.canvas import SketchCanvas
from app.errors import describe
from app.settings import AppSettings
from app.slider import AlphaSlider
from core.errors import MeshLoadError
from core.shapes import generate
from core.sketch import render_sketch, stroke_width
from core.sketch.style import pen_width_px

REPO_ROOT = __import__("pathlib").Path(__file__).resolve().parents[2]


@pytest.fixture
def canvas(qtbot):
    c = SketchCanvas()
    qtbot.addWidget(c)
    c.resize(512, 512)
    c.show()
    qtbot.waitExposed(c)
    return c


def test_the_pen_draws_binary_strokes_as_wide_as_rendered_sketches(qtbot, canvas):
    assert canvas.pen_width() == pen_width_px(canvas.sketch_size)
    canvas.set_sketch(np.full((256, 256), 255, np.uint8))
    draw_stroke(qtbot, canvas, [(20, 60), (230, 60)])
    draw_stroke(qtbot, canvas, [(40, 100), (40, 230)])
    img = canvas.sketch()
    assert set(np.unique(img)) == {0, 255}  # no anti-aliased greys: like the renderer's sketches
    rendered = render_sketch(generate("chair", 0))
    assert abs(stroke_width(img) - stroke_width(rendered)) < 0.75


def test_sketch_edited_fires_per_stroke_and_live_sketch_once_after_a_pause(qtbot, canvas):
    edited, live = [], []
    canvas.sketchEdited.connect(edited.append)
    canvas.liveSketch.connect(live.append)
    draw_stroke(qtbot, canvas, [(20, 20), (60, 60)])
    draw_stroke(qtbot, canvas, [(80, 20), (120, 60)])
    assert len(edited) == 2 and not live
    qtbot.waitUntil(lambda: len(live) == 1, timeout=SIGNAL_TIMEOUT_MS)
    qtbot.wait(canvas.config.live_delay_ms + 100)
    assert len(live) == 1
    assert live[0].dtype == np.uint8 and live[0].shape == (256, 256)
    assert np.array_equal(live[0], edited[-1])


def test_the_eraser_and_the_right_button_remove_ink(qtbot, canvas):
    sketch = render_sketch(generate("chair", 1))
    canvas.set_sketch(sketch)
    ys, xs = np.nonzero(sketch < 128)
    y, x = int(np.median(ys)), int(np.median(xs))

    def ink() -> int:
        return int((canvas.sketch() < 128).sum())

    before = ink()
    draw_stroke(qtbot, canvas, [(x - 30, y), (x + 30, y)], button=Qt.MouseButton.RightButton)
    assert ink() < before
    canvas.set_tool("eraser")
    after_right = ink()
    draw_stroke(qtbot, canvas, [(x, y - 30), (x, y + 30)])
    assert ink() <= after_right
    canvas.reset()
    assert np.array_equal(canvas.sketch(), sketch) and not canvas.is_edited()
    canvas.clear()
    assert canvas.is_blank()
    canvas.undo_stack.undo()
    assert np.array_equal(canvas.sketch(), sketch)


def test_the_overlay_shows_the_original_under_the_edit(qtbot, canvas):
    sketch = render_sketch(generate("chair", 2))
    canvas.set_sketch(sketch)
    canvas.clear()
    plain = canvas.grab().toImage()
    canvas.set_overlay(True)
    overlaid = canvas.grab().toImage()
    assert plain != overlaid
    assert canvas.is_blank()  # the overlay is only drawn, never part of the sketch


def test_arrow_keys_step_alpha_and_ask_for_the_final_shape(qtbot):
    slider = AlphaSlider()
    qtbot.addWidget(slider)
    slider.set_range(0.0, 2.0)
    slider.set_alpha(1.0)
    slider.show()
    previews, finals = [], []
    slider.previewRequested.connect(previews.append)
    slider.finalRequested.connect(finals.append)
    slider.slider.setFocus()
    qtbot.keyClick(slider.slider, Qt.Key.Key_Right)
    qtbot.keyClick(slider.slider, Qt.Key.Key_Right)
    step = slider.config.step  # one position: a frame of scrubbing
    assert previews == pytest.approx([1.0 + step, 1.0 + 2 * step])
    qtbot.waitUntil(lambda: len(finals) == 1, timeout=SIGNAL_TIMEOUT_MS)
    assert finals[0] == pytest.approx(1.0 + 2 * step)
    assert slider.value_label.text() == f"α = {1.0 + 2 * step:.2f}"
    qtbot.keyClick(slider.slider, Qt.Key.Key_PageUp)
    assert previews[-1] == pytest.approx(1.25 + 2 * step)  # a page: a quarter in α


def test_settings_remember_values_and_refuse_a_bad_backend(tmp_path):
    s = AppSettings(QSettings(str(tmp_path / "s.ini"), QSettings.Format.IniFormat))
    assert s.vl_backend == "embedded"
    s.vl_backend = "openai-clip:/models/clip-vit-b32"
    s.last_category = "car"
    s.set_folder("mesh", tmp_path / "file.obj")
    s.sync()
    again = AppSettings(QSettings(str(tmp_path / "s.ini"), QSettings.Format.IniFormat))
    assert again.vl_backend == "openai-clip:/models/clip-vit-b32" and again.last_category == "car"
    assert again.folder("mesh") == str(tmp_path)
    with pytest.raises(ValueError):
        s.vl_backend = "openai-clip:"


def test_error_messages_are_plain_words():
    msg = describe(
        MeshLoadError("chair.obj has no faces: export the object as a surface mesh"), "Could not open chair.obj", "Traceback ..."
    )
    assert msg.text == "Chair.obj has no faces: export the object as a surface mesh."
    odd = describe(KeyError("x"), "Could not do it", "Traceback (most recent call last): ...")
    assert "Traceback" not in odd.text and "KeyError" not in odd.text and odd.details.startswith("Traceback")
    import errno

    full = describe(OSError(errno.ENOSPC, "No space left on device", "/data/chair.obj"), "Could not export")
    assert full.text.startswith("The disk is full (/data/chair.obj): free some space") and "\n" not in full.text
    denied = describe(PermissionError(errno.EACCES, "Permission denied", "/ro/x.obj"), "Could not export")
    assert denied.text.startswith("Permission denied (/ro/x.obj)")


def test_the_window_module_imports_without_the_engine():
    # the window opens (and explains a missing engine) before torch and the Explorer load: the
    # app imports the engine's contract (core.explore.contract: records, modes), never the engine;
    # nor the 3D view's VTK side (built once the window is on screen), nor trimesh and scipy
    code = (
        "import sys, app.main_window\n"
        "heavy = {'torch', 'core.explore.explorer', 'core.explore.bundle', 'pyvista', 'pyvistaqt', 'vtkmodules'}\n"
        "heavy |= {'trimesh', 'scipy'}\n"
        "loaded = sorted(heavy & set(sys.modules))\n"
        "print(loaded)\n"
        "sys.exit(1 if loaded else 0)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        check=False,
        env={"QT_QPA_PLATFORM": "offscreen", "PATH": ""},
    )
    assert out.returncode == 0, f"importing the window loaded {out.stdout.strip()} {out.stderr[-800:]}"


@needs_display
def test_view_toggles_and_frame_key(qtbot, make_window):
    w = make_window()
    start_demo(qtbot, w)
    w.activateWindow()
    qtbot.waitUntil(w.isActiveWindow)
    assert w.viewport.side_by_side and w.viewport.labels()[0] == "Input"
    w.side_action.trigger()
    assert not w.viewport.side_by_side and w.viewport.labels()[0] == ""
    framed = w.viewport.plotter.camera_position
    w.viewport.plotter.camera.position = (9.0, -4.0, 2.0)  # as if the user had orbited away
    w.viewport.plotter.setFocus()
    qtbot.keyClick(w.viewport.plotter, Qt.Key.Key_F)
    assert np.allclose(w.viewport.plotter.camera_position.position, framed.position, atol=1e-6)
    w.side_action.trigger()
    assert w.viewport.side_by_side


@needs_display
def test_switching_modes_uses_each_modes_alpha_range(qtbot, make_window):
    w = make_window()
    start_demo(qtbot, w)
    ranges = w.state.started.info.alpha_ranges
    for index, mode in enumerate(("attribute", "text", "sketch")):
        w.modes.tabs.setCurrentIndex(index)
        assert w.slider.range() == ranges[mode]
        assert w.slider.alpha() == pytest.approx(w.state.started.info.default_alphas[mode], abs=2e-3)


@needs_display
def test_a_target_equal_to_the_description_is_explained(qtbot, make_window):
    w = make_window()
    start_demo(qtbot, w)
    w.modes.tabs.setCurrentIndex(1)
    w.modes.target_edit.setText(w.modes.source_edit.text())
    with qtbot.waitSignal(w.reporter.reported, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        w.modes.text_button.click()
    assert "zero" in blocker.args[0].text
    assert w.reporter.dialog is not None and "Traceback" not in w.reporter.dialog.text()
    w.reporter.close_dialog()
    assert w.viewport.mesh("result") is w.state.started.start.reconstruction


@needs_display
def test_the_text_source_starts_neutral_and_a_part_the_shape_has_is_noted(qtbot, make_window):
    from core.vl.prompts import phrases

    w = make_window()
    started = start_demo(qtbot, w)
    w.modes.tabs.setCurrentIndex(1)
    assert w.modes.source_edit.text() == f"a {started.category}"
    assert started.start.description in w.modes.description_label.text()
    had = next(a for a, on in started.start.present.items() if on)
    w.modes.target_edit.setText(f"a {started.category} with {phrases(started.category)[had][0][0]}")
    w.modes.text_button.click()
    qtbot.waitUntil(lambda: explorer(w).count("text_direction") == 1, timeout=SIGNAL_TIMEOUT_MS)
    assert "already has" in w.statusBar().currentMessage()  # noted, and explored all the same


@needs_display
def test_using_an_empty_sketch_is_explained(qtbot, make_window):
    w = make_window()
    start_demo(qtbot, w)
    w.modes.tabs.setCurrentIndex(2)
    w.clear_sketch_action.trigger()
    w.modes.sketch_button.click()
    assert w.reporter.dialog is not None and "empty" in w.reporter.dialog.text()
    w.reporter.close_dialog()
    assert explorer(w).count("sketch_direction") == 0


@needs_display
def test_the_window_remembers_the_category_and_its_layout(qtbot, make_window, tmp_path):
    w = make_window()
    qtbot.waitUntil(lambda: w.browser.list.count() > 0, timeout=SIGNAL_TIMEOUT_MS)
    with qtbot.waitSignal(w.demosShown, timeout=SIGNAL_TIMEOUT_MS):
        w.browser.category_box.setCurrentIndex(w.browser.category_box.findData("airplane"))
    assert all(s.category == "airplane" for s in w.browser.shapes())
    w.resize(1000, 650)
    w.close()
    w2 = make_window()
    assert w2.browser.category() == "airplane"
    assert (w2.width(), w2.height()) == (1000, 650)


def test_fitting_progress_is_in_plain_words_with_the_time_left():
    from app.start_display import fitting_message

    assert fitting_message(0, 100, 0.0) == "Fitting the model to your shape… 0 %"
    assert fitting_message(25, 100, 3.0) == "Fitting the model to your shape… 25 % (about 9 s left)"
    assert fitting_message(90, 100, 9.0).endswith("(about a second left)")
    assert fitting_message(100, 100, 9.0) == "Fitting the model to your shape… 100 %"
    assert fitting_message(5, 0, 1.0) == "Fitting the model to your shape… 0 %"


@needs_display
@pytest.mark.parametrize("mode", [0, 1])  # attribute, text
def test_a_stroke_drawn_in_another_mode_switches_to_the_sketch_mode(qtbot, make_window, mode):
    w = make_window()
    start_demo(qtbot, w)
    w.modes.tabs.setCurrentIndex(mode)
    settle(qtbot, w)
    draw_stroke(qtbot, w.canvas, [(60, 60), (120, 110), (150, 180)])
    assert w.modes.mode() == "sketch"
    assert "Sketch mode" in w.statusBar().currentMessage()
    qtbot.waitUntil(lambda: explorer(w).count("sketch_direction") == 1, timeout=SIGNAL_TIMEOUT_MS)  # live: explored


@needs_display
def test_undo_in_another_mode_does_not_switch_modes(qtbot, make_window):
    w = make_window()
    start_demo(qtbot, w)
    draw_stroke(qtbot, w.canvas, [(60, 60), (150, 180)])
    w.modes.tabs.setCurrentIndex(0)
    w.canvas.undo_stack.undo()
    assert w.modes.mode() == "attribute"


@needs_display
def test_the_help_boxes_are_tables_with_a_version(qtbot, make_window):
    from app.actions import shortcut_rows

    w = make_window()
    w.shortcuts_action.trigger()
    box = w.help_dialog
    assert box is not None and box.textFormat() == Qt.TextFormat.RichText
    rows = shortcut_rows(w)
    assert ("Ctrl+S", "Save session") in rows and box.text().count("<tr>") == len(rows)
    w.about_action.trigger()
    about = w.help_dialog
    assert about is not box and "Version" in about.text() and "offline" in about.text()
    about.close()


@needs_display
def test_a_new_window_says_what_to_do_first_and_its_demo_button_explores(qtbot, make_window):
    w = make_window()
    assert w.sketch_side.currentWidget() is w.welcome and w.welcome.isVisible()
    assert not w.welcome.restore_button.isEnabled()  # a first launch has nothing to restore
    wait_demos(qtbot, w)
    assert w.welcome.demo_button.text() == f"Explore a demo {w.browser.category()}"
    with qtbot.waitSignal(w.startFinished, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        qtbot.mouseClick(w.welcome.demo_button, Qt.MouseButton.LeftButton)
    assert blocker.args[0].obj == w.browser.shapes()[0]
    assert w.sketch_side.currentWidget() is not w.welcome and w.canvas.isVisible()


@needs_display
def test_a_cancelled_first_start_goes_back_to_the_welcome(qtbot, make_window):
    from fake_engine import fake_factory

    w = make_window(factory=fake_factory(start_delay=2.0, iterations=2000))
    wait_demos(qtbot, w)
    w.welcome.demo_button.click()
    qtbot.waitUntil(lambda: w.cancel_button.isVisible() and w.progress.maximum() > 0, timeout=SIGNAL_TIMEOUT_MS)
    assert w.canvas.isVisible()
    with qtbot.waitSignal(w.startFailed, timeout=SIGNAL_TIMEOUT_MS):
        w.cancel_button.click()
    assert w.sketch_side.currentWidget() is w.welcome


def test_the_model_dialog_turns_a_choice_into_a_backend_without_typing():
    from app.actions import VL_CHOICES, vl_spec
    from app.settings import valid_vl_backend

    assert len(VL_CHOICES) == 2
    assert vl_spec(0) == "embedded"
    assert vl_spec(1, "/models/clip-vit-b32") == "openai-clip:/models/clip-vit-b32"
    assert vl_spec(1, "") is None  # the folder dialog was cancelled: nothing changes
    assert all(valid_vl_backend(s) for s in (vl_spec(0), vl_spec(1, "/models/clip")))


@needs_display
def test_the_3d_view_is_built_after_the_window_shows_or_when_a_shape_comes_first(qtbot):
    from app.viewport import Viewport

    shown = Viewport()
    qtbot.addWidget(shown)
    assert not shown.is_built and shown.placeholder.text()  # a placeholder until the window is up
    with qtbot.waitSignal(shown.built, timeout=SIGNAL_TIMEOUT_MS):
        shown.show()
    qtbot.waitUntil(lambda: shown.warmed_up, timeout=SIGNAL_TIMEOUT_MS)
    assert shown._column.indexOf(shown.plotter.interactor) >= 0 and not shown.placeholder.isVisible()
    shown.close()

    hidden = Viewport()  # never shown: a shape asked for builds the view at once
    qtbot.addWidget(hidden)
    hidden.show_mesh("result", trimesh.creation.box((0.5, 0.5, 0.5)))
    assert hidden.is_built and hidden.mesh("result") is not None
    hidden.close()
    unbuilt = Viewport()
    qtbot.addWidget(unbuilt)
    assert unbuilt.close() and not unbuilt.is_built  # closing an unbuilt view builds nothing


@needs_display
def test_the_empty_3d_view_is_blank_after_its_warm_up(qtbot, make_window):
    w = make_window()
    qtbot.waitUntil(lambda: w.viewport.warmed_up, timeout=SIGNAL_TIMEOUT_MS)
    settle(qtbot, w)
    qtbot.wait(100)
    image = w.viewport.screenshot().astype(int)
    background = np.median(image.reshape(-1, 3), axis=0)
    assert int((np.abs(image - background).sum(-1) > 30).sum()) == 0  # no speck left of the warm-up


@needs_display
def test_standard_views_and_shadings_of_the_3d_view(qtbot, make_window):
    w = make_window()
    start_demo(qtbot, w)
    camera = w.viewport.plotter.renderer.GetActiveCamera()

    def eye():
        offset = np.subtract(camera.GetPosition(), camera.GetFocalPoint())
        return offset / np.linalg.norm(offset)

    w.view_actions["top"].trigger()
    assert np.allclose(eye(), [0, 1, 0], atol=1e-6) and np.allclose(camera.GetViewUp(), [0, 0, -1], atol=1e-6)
    w.view_actions["front"].trigger()
    assert np.allclose(eye(), [0, 0, 1], atol=1e-6)
    w.view_actions["side"].trigger()
    assert np.allclose(eye(), [1, 0, 0], atol=1e-6)
    w.frame_action.trigger()  # framing again keeps the chosen view
    assert np.allclose(eye(), [1, 0, 0], atol=1e-6)
    w.view_actions["three-quarter"].trigger()
    direction = np.asarray(w.viewport.config.camera_direction)
    assert np.allclose(eye(), direction / np.linalg.norm(direction), atol=1e-6)
    surface = w.viewport._slots["result"].surface.GetProperty()
    w.shading_actions["wireframe"].trigger()
    assert surface.GetRepresentation() == 1 and not w.shading_actions["smooth"].isChecked()  # VTK_WIREFRAME
    w.shading_actions["flat"].trigger()
    assert surface.GetRepresentation() == 2 and surface.GetInterpolation() == 0  # surface, VTK_FLAT
    w.shading_actions["smooth"].trigger()
    assert surface.GetInterpolation() == 1  # VTK_GOURAUD


@needs_display
def test_typing_digits_in_a_field_is_no_view_shortcut(qtbot, make_window):
    w = make_window()
    start_demo(qtbot, w)
    w.modes.tabs.setCurrentIndex(1)
    w.modes.target_edit.setFocus()
    qtbot.keyClicks(w.modes.target_edit, "a chair 137")
    assert w.modes.target_edit.text() == "a chair 137" and w.viewport.view == "three-quarter"


@needs_display
def test_the_input_can_be_a_ghost_under_the_result(qtbot, make_window):
    w = make_window()
    start_demo(qtbot, w)
    slots = w.viewport._slots
    w.side_action.trigger()  # not side by side: the result alone
    assert not w.side_action.isChecked() and not slots["input"].surface.GetVisibility()
    w.ghost_action.trigger()
    ghost = slots["input"].surface
    assert ghost.GetVisibility() and ghost.GetProperty().GetOpacity() < 0.5
    assert ghost.GetPosition() == slots["result"].surface.GetPosition()  # in the same place
    assert not slots["input"].outline.GetVisibility()
    w.side_action.trigger()  # side by side again: the input is solid, in its own half of the view
    assert ghost.GetProperty().GetOpacity() == 1.0 and w.viewport.twin_shown


@needs_display
def test_side_by_side_is_two_linked_views_with_one_camera(qtbot, make_window):
    w = make_window()
    start_demo(qtbot, w)
    vp = w.viewport
    main, twin = vp.plotter.renderer, vp.twin.renderer
    assert vp.twin_shown and w.linked_action.isChecked()
    assert twin.HasViewProp(vp._slots["input"].surface) and not main.HasViewProp(vp._slots["input"].surface)
    assert main.HasViewProp(vp._slots["result"].surface)
    assert twin.GetActiveCamera() is main.GetActiveCamera()  # turning one view turns the other
    assert twin.GetViewport() == (0.0, 0.0, 0.5, 1.0) and main.GetViewport() == (0.5, 0.0, 1.0, 1.0)
    image = vp.screenshot()
    background = np.asarray(vp.config.background)
    for half in (image[:, : image.shape[1] // 2], image[:, image.shape[1] // 2 :]):  # a shape drawn in each half
        assert (np.abs(half.astype(int) - background).sum(-1) > 40).mean() > 0.01
    w.linked_action.trigger()  # unlinked: one scene, the shapes apart
    assert not vp.twin_shown and main.HasViewProp(vp._slots["input"].surface)
    assert vp._slots["input"].surface.GetPosition() != vp._slots["result"].surface.GetPosition()
    w.linked_action.trigger()
    assert vp.twin_shown


def _frame_pixels(vp) -> np.ndarray:
    """What the render window holds now, read back without rendering again."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonCore import vtkUnsignedCharArray

    window = vp.plotter.ren_win
    width, height = window.GetSize()
    pixels = vtkUnsignedCharArray()
    window.GetPixelData(0, 0, width - 1, height - 1, 0, pixels, 0)
    return vtk_to_numpy(pixels).reshape(height, width, 3).copy()


@needs_display
def test_a_new_result_redraws_the_result_half_alone_and_looks_the_same(qtbot, make_window):
    w = make_window()
    start_demo(qtbot, w)
    vp = w.viewport
    settle(qtbot, w)
    drawn: list[str] = []
    vp.twin.renderer.AddObserver("StartEvent", lambda *_a: drawn.append("input"))
    vp.plotter.renderer.AddObserver("StartEvent", lambda *_a: drawn.append("result"))
    vp.render_now()  # the state after the start, drawn once in full
    result = vp.mesh("result")
    moved = result.copy()
    moved.apply_translation((0.05, 0.0, 0.0))
    drawn.clear()
    vp.show_mesh("result", moved, outline=False)  # a slider frame: the result alone changed
    vp.render_now()
    assert drawn == ["result"]
    skipped = _frame_pixels(vp)
    vp.twin.drawn = None  # forget what was drawn: the next render draws both halves
    vp.render_now()
    assert drawn == ["result", "input", "result"] or drawn == ["result", "result", "input"]
    assert (skipped == _frame_pixels(vp)).all()  # pixel for pixel what a full render gives
    drawn.clear()
    w.shading_actions["flat"].trigger()  # the input's look changed: both halves again
    vp.render_now()
    assert "input" in drawn


@needs_display
def test_difference_colours_mark_what_the_result_gained_and_the_input_lost(qtbot, make_window):
    from core.explore.difference import difference

    w = make_window()
    start_demo(qtbot, w)
    vp = w.viewport
    w.difference_action.trigger()
    qtbot.waitUntil(lambda: vp.changed("result") is not None, timeout=SIGNAL_TIMEOUT_MS)  # the reconstruction's
    w.modes.checkbox(w.modes.attribute_names()[0]).click()
    settle(qtbot, w)
    qtbot.waitUntil(lambda: vp.changed("result") is not None, timeout=SIGNAL_TIMEOUT_MS)
    result, source = vp.mesh("result"), vp.mesh("input")
    expected = difference(source, result)
    assert np.array_equal(vp.changed("result"), expected.added) and np.array_equal(vp.changed("input"), expected.removed)
    assert vp._slots["result"].surface.GetMapper().GetScalarVisibility()
    colours = vp._slots["result"].data.point_data["difference"]
    assert len(colours) == len(result.vertices)
    assert {tuple(c) for c in colours[expected.added]} <= {vp.config.added_colour}
    assert "Green" in w.statusBar().currentMessage()
    w.difference_action.trigger()  # off: plain colours again
    assert vp.changed("result") is None and not vp._slots["result"].surface.GetMapper().GetScalarVisibility()


@needs_display
def test_the_side_panels_get_their_width_back_when_the_window_grows_again(qtbot, make_window):
    w = make_window()
    w.resize(1280, 800)
    start_demo(qtbot, w)
    qtbot.wait(100)
    panels = (w.browser, w.modes)
    before = [p.width() for p in panels]
    w.resize(700, 500)
    qtbot.waitUntil(lambda: w.browser.width() < before[0], timeout=SIGNAL_TIMEOUT_MS)
    w.resize(1280, 800)
    qtbot.waitUntil(lambda: all(abs(p.width() - b) <= 4 for p, b in zip(panels, before, strict=True)), timeout=SIGNAL_TIMEOUT_MS)
    sketch, view = w.canvas.width(), w.viewport.width()
    w.resize(1000, 700)  # and again: the same proportions each time
    w.resize(1280, 800)
    qtbot.waitUntil(lambda: all(abs(p.width() - b) <= 4 for p, b in zip(panels, before, strict=True)), timeout=SIGNAL_TIMEOUT_MS)
    qtbot.waitUntil(
        lambda: abs(w.canvas.width() - sketch) <= 4 and abs(w.viewport.width() - view) <= 4, timeout=SIGNAL_TIMEOUT_MS
    )
