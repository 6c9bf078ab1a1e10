"""Sessions: save and open .clipx files, refuse bad ones in plain words, autosave and restore after a crash."""

from __future__ import annotations

import json

import numpy as np
import pytest
from app_harness import (  # noqa: F401
    SIGNAL_TIMEOUT_MS,
    draw_stroke,
    make_window,
    needs_display,
    settle,
    start_demo,
    wait_demos,
)
from PySide6.QtWidgets import QMessageBox

from app.session import (
    AUTOSAVE_NAME,
    SESSION_VERSION,
    RunMarker,
    SessionError,
    SessionState,
    decode_png,
    load_session,
    save_session,
)
from core.shapes import generate, primitive_mesh

pytestmark = needs_display


def _explore_a_bit(qtbot, w):
    start_demo(qtbot, w, 2)
    names = w.modes.attribute_names()
    w.modes.strength_box(names[1]).setValue(0.5)
    w.modes.checkbox(names[0]).click()
    w.modes.checkbox(names[1]).click()
    settle(qtbot, w)
    w.slider.set_alpha(1.4, notify=True)
    draw_stroke(qtbot, w.canvas, [(30, 30), (90, 60)])
    settle(qtbot, w)
    return {names[0]: 1.0, names[1]: 0.5}


def test_session_file_round_trip(tmp_path):
    shape = generate("chair", 5)
    sketch = np.full((256, 256), 255, np.uint8)
    sketch[100:110, 20:200] = 0
    source = {"kind": "shape", "shape": shape.to_json()}
    state = SessionState("chair", source, "text", {"armrests": 0.5}, "a chair with armrests", "a chair", 0.75, 2, 6, sketch)
    path = save_session(tmp_path / "s.clipx", state)
    data = json.loads(path.read_text())
    assert data["format"] == "clipxplore-session" and data["version"] == SESSION_VERSION
    back = load_session(path)
    assert np.array_equal(back.sketch, sketch)
    back.sketch = state.sketch = None
    assert back == state


@pytest.mark.parametrize(
    "content, words",
    [
        ("{not json", "not JSON"),
        ('{"format": "something-else"}', "not a CLIPXPlore session"),
        ('{"format": "clipxplore-session", "version": 99, "source": {}}', "newer CLIPXPlore"),
        (
            '{"format": "clipxplore-session", "version": 1, "category": "chair", '
            '"source": {"kind": "shape", "shape": {}}, "sketch_png": "@@@"}',
            "damaged sketch",
        ),
    ],
)
def test_bad_session_files_are_refused_in_plain_words(tmp_path, content, words):
    path = tmp_path / "bad.clipx"
    path.write_text(content)
    with pytest.raises(SessionError, match=words):
        load_session(path)


def test_opening_a_bad_session_in_the_window_shows_a_dialog(qtbot, make_window, tmp_path):
    w = make_window()
    path = tmp_path / "bad.clipx"
    path.write_text("{not json")
    assert not w.open_session(path)
    box = w.reporter.dialog
    assert isinstance(box, QMessageBox) and box.isVisible()
    assert "not JSON" in box.text() and "Traceback" not in box.text()
    box.close()


def test_save_and_open_a_session_restores_the_exploration(qtbot, make_window, tmp_path):
    w = make_window()
    weights = _explore_a_bit(qtbot, w)
    edited, alpha = w.canvas.sketch(), w.slider.alpha()
    path = tmp_path / "mine.clipx"
    with qtbot.waitSignal(w.fileWritten, timeout=SIGNAL_TIMEOUT_MS):
        w.save_session(path)
    w.close()

    w2 = make_window(settings_file=tmp_path / "other.ini", data_dir=tmp_path / "other")
    with qtbot.waitSignal(w2.directionShown, timeout=SIGNAL_TIMEOUT_MS):
        assert w2.open_session(path)
    settle(qtbot, w2)
    assert w2.browser.category() == "chair"
    assert w2.modes.weights() == weights
    assert abs(w2.slider.alpha() - alpha) < 2e-3
    assert np.array_equal(w2.canvas.sketch(), edited)
    assert w2.state.started.obj == w.browser.shapes()[2]


def test_autosave_and_restore_after_a_crash(qtbot, make_window, tmp_path):
    data_dir = tmp_path / "data"
    w = make_window(data_dir=data_dir)
    weights = _explore_a_bit(qtbot, w)
    w.modes.tabs.setCurrentIndex(1)
    w.modes.target_edit.setText("a chair with a tall back")
    w.modes.tabs.setCurrentIndex(0)
    settle(qtbot, w)
    assert w.autosave_now()
    assert not w.autosave_now()  # nothing changed: no write
    autosaved = load_session(data_dir / AUTOSAVE_NAME)
    assert autosaved.attributes == weights and autosaved.text_target == "a chair with a tall back"
    alpha, edited = w.slider.alpha(), w.canvas.sketch()
    w.close()
    assert not (data_dir / "running").exists()  # a clean exit

    # a clean exit: the next start offers nothing
    w_clean = make_window(data_dir=data_dir)
    qtbot.wait(50)
    assert w_clean.restore_prompt is None
    w_clean.close()

    RunMarker(data_dir).mark_running()  # as a crashed run leaves it
    w2 = make_window(data_dir=data_dir, settings_file=tmp_path / "s2.ini")
    qtbot.waitUntil(lambda: w2.restore_prompt is not None, timeout=SIGNAL_TIMEOUT_MS)
    prompt = w2.restore_prompt
    assert prompt.isVisible() and not prompt.isModal()
    with qtbot.waitSignal(w2.directionShown, timeout=SIGNAL_TIMEOUT_MS):
        prompt.button(QMessageBox.StandardButton.Yes).click()
    settle(qtbot, w2)
    assert w2.modes.weights() == weights
    assert w2.modes.target_edit.text() == "a chair with a tall back"
    assert abs(w2.slider.alpha() - alpha) < 2e-3
    assert np.array_equal(w2.canvas.sketch(), edited)


def test_a_mesh_session_reopens_its_file_and_a_missing_file_is_explained(qtbot, make_window, tmp_path):
    mesh_path = tmp_path / "chair.ply"
    primitive_mesh(generate("chair", 9)).export(mesh_path)
    w = make_window()
    with qtbot.waitSignal(w.startFinished, timeout=SIGNAL_TIMEOUT_MS):
        w.open_mesh(mesh_path, category="car")  # explored as a car, whatever it looks like
    session = tmp_path / "mesh.clipx"
    with qtbot.waitSignal(w.fileWritten, timeout=SIGNAL_TIMEOUT_MS):
        w.save_session(session)
    w.close()

    w2 = make_window(settings_file=tmp_path / "2.ini", data_dir=tmp_path / "2")
    with qtbot.waitSignal(w2.startFinished, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        w2.open_session(session)
    assert blocker.args[0].category == "car" and w2.browser.category() == "car"
    assert all(ex.count("guess_category") == 0 for ex in w2.factory.made.values())

    mesh_path.unlink()
    with qtbot.waitSignal(w2.reporter.reported, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        w2.open_session(session)
    assert "not found" in blocker.args[0].text and w2.reporter.dialog is not None
    w2.reporter.close_dialog()


def test_a_session_sketch_with_a_transparent_background_reads_as_strokes_on_white():
    import base64

    import cv2

    rgba = np.zeros((64, 64, 4), np.uint8)  # black colour channels, the strokes only in alpha
    rgba[30:34, 8:56, 3] = 255
    ok, buf = cv2.imencode(".png", rgba)
    assert ok
    image = decode_png(base64.b64encode(buf.tobytes()).decode("ascii"))
    assert image.shape == (64, 64) and image[0, 0] == 255 and image[32, 32] == 0
    assert (image < 128).mean() == pytest.approx(4 * 48 / 64**2)


def test_after_a_clean_exit_the_last_session_can_be_restored(qtbot, make_window, tmp_path):
    data_dir = tmp_path / "data"
    w = make_window(data_dir=data_dir)
    assert not w.restore_last_action.isEnabled()  # a first launch has nothing to restore
    weights = _explore_a_bit(qtbot, w)
    shape, alpha = w.state.started.obj, w.slider.alpha()
    w.close()  # the autosave is written at close

    w2 = make_window(data_dir=data_dir, settings_file=tmp_path / "s2.ini")
    assert w2.restore_prompt is None  # a clean exit asks nothing ...
    assert w2.restore_last_action.isEnabled()  # ... but keeps the last session
    assert "Restore last session" in w2.statusBar().currentMessage()
    wait_demos(qtbot, w2)
    w2.explore_shape(w2.browser.shapes()[3])  # this run's first autosave must not replace it
    settle(qtbot, w2)
    assert w2.autosave_now()
    with qtbot.waitSignal(w2.directionShown, timeout=SIGNAL_TIMEOUT_MS):
        w2.restore_last_action.trigger()
    settle(qtbot, w2)
    assert w2.state.started.obj == shape and w2.modes.weights() == weights
    assert abs(w2.slider.alpha() - alpha) < 2e-3


def test_a_damaged_last_session_is_explained_in_one_line(qtbot, make_window, tmp_path):
    data_dir = tmp_path / "data"
    data_dir.mkdir()
    (data_dir / AUTOSAVE_NAME).write_text("{ not json")
    w = make_window(data_dir=data_dir)
    assert w.restore_last_action.isEnabled()
    w.restore_last_action.trigger()
    assert w.reporter.dialog is not None and "not a CLIPXPlore session" in w.reporter.dialog.text()
    assert w.state.input is None


def test_replacing_an_edited_sketch_asks_first_and_a_saved_one_does_not(qtbot, make_window, tmp_path):
    w = make_window()
    _explore_a_bit(qtbot, w)  # the sketch is edited
    started = w.state.started
    asked: list[str] = []
    w.confirm = lambda _title, question: asked.append(question) is not None  # answers No
    w.explore_shape(w.browser.shapes()[0])
    settle(qtbot, w)
    assert len(asked) == 1 and "not saved" in asked[0]
    assert w.state.started is started and w.canvas.is_edited()  # declined: nothing replaced
    with qtbot.waitSignal(w.fileWritten, timeout=SIGNAL_TIMEOUT_MS):
        w.save_session(tmp_path / "mine.clipx")
    with qtbot.waitSignal(w.startFinished, timeout=SIGNAL_TIMEOUT_MS):
        w.explore_shape(w.browser.shapes()[0])  # saved: replaced without a question
    assert len(asked) == 1 and w.state.started is not started


def test_recent_sessions_list_the_files_saved_and_opened_newest_first(qtbot, make_window, tmp_path):
    settings_file = tmp_path / "settings.ini"
    w = make_window(settings_file=settings_file)
    w.files.fill_recent_menu(w.recent_menu)
    assert [a.text() for a in w.recent_menu.actions()] == ["(none yet)"]
    weights = _explore_a_bit(qtbot, w)
    for name in ("first.clipx", "second.clipx"):
        with qtbot.waitSignal(w.fileWritten, timeout=SIGNAL_TIMEOUT_MS):
            w.save_session(tmp_path / name)
    w.files.fill_recent_menu(w.recent_menu)
    assert [a.text() for a in w.recent_menu.actions()] == ["second.clipx", "first.clipx"]
    w.close()
    w2 = make_window(settings_file=settings_file, data_dir=tmp_path / "data2")  # the next launch keeps them
    w2.files.fill_recent_menu(w2.recent_menu)
    first = next(a for a in w2.recent_menu.actions() if a.text() == "first.clipx")
    with qtbot.waitSignal(w2.directionShown, timeout=SIGNAL_TIMEOUT_MS):
        first.trigger()
    settle(qtbot, w2)
    assert w2.modes.weights() == weights
    assert [p.name for p in w2.settings.recent_sessions()] == ["first.clipx", "second.clipx"]  # opened: newest
    (tmp_path / "second.clipx").unlink()
    assert [p.name for p in w2.settings.recent_sessions()] == ["first.clipx"]  # a file gone is not listed
