"""The window on the real engine: the shipped chair bundle through the real widgets.

The other app tests drive the window against FakeExplorer; these run the same gestures
with ``core.explore.load_explorer("chair")`` behind a recorder (app_harness.
RecordingExplorer), so the window meets the real records and errors: a demo's
co-optimization, an attribute and the slider, a text target, a stroke on the canvas,
Auto α, a candidate, an export read back, a broken file, autosave and restore.

The bundle is loaded once per module and shared by the windows (each window gets its own
recorder, so the "never on the GUI thread" check stays per window). Candidate and auto-α
counts are small (the test window's strip defaults to N = 4).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh
from app_harness import (  # noqa: F401  (make_window is a fixture)
    StartSteps,
    drag_slider,
    draw_stroke,
    explorer,
    make_window,
    needs_display,
    not_blank,
    recording_factory,
    settle,
    wait_demos,
    wait_fitted,
)
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QMessageBox

from app.session import AUTOSAVE_NAME, RunMarker, load_session

REPO = Path(__file__).resolve().parents[2]
BUNDLE = REPO / "resources" / "bundles" / "chair" / "manifest.json"

pytestmark = [
    needs_display,
    pytest.mark.skipif(not BUNDLE.is_file(), reason="the chair bundle (resources/bundles/chair) is not built"),
]

TIMEOUT_MS = 60_000  # a real start or a final mesh on a loaded 2-core machine (never a measure)
DEMO_WITHOUT_ARMRESTS = 2  # the bundle's third demo chair: back hole and rockers, no armrests


@pytest.fixture(scope="module")
def engines():
    """The real chair Explorer, loaded once for the module (torch on one thread: the test
    machine's cores are shared, and oversubscribed torch threads slow every call tenfold)."""
    import torch

    from core.explore import load_explorer

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    loaded = {"chair": load_explorer("chair")}
    yield loaded
    torch.set_num_threads(threads)


@pytest.fixture
def real_window(make_window, engines):
    """``real_window(**make_window_kwargs)`` -> a shown window on the real engine."""
    from core.explore import load_explorer

    def make(**kwargs):
        w = make_window(factory=recording_factory(load_explorer, engines), **kwargs)
        # the lattice's grids only: the exact frames between them (tests/app/test_app_scrub.py, on the
        # fake engine) are 144 more real decodes a direction, 20 s of a core that every settle would wait on
        w.controller.scrub.exact_ahead = False
        return w

    return make


def start_real_demo(qtbot, w, index: int = 0):
    wait_demos(qtbot, w)
    with qtbot.waitSignal(w.startFinished, timeout=TIMEOUT_MS) as blocker:
        qtbot.mouseClick(w.browser.list.viewport(), Qt.MouseButton.LeftButton, pos=w.browser.item_rect_center(index))
    wait_fitted(qtbot, w, TIMEOUT_MS)  # a real start is shown before its fit: the tests time what follows it
    return blocker.args[0]


def settle_real(qtbot, w) -> None:
    settle(qtbot, w, TIMEOUT_MS)


def wait_final(qtbot, w):
    return qtbot.waitSignal(w.meshShown, timeout=TIMEOUT_MS, check_params_cb=lambda res, _a: res == "final")


def tick(qtbot, w, attribute: str) -> None:
    with qtbot.waitSignal(w.directionShown, timeout=TIMEOUT_MS):
        w.modes.checkbox(attribute).click()
    settle_real(qtbot, w)


def test_a_demo_chair_is_co_optimized_and_shown_in_steps(qtbot, real_window):
    w = real_window()
    wait_demos(qtbot, w)
    qtbot.waitUntil(lambda: w.viewport.warmed_up, timeout=TIMEOUT_MS)
    shape = w.browser.shapes()[0]
    steps = StartSteps(w)
    started = start_real_demo(qtbot, w, 0)
    settle_real(qtbot, w)
    start = started.start
    assert started.obj == shape and started.category == "chair"
    # a real co-optimization ran: its loss fell, and the reconstruction is D_S(F(c~))
    assert start.iterations == len(start.loss_curve) > 1
    assert min(start.loss_curve) < start.loss_curve[0]
    assert np.array_equal(w.canvas.sketch(), start.sketch)
    assert w.viewport.mesh("input") is start.input_mesh
    assert w.viewport.mesh("result") is start.reconstruction
    assert len(start.reconstruction.faces) > 100
    assert w.modes.attribute_names() == w.state.started.info.attributes == explorer(w).attributes
    assert w.modes.source_edit.text() == "a chair" and start.description in w.modes.description_label.text()
    assert not w.progress.isVisible() and w.modes.isEnabled()
    assert not_blank(w.viewport.screenshot())
    assert explorer(w).count("start") == 1
    # From the moment the result arrives, showing it is split over event-loop turns, each drawing
    # at most one new mesh (the real 30-40k-face input is one of them). How long those turns take
    # is scripts/bench/bench_app.py's to measure; here the split itself is checked.
    steps.check_staged()


def test_an_attribute_and_the_slider_change_the_shape(qtbot, real_window):
    w = real_window()
    started = start_real_demo(qtbot, w, DEMO_WITHOUT_ARMRESTS)
    assert not started.start.present["armrests"]
    before = w.viewport.screenshot()
    tick(qtbot, w, "armrests")
    at_default = w.viewport.mesh("result")
    assert at_default is not started.start.reconstruction
    assert explorer(w).count("attribute_direction") == 1

    with wait_final(qtbot, w):
        drag_slider(qtbot, w.slider, [0.6, 0.8, 0.95])
    settle_real(qtbot, w)
    moved = w.viewport.mesh("result")
    assert w.slider.alpha() > 1.0
    assert moved is not at_default
    assert len(moved.faces) > 0 and not (
        len(moved.faces) == len(at_default.faces) and np.allclose(moved.vertices, at_default.vertices)
    )
    assert abs(w.state.alpha - w.slider.alpha()) < 1e-9
    shot = w.viewport.screenshot()
    assert not_blank(shot) and not np.array_equal(shot, before)
    assert "α" in w.viewport.labels()[1]


def test_a_text_target_gives_a_result(qtbot, real_window):
    w = real_window()
    start_real_demo(qtbot, w, 0)
    w.modes.tabs.setCurrentIndex(1)
    qtbot.keyClicks(w.modes.target_edit, "a chair with a tall back")
    with qtbot.waitSignal(w.directionShown, timeout=TIMEOUT_MS) as blocker:
        qtbot.keyClick(w.modes.target_edit, Qt.Key.Key_Return)
    direction = blocker.args[0]
    assert direction.mode == "text" and "tall back" in direction.label
    settle_real(qtbot, w)
    assert w.viewport.mesh("result") is not w.state.started.start.reconstruction
    assert explorer(w).count("text_direction") == 1


def test_a_stroke_on_the_canvas_gives_a_sketch_result(qtbot, real_window):
    w = real_window()
    start_real_demo(qtbot, w, 0)
    w.modes.tabs.setCurrentIndex(2)
    original = w.canvas.sketch()
    # a tall back: extend the back up from the seat (sketch pixels, 256 square)
    with qtbot.waitSignal(w.directionShown, timeout=TIMEOUT_MS) as blocker:
        draw_stroke(qtbot, w.canvas, [(80, 90), (80, 40), (120, 20), (170, 20), (180, 60)])
    assert blocker.args[0].mode == "sketch"
    assert (w.canvas.sketch() < 128).sum() > (original < 128).sum()
    settle_real(qtbot, w)
    assert explorer(w).count("sketch_direction") == 1
    assert w.viewport.mesh("result") is not w.state.started.start.reconstruction


def test_auto_alpha_moves_the_slider_to_the_starred_candidate(qtbot, real_window):
    w = real_window()
    start_real_demo(qtbot, w, 0)
    w.modes.live_box.setChecked(False)
    w.modes.tabs.setCurrentIndex(2)
    w.slider.set_alpha(0.0)
    draw_stroke(qtbot, w.canvas, [(60, 200), (60, 240), (200, 240), (200, 200)])
    n = w.strip.count()
    with qtbot.waitSignal(w.candidatesShown, timeout=TIMEOUT_MS) as blocker:
        qtbot.mouseClick(w.modes.auto_button, Qt.MouseButton.LeftButton)
    assert blocker.args[0] == n == w.strip.list.count()
    strip = w.strip
    assert strip.auto_index is not None
    assert strip.list.item(strip.auto_index).text().startswith("★")
    assert w.slider.alpha() > 0.0
    assert abs(w.slider.alpha() - strip.alphas()[strip.auto_index]) < 3e-3
    assert explorer(w).count("auto_alpha") == 1
    settle_real(qtbot, w)


def test_picking_a_candidate_shows_it_at_full_resolution(qtbot, real_window):
    w = real_window()
    start_real_demo(qtbot, w, DEMO_WITHOUT_ARMRESTS)
    tick(qtbot, w, "armrests")
    w.strip.set_count(3)
    with qtbot.waitSignal(w.candidatesShown, timeout=TIMEOUT_MS) as blocker:
        qtbot.mouseClick(w.strip.show_button, Qt.MouseButton.LeftButton)
    assert blocker.args[0] == 3 and w.strip.list.count() == 3
    settle_real(qtbot, w)
    with wait_final(qtbot, w):
        qtbot.mouseClick(w.strip.list.viewport(), Qt.MouseButton.LeftButton, pos=w.strip.item_rect_center(1))
    assert w.strip.picked == 1
    assert abs(w.slider.alpha() - w.strip.alphas()[1]) < 3e-3
    assert w.session_state().picked_candidate == 1
    settle_real(qtbot, w)
    preview = w.state.candidates[1].mesh
    assert len(w.viewport.mesh("result").faces) > len(preview.faces)  # the final resolution replaced the preview


def test_an_exact_frame_decoded_ahead_is_the_exact_preview(engines):
    # what scrubbing decodes ahead between lattice points: the composed grid mesh_at meshes, with its metadata
    from app import jobs
    from core.explore import DirectionSpec
    from core.explore.scrub import FRAME_STEP, FrameLattice, TrajectoryGrids

    ex = engines["chair"]
    start = ex.start(ex.demo_shapes(DEMO_WITHOUT_ARMRESTS + 1)[DEMO_WITHOUT_ARMRESTS])
    direction = ex.direction(DirectionSpec("attribute", weights={"armrests": 1.0}), start)
    alpha = 1.0 + FRAME_STEP  # between lattice points
    grid, meta = jobs.exact_grid(ex, start, direction, alpha)
    assert np.array_equal(grid, ex.grid_at(start, direction, alpha, "preview"))
    exact = ex.mesh_at(start, direction, alpha, "preview")
    assert meta["pieces_dropped"] == exact.metadata["pieces_dropped"] and meta["changed"] == exact.metadata["changed"]
    frames = FrameLattice(TrajectoryGrids(*ex.alpha_range("attribute")))
    frame = jobs.exact_frame_job(ex, start, direction, alpha, frames)
    assert frame is not None and frame.metadata["blended"] is False and "display" in frame.metadata
    assert np.allclose(frame.bounds, exact.bounds, atol=1e-6)  # the same surface, meshed as a frame
    assert frames.put(alpha, frame) and frames.exact_at(alpha) is frame
    ex.whole_shape = True  # the paper's decode: no composition to tell of, the grid still exact
    try:
        whole, meta = jobs.exact_grid(ex, start, direction, alpha)
        assert meta == {} and np.array_equal(whole, ex.grid_at(start, direction, alpha, "preview"))
    finally:
        ex.whole_shape = False


def test_export_and_read_back(qtbot, real_window, tmp_path):
    w = real_window()
    start_real_demo(qtbot, w, DEMO_WITHOUT_ARMRESTS)
    tick(qtbot, w, "armrests")
    shown = w.viewport.mesh("result")
    path = tmp_path / "explored chair.obj"
    with qtbot.waitSignal(w.fileWritten, timeout=TIMEOUT_MS):
        w.export_shape(path)
    back = trimesh.load(path, force="mesh")
    assert len(back.faces) == len(shown.faces)
    assert np.allclose(back.bounds, shown.bounds, atol=1e-4)


def test_a_broken_mesh_file_shows_the_error_dialog(qtbot, real_window, tmp_path):
    w = real_window()
    wait_demos(qtbot, w)
    bad = tmp_path / "broken.obj"
    bad.write_text("this is not\nan obj file\nv 1 2\nf 9 9 9\n")
    with qtbot.waitSignal(w.reporter.reported, timeout=TIMEOUT_MS) as blocker:
        w.open_mesh(bad)
    message = blocker.args[0]
    box = w.reporter.dialog
    assert isinstance(box, QMessageBox) and box.isVisible() and not box.isModal()
    assert "broken.obj" in box.windowTitle()
    assert message.text and "Traceback" not in box.text()
    box.close()
    assert w.state.started is None
    assert explorer(w).count("start") == 0


@pytest.mark.slow
def test_autosave_and_restore_after_a_crash(qtbot, real_window, tmp_path):
    data_dir = tmp_path / "data"
    w = real_window(data_dir=data_dir)
    start_real_demo(qtbot, w, DEMO_WITHOUT_ARMRESTS)
    tick(qtbot, w, "armrests")
    with wait_final(qtbot, w):
        w.slider.set_alpha(1.2, notify=True)
    settle_real(qtbot, w)
    assert w.autosave_now()
    saved = load_session(data_dir / AUTOSAVE_NAME)
    assert saved.attributes == {"armrests": 1.0} and saved.source["kind"] == "shape"
    alpha = w.slider.alpha()
    w.close()

    RunMarker(data_dir).mark_running()  # as a crashed run leaves it
    w2 = real_window(data_dir=data_dir, settings_file=tmp_path / "second.ini")
    qtbot.waitUntil(lambda: w2.restore_prompt is not None, timeout=TIMEOUT_MS)
    with qtbot.waitSignal(w2.directionShown, timeout=TIMEOUT_MS):
        w2.restore_prompt.button(QMessageBox.StandardButton.Yes).click()
    settle_real(qtbot, w2)
    assert w2.modes.weights() == {"armrests": 1.0}
    assert abs(w2.slider.alpha() - alpha) < 3e-3
    assert w2.state.started.obj == w.browser.shapes()[DEMO_WITHOUT_ARMRESTS]
    assert w2.viewport.mesh("result") is not w2.state.started.start.reconstruction
