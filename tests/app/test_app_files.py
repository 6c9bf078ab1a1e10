"""Files in and out of the window: open meshes (dialog path, drop), broken files, exports, clipboard."""

from __future__ import annotations

import os
import stat
from pathlib import Path
from xml.etree import ElementTree

import cv2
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
from fake_engine import FakeExplorer, fake_factory
from PySide6.QtCore import QMimeData, QPointF, Qt, QUrl
from PySide6.QtGui import QDropEvent, QGuiApplication
from PySide6.QtWidgets import QMessageBox

from core.explore.contract import DirectionSpec
from core.shapes import generate, primitive_mesh

pytestmark = needs_display


@pytest.fixture
def table_obj(tmp_path):
    """A real OBJ file of a procedural table, z up (as a CAD file would be)."""
    mesh = primitive_mesh(generate("table", 3))
    mesh = mesh.copy()
    mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))  # y up -> z up
    path = tmp_path / "my table.obj"
    mesh.export(path)
    return path


def test_opening_a_mesh_presets_the_category_to_the_guess_and_explores_it(qtbot, make_window, table_obj):
    w = make_window()
    wait_demos(qtbot, w)
    w.browser.set_up_axis("z")
    with qtbot.waitSignal(w.startFinished, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        w.open_mesh(table_obj)
    started = blocker.args[0]
    assert explorer(w, "chair").count("guess_category") == 1  # asked of the explorer that was open
    same = FakeExplorer("chair")  # a twin, so the test itself never calls the window's explorer
    guesses = same.guess_category(same.render_sketch(started.obj))
    best = max(guesses, key=guesses.get)
    assert w.browser.category() == best == started.category
    assert started.obj.bounds[1][1] - started.obj.bounds[0][1] < 0.95  # normalised into the unit cube
    assert w.session_state().source == {"kind": "mesh", "path": str(table_obj.resolve()), "up": "z"}
    assert w.viewport.mesh("input") is started.start.input_mesh


def test_a_broken_mesh_file_shows_a_plain_error_dialog(qtbot, make_window, tmp_path):
    w = make_window()
    wait_demos(qtbot, w)
    bad = tmp_path / "broken.obj"
    bad.write_text("this is not\nan obj file\nv 1 2\nf 9 9 9\n")
    with qtbot.waitSignal(w.reporter.reported, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        w.open_mesh(bad)
    message = blocker.args[0]
    box = w.reporter.dialog
    assert isinstance(box, QMessageBox) and box.isVisible() and not box.isModal()
    assert "broken.obj" in box.windowTitle()
    assert "Traceback" not in box.text()
    assert message.text and "Traceback" not in message.text
    assert "broken.obj" in w.statusBar().currentMessage()
    box.close()
    assert w.state.started is None  # nothing half-loaded


def test_an_unknown_format_says_which_formats_work(qtbot, make_window, tmp_path):
    w = make_window()
    bad = tmp_path / "model.fbx"
    bad.write_bytes(b"\x00" * 64)
    with qtbot.waitSignal(w.reporter.reported, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        w.open_mesh(bad)
    assert "OBJ" in blocker.args[0].text
    w.reporter.close_dialog()


def test_dropping_a_mesh_file_on_the_window_opens_it(qtbot, make_window, table_obj):
    w = make_window()
    wait_demos(qtbot, w)
    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(str(table_obj))])
    event = QDropEvent(QPointF(50, 50), Qt.DropAction.CopyAction, mime, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier)
    # Qt delivers a synthetic drop only inside a real drag, so the handler is called as Qt would
    with qtbot.waitSignal(w.startFinished, timeout=SIGNAL_TIMEOUT_MS):
        w.dropEvent(event)
    assert event.isAccepted()
    assert w.session_state().source["kind"] == "mesh"


def test_dropping_another_kind_of_file_is_refused(qtbot, make_window, tmp_path):
    w = make_window()
    text = tmp_path / "notes.txt"
    text.write_text("hello")
    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(str(text))])
    event = QDropEvent(QPointF(50, 50), Qt.DropAction.CopyAction, mime, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier)
    w.dropEvent(event)
    assert not event.isAccepted()


@pytest.mark.parametrize("ext", ["obj", "ply", "stl", "glb"])
def test_exporting_the_shape_and_reading_it_back(qtbot, make_window, tmp_path, ext):
    w = make_window()
    start_demo(qtbot, w)
    w.modes.checkbox(w.modes.attribute_names()[0]).click()
    settle(qtbot, w)
    shown = w.viewport.mesh("result")
    path = tmp_path / "out" / f"explored.{ext}"
    with qtbot.waitSignal(w.fileWritten, timeout=SIGNAL_TIMEOUT_MS):
        w.export_shape(path)
    back = trimesh.load(path, force="mesh")
    assert len(back.faces) == len(shown.faces)
    assert np.allclose(back.bounds, shown.bounds, atol=1e-4)
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # no temporary file left behind


def _ink_iou(a: np.ndarray, b: np.ndarray) -> float:
    ia, ib = a < 128, b < 128
    return float((ia & ib).sum() / max((ia | ib).sum(), 1))


def _at(sketch: np.ndarray, size: int) -> np.ndarray:
    return np.where(cv2.resize(sketch, (size, size), interpolation=cv2.INTER_AREA) < 160, 0, 255).astype(np.uint8)


def test_the_edited_sketch_exports_at_1024_px_with_the_strokes_replayed(qtbot, make_window, tmp_path):
    """The PNG is the input rendered again at 1024 px with the strokes drawn again over it: at
    the canvas's size it shows what the canvas shows, and it is sharper than the canvas scaled up."""
    w = make_window()
    start_demo(qtbot, w)
    draw_stroke(qtbot, w.canvas, [(40, 230), (128, 200), (216, 230)])
    draw_stroke(qtbot, w.canvas, [(60, 60), (80, 90)], button=Qt.MouseButton.RightButton)  # an erasure
    assert [type(e).__name__ for e in w.canvas.edits()] == ["Stroke", "Stroke"]
    path = tmp_path / "sketch.png"
    with qtbot.waitSignal(w.fileWritten, timeout=SIGNAL_TIMEOUT_MS):
        w.export_sketch(path)
    big = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    assert big.shape == (1024, 1024)
    small = w.canvas.sketch()
    assert _ink_iou(_at(big, 256), small) > 0.6
    stroke_band = np.zeros((256, 256), bool)
    stroke_band[195:236, 36:221] = True  # the new stroke is there in the export
    assert (big < 128)[np.repeat(np.repeat(stroke_band, 4, 0), 4, 1)].mean() > 0.05
    # fine lines: the 1024 px export has thinner strokes than the 256 px canvas scaled ×4
    upscaled = cv2.resize(small, (1024, 1024), interpolation=cv2.INTER_NEAREST)
    assert (big < 128).mean() < (upscaled < 128).mean()


def test_undo_takes_a_stroke_out_of_the_export_too(qtbot, make_window):
    w = make_window()
    start_demo(qtbot, w)
    draw_stroke(qtbot, w.canvas, [(40, 230), (216, 230)])
    assert len(w.canvas.edits()) == 1
    w.canvas.undo_stack.undo()
    assert w.canvas.edits() == ()
    w.canvas.undo_stack.redo()
    assert len(w.canvas.edits()) == 1
    w.canvas.reset()
    assert type(w.canvas.edits()[-1]).__name__ == "Replace"


def test_the_sketch_exports_as_an_svg_drawing_of_the_same_ink(qtbot, make_window, tmp_path):
    w = make_window()
    start_demo(qtbot, w)
    draw_stroke(qtbot, w.canvas, [(40, 230), (216, 230)])
    png, svg = tmp_path / "sketch.png", tmp_path / "sketch.svg"
    for path in (png, svg):
        with qtbot.waitSignal(w.fileWritten, timeout=SIGNAL_TIMEOUT_MS):
            w.export_sketch(path)
    root = ElementTree.parse(svg).getroot()
    assert root.tag.endswith("svg") and root.get("viewBox") == "0 0 1024 1024"
    d = next(el for el in root.iter() if el.tag.endswith("path")).get("d")
    page = np.full((1024, 1024), 255, np.uint8)
    polys = []
    for sub in filter(None, (part.strip().lstrip("M") for part in d.split("Z"))):
        corners = np.array([[float(v) for v in pair.split(",")] for pair in sub.split()])
        polys.append(np.round(corners * 16).astype(np.int32))
    cv2.fillPoly(page, polys, 0, cv2.LINE_8, 4)  # even-odd: holes in the ink stay paper
    assert _ink_iou(page, cv2.imread(str(png), cv2.IMREAD_GRAYSCALE)) > 0.9


def test_a_sketch_export_to_an_unknown_format_is_refused_at_once(qtbot, make_window, tmp_path):
    w = make_window()
    start_demo(qtbot, w)
    out = tmp_path / "out"
    out.mkdir()
    assert w.export_sketch(out / "sketch.jpg") is None
    assert ".png or .svg" in w.reporter.last.text
    w.reporter.close_dialog()
    assert list(out.iterdir()) == []


@pytest.mark.parametrize("umask", [0o022, 0o027, 0o077])
def test_exported_files_take_the_users_umask(qtbot, make_window, tmp_path, umask):
    """A written file has the mode an ordinary save gives it, not the temporary file's 0600."""
    w = make_window()
    start_demo(qtbot, w)
    old = os.umask(umask)
    try:
        for path, export in ((tmp_path / "shape.obj", w.export_shape), (tmp_path / "sketch.png", w.export_sketch)):
            with qtbot.waitSignal(w.fileWritten, timeout=SIGNAL_TIMEOUT_MS):
                export(path)
            assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask, path.name
    finally:
        os.umask(old)


def test_export_before_anything_is_explored_says_so(qtbot, make_window, tmp_path):
    w = make_window()
    assert w.export_shape(tmp_path / "x.obj") is None
    assert "explore a shape first" in w.reporter.last.text
    w.reporter.close_dialog()


def test_copy_view_puts_a_picture_on_the_clipboard(qtbot, make_window):
    w = make_window()
    start_demo(qtbot, w)
    w.copy_view_action.trigger()
    image = QGuiApplication.clipboard().image()
    assert not image.isNull() and image.width() > 10


def test_changing_the_category_re_explores_an_opened_mesh(qtbot, make_window, table_obj):
    w = make_window()
    wait_demos(qtbot, w)
    with qtbot.waitSignal(w.startFinished, timeout=SIGNAL_TIMEOUT_MS):
        w.open_mesh(table_obj, up="z")
    asked: list[str] = []
    w.confirm = lambda _title, question: asked.append(question) or True
    other = "car" if w.browser.category() != "car" else "chair"
    with qtbot.waitSignal(w.startFinished, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        w.browser.category_box.setCurrentIndex(w.browser.category_box.findData(other))
    assert len(asked) == 1 and table_obj.name in asked[0]  # it asked first
    assert blocker.args[0].category == other
    assert w.modes.attribute_names() == explorer(w, other).attributes
    assert w.session_state().category == other


def test_declining_a_category_change_keeps_the_opened_mesh_and_its_exploration(qtbot, make_window, table_obj):
    w = make_window()
    wait_demos(qtbot, w)
    with qtbot.waitSignal(w.startFinished, timeout=SIGNAL_TIMEOUT_MS):
        w.open_mesh(table_obj, up="z")
    started, category = w.state.started, w.browser.category()
    w.confirm = lambda _title, _question: False
    other = "car" if category != "car" else "chair"
    w.browser.category_box.setCurrentIndex(w.browser.category_box.findData(other))
    settle(qtbot, w)
    assert w.browser.category() == category and w.state.started is started
    assert w.modes.isEnabled() and w.slider.isEnabled()
    assert explorer(w, category).count("start") == 1 and other not in w.factory.made


def test_cancelling_the_new_fit_goes_back_to_the_shape_explored_before(qtbot, make_window, table_obj):
    w = make_window(factory=fake_factory(start_delay=2.0, iterations=2000))
    wait_demos(qtbot, w)
    with qtbot.waitSignal(w.startFinished, timeout=SIGNAL_TIMEOUT_MS):
        w.open_mesh(table_obj, up="z")
    started, category = w.state.started, w.browser.category()
    result = w.viewport.mesh("result")
    w.confirm = lambda _title, _question: True
    other = "car" if category != "car" else "chair"
    w.browser.category_box.setCurrentIndex(w.browser.category_box.findData(other))
    qtbot.waitUntil(lambda: w.cancel_button.isVisible() and w.progress.maximum() > 0, timeout=SIGNAL_TIMEOUT_MS)
    assert not w.modes.isEnabled()  # while it fits
    with qtbot.waitSignal(w.startFailed, timeout=SIGNAL_TIMEOUT_MS):
        qtbot.mouseClick(w.cancel_button, Qt.MouseButton.LeftButton)
    settle(qtbot, w)
    # a usable window on the last good state: the shape, its category, its controls
    assert w.state.started is started and w.state.category == category == w.browser.category()
    assert w.modes.isEnabled() and w.slider.isEnabled() and w.canvas.isEnabled()
    assert w.viewport.mesh("result") is result
    assert "Back to the shape you had" in w.statusBar().currentMessage()
    with qtbot.waitSignal(w.directionShown, timeout=SIGNAL_TIMEOUT_MS):
        w.request_direction(DirectionSpec("attribute", weights={explorer(w, category).attributes[0]: 1.0}))


def test_an_export_name_says_the_shape_the_edit_and_its_alpha():
    from app.export import suggested_name

    shape = {"kind": "shape", "shape": {"seed": 7}}
    armrests = DirectionSpec("attribute", weights={"armrests": 1.0, "cushion": 0.0})
    assert suggested_name("chair", shape, armrests, 1.25) == "chair-seed7-armrests-a1.25.obj"
    tall = DirectionSpec("text", target="A chair with a TALL back, please, and a few more words")
    mesh = {"kind": "mesh", "path": "/home/me/ivar_0668.obj"}
    assert suggested_name("chair", mesh, tall, 0.8, "png") == "ivar-0668-a-chair-with-a-tall-back-a0.80.png"
    assert suggested_name("car", {"kind": "shape", "shape": {"seed": 3}}, None, 0.0) == "car-seed3.obj"
    assert suggested_name("table", mesh, DirectionSpec("sketch"), 2.0, "ply") == "ivar-0668-sketch-a2.00.ply"


def test_the_export_dialog_proposes_that_name_in_the_export_folder(qtbot, make_window):
    w = make_window()
    started = start_demo(qtbot, w)
    attribute = w.modes.attribute_names()[0]
    w.modes.checkbox(attribute).click()
    settle(qtbot, w)
    proposal = Path(w.files.suggested_export("obj"))
    assert proposal.name.startswith(f"{started.category}-seed{started.obj.seed}-{attribute.replace('_', '-')}-a")
    assert proposal.suffix == ".obj" and str(proposal.parent) == w.settings.folder("export")


@pytest.fixture
def chair_obj(tmp_path):
    path = tmp_path / "my chair.obj"
    primitive_mesh(generate("chair", 4)).export(path)  # y up, as generated
    return path


def test_an_up_axis_is_chosen_per_file_and_never_sticks_to_the_next(qtbot, make_window, table_obj, chair_obj, tmp_path):
    settings_file = tmp_path / "settings.ini"
    w = make_window(settings_file=settings_file)
    wait_demos(qtbot, w)
    w.browser.set_up_axis("z")  # picked with no mesh open: the next file's
    with qtbot.waitSignal(w.startFinished, timeout=SIGNAL_TIMEOUT_MS):
        w.open_mesh(table_obj)
    assert w.session_state().source["up"] == "z" and w.browser.up_axis() == "z"
    with qtbot.waitSignal(w.startFinished, timeout=SIGNAL_TIMEOUT_MS):
        w.open_mesh(chair_obj)  # another file: guessed, not the table's z
    assert w.browser.up_axis() == "auto" and w.session_state().source["up"] == "y"
    # chosen with a mesh open: that file opens again that way, and keeps the choice
    with qtbot.waitSignal(w.startFinished, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        w.browser.set_up_axis("x")
    assert blocker.args[0].obj.metadata["up"] == "x" and w.session_state().source["up"] == "x"
    w.close()
    w2 = make_window(settings_file=settings_file)  # the next launch starts on the guess
    wait_demos(qtbot, w2)
    assert w2.browser.up_axis() == "auto"
    with qtbot.waitSignal(w2.startFinished, timeout=SIGNAL_TIMEOUT_MS):
        w2.open_mesh(chair_obj)
    assert w2.browser.up_axis() == "x" and w2.session_state().source["up"] == "x"  # the file's own choice
    with qtbot.waitSignal(w2.startFinished, timeout=SIGNAL_TIMEOUT_MS):
        w2.open_mesh(table_obj)
    assert w2.browser.up_axis() == "z"


def test_a_mesh_explored_from_a_file_exports_in_that_files_frame_and_units(qtbot, make_window, table_obj, tmp_path):
    from core.shapes.mesh import file_transform

    w = make_window()
    wait_demos(qtbot, w)
    with qtbot.waitSignal(w.startFinished, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        w.open_mesh(table_obj, up="z")
    start = blocker.args[0].start
    to_file = file_transform(start.input_mesh)
    assert to_file is not None
    # the input, mapped back, is the file's own geometry: its frame, position and size
    file_mesh = trimesh.load(table_obj, force="mesh")
    back = trimesh.transform_points(start.input_mesh.vertices, to_file)
    np.testing.assert_allclose([back.min(0), back.max(0)], file_mesh.bounds, atol=1e-5)
    shown = w.state.mesh
    assert w.file_units_action.isChecked()  # on by default
    with qtbot.waitSignal(w.fileWritten, timeout=SIGNAL_TIMEOUT_MS):
        w.export_shape(tmp_path / "in file units.obj")
    exported = trimesh.load(tmp_path / "in file units.obj", force="mesh")
    expected = trimesh.transform_points(shown.vertices, to_file)
    np.testing.assert_allclose(exported.bounds, [expected.min(0), expected.max(0)], atol=1e-4)
    w.file_units_action.trigger()  # off: the unit cube the model works in
    with qtbot.waitSignal(w.fileWritten, timeout=SIGNAL_TIMEOUT_MS):
        w.export_shape(tmp_path / "unit cube.obj")
    cube = trimesh.load(tmp_path / "unit cube.obj", force="mesh")
    np.testing.assert_allclose(cube.bounds, shown.bounds, atol=1e-4)
