"""Crashes: the app killed with SIGKILL offers the edit back intact; an interrupted export
leaves the old file or the new one, never a truncated one.

Crash and restore, end to end: ``python -m app.launcher`` (the ``clipxplore`` entry) runs
as a child process on the test's X display, with its own settings and data folders
(XDG_CONFIG_HOME / XDG_DATA_HOME, where QSettings and QStandardPaths put them). The test
is the user: it sends real X input events through XTEST (tests/reliability/x11_input.py)
to pick the first demo chair, draw a stroke on the sketch, tick an attribute and click
the α groove. Where to click is measured on a twin window in this process (the same
MainWindow and AppConfig, on the fake engine, on the same display): the layout does not
depend on the engine. The app's own autosave (every 5 s) is the only thing read from
the child: once it holds the edit, the child is killed with SIGKILL. Started again, the
app offers to restore; the test clicks Yes, and the relaunched app's own autosave must
come back byte for byte what the killed one had written (same shape, sketch PNG, α,
attributes, prompts). Then Ctrl+Q quits it cleanly (exit 0, the crash marker removed).

Exports: a child process exporting through app.export.export_shape, its writer slowed to
a trickle of real OBJ bytes, is killed half-way: the target still holds the old file byte
for byte, and the stale temporary file is removed by the next export, which replaces
the target with the new complete file. In the window, a writer failing half-way is
reported in a dialog, the old file stays and no temporary file is left.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import trimesh

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "app"))  # the app tests' shared harness

from app_harness import (  # noqa: F401  (make_window is a fixture)
    SIGNAL_TIMEOUT_MS,
    make_window,
    needs_display,
    settle,
    start_demo,
)
from PySide6.QtCore import QPoint, QPointF
from PySide6.QtWidgets import QMessageBox, QStyle, QStyleOptionButton
from x11_input import X11Input

from app import export as app_export
from app.main_window import APP_NAME, AppConfig
from app.session import AUTOSAVE_NAME, RUNNING_MARKER, RunMarker
from core.shapes import Shape

REPO = Path(__file__).resolve().parents[2]
CHAIR_MANIFEST = REPO / "resources" / "bundles" / "chair" / "manifest.json"
RESTORE_TITLE = "Restore the last session?"
LAUNCH_TIMEOUT_S = 180.0  # the window of a cold start on a loaded 2-core machine
STEP_TIMEOUT_S = 120.0  # an engine load or a start plus one autosave period
ATTRIBUTE = "stretchers"  # the first demo chair has none
STROKE = [(40, 40), (70, 30), (100, 45), (125, 30)]  # sketch pixels, in the paper above the chair


def _point(widget, window, p) -> tuple[int, int]:
    q = widget.mapTo(window, p)
    return q.x(), q.y()


def _twin_geometry(qtbot, make_window, tmp_path) -> dict:
    """Where the gestures land, relative to the top-left of the window and of the restore
    prompt: measured on the same window (the app's own AppConfig) with the fake engine."""
    cfg = AppConfig()
    data = tmp_path / "twin-data"
    w = make_window(config=cfg, data_dir=data, settings_file=tmp_path / "twin.ini")
    start_demo(qtbot, w, 0)
    settle(qtbot, w)
    check = w.modes.checkbox(ATTRIBUTE)
    opt = QStyleOptionButton()
    check.initStyleOption(opt)
    indicator = check.style().subElementRect(QStyle.SubElement.SE_CheckBoxIndicator, opt, check).center()
    slider = w.slider.slider
    handle_x = slider.width() * w.slider.position_of(w.slider.alpha()) / w.slider.steps
    groove_x = int(0.15 * slider.width())  # far from the handle: a click there pages α down
    assert abs(groove_x - handle_x) > 100, "the test's groove click would land on the handle"
    geometry = {
        "window": (w.width(), w.height()),
        "attributes": w.modes.attribute_names(),
        "thumb": _point(w.browser.list.viewport(), w, w.browser.item_rect_center(0)),
        "stroke": [_point(w.canvas, w, w.canvas.to_widget(QPointF(x, y)).toPoint()) for x, y in STROKE],
        "attribute": _point(check, w, indicator),
        "attribute_tab": _point(w.modes.tabs.tabBar(), w, w.modes.tabs.tabBar().tabRect(0).center()),
        "groove": _point(slider, w, QPoint(groove_x, slider.height() // 2)),
        "status": _point(w.statusBar(), w, QPoint(w.statusBar().width() // 2, w.statusBar().height() // 2)),
    }
    assert w.autosave_now()
    w.close()
    RunMarker(data).mark_running()  # as a crashed run leaves it: the next window offers to restore
    w2 = make_window(config=cfg, data_dir=data, settings_file=tmp_path / "twin2.ini")
    qtbot.waitUntil(lambda: w2.restore_prompt is not None and w2.restore_prompt.isVisible(), timeout=SIGNAL_TIMEOUT_MS)
    box = w2.restore_prompt
    qtbot.wait(50)
    yes = box.button(QMessageBox.StandardButton.Yes)
    geometry["prompt"] = (box.width(), box.height())
    geometry["yes"] = _point(yes, box, yes.rect().center())
    box.close()
    w2.close()
    return geometry


class _App:
    """``python -m app.launcher`` in a child process with its own settings and data folders."""

    def __init__(self, root: Path, log_name: str) -> None:
        self.env = dict(os.environ, XDG_CONFIG_HOME=str(root / "config"), XDG_DATA_HOME=str(root / "share"))
        self.data_dir = root / "share" / APP_NAME / APP_NAME  # QStandardPaths.AppDataLocation there
        self.log = root / log_name
        root.mkdir(parents=True, exist_ok=True)
        with open(self.log, "wb") as out:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "app.launcher"], cwd=REPO, env=self.env, stdout=out, stderr=subprocess.STDOUT
            )

    def alive(self) -> bool:
        return self.proc.poll() is None

    def output(self) -> str:
        return self.log.read_text(errors="replace")[-3000:]

    def stop(self) -> None:
        if self.alive():
            self.proc.kill()
            self.proc.wait(30)


def _read_session(path: Path) -> dict | None:
    try:
        return json.loads(path.read_bytes())
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def _wait(what: str, predicate, app: _App, timeout_s: float = STEP_TIMEOUT_S, retry=None, retry_s: float = 7.0):
    """Poll ``predicate`` until it returns something true; ``retry()`` every ``retry_s``."""
    end = time.monotonic() + timeout_s
    next_retry = time.monotonic() + retry_s
    while time.monotonic() < end:
        assert app.alive(), f"the app exited ({app.proc.returncode}) while waiting for {what}:\n{app.output()}"
        value = predicate()
        if value:
            return value
        if retry is not None and time.monotonic() >= next_retry:
            retry()
            next_retry = time.monotonic() + retry_s
        time.sleep(0.2)
    raise AssertionError(f"timed out after {timeout_s:.0f} s waiting for {what}:\n{app.output()}")


@pytest.mark.soak
@needs_display
@pytest.mark.skipif(not CHAIR_MANIFEST.is_file(), reason="the chair bundle (resources/bundles/chair) is not built")
@pytest.mark.skipif(
    not X11Input.available(), reason="sending X input needs libX11 and libXtst (scripts/setup.sh installs libxtst6)"
)
def test_a_killed_app_offers_the_edit_back_intact(qtbot, make_window, tmp_path):
    t0 = time.perf_counter()
    geo = _twin_geometry(qtbot, make_window, tmp_path)
    manifest = json.loads(CHAIR_MANIFEST.read_text())
    assert geo["attributes"] == tuple(manifest["directions"]), "the twin's attribute rows are not the bundle's"
    first_demo = Shape.from_json(manifest["demo_shapes"][0])
    assert not first_demo.attributes[ATTRIBUTE]
    x = X11Input()
    width, height = x.screen_size()
    targets = [geo["thumb"], geo["attribute_tab"], geo["attribute"], geo["groove"], geo["status"], *geo["stroke"]]
    if not all(0 <= px < width and 0 <= py < height for px, py in targets):
        pytest.skip(f"the screen ({width}x{height}) does not show every widget the test clicks")
    root = tmp_path / "user"
    apps: list[_App] = []
    try:
        # --- first run: explore a demo chair, edit, and get killed ---------------------------
        app = _App(root, "first-run.log")
        apps.append(app)
        autosave, marker = app.data_dir / AUTOSAVE_NAME, app.data_dir / RUNNING_MARKER
        win = x.wait_window(app.proc.pid, APP_NAME, LAUNCH_TIMEOUT_S, app.alive)
        assert (win.width, win.height) == geo["window"], "the app's window is not laid out like the twin"

        def at(p):
            return win.x + p[0], win.y + p[1]

        def click_thumb():
            x.click(*at(geo["thumb"]))

        # the list fills once the engine has loaded; the click takes once the autosave names the shape
        click_thumb()
        saved = _wait(
            "the autosave of the chosen shape", lambda: _read_session(autosave), app, LAUNCH_TIMEOUT_S, retry=click_thumb
        )
        assert saved["source"] == {"kind": "shape", "shape": first_demo.to_json()}
        assert saved["sketch_png"] is None

        def stroke():
            x.drag([at(p) for p in geo["stroke"]])

        # the canvas is enabled once the start is done: stroke until the autosave holds a sketch; the
        # stroke opens the sketch tab, so back to the attributes tab to tick one
        stroke()
        _wait("the autosave of the stroke", lambda: (_read_session(autosave) or {}).get("sketch_png"), app, retry=stroke)
        x.click(*at(geo["attribute_tab"]))
        _wait("the autosave of the attributes tab", lambda: (_read_session(autosave) or {}).get("mode") == "attribute", app)
        x.click(*at(geo["attribute"]))
        ticked = _wait(
            "the autosave of the ticked attribute",
            lambda: (s := _read_session(autosave)) and s["attributes"] == {ATTRIBUTE: 1.0} and s,
            app,
        )
        alpha_before = ticked["alpha"]
        x.click(*at(geo["groove"]))
        _wait("the autosave of the new α", lambda: (s := _read_session(autosave)) and s["alpha"] < alpha_before, app)
        assert marker.read_text() == str(app.proc.pid)
        app.proc.send_signal(signal.SIGKILL)
        assert app.proc.wait(30) == -signal.SIGKILL
        saved_bytes = autosave.read_bytes()
        saved_inode = autosave.stat().st_ino
        edit = json.loads(saved_bytes)  # what the killed run had autosaved: the whole edit
        assert edit["source"] == {"kind": "shape", "shape": first_demo.to_json()}
        assert edit["attributes"] == {ATTRIBUTE: 1.0} and edit["alpha"] < alpha_before and edit["sketch_png"]
        assert marker.is_file(), "a killed run leaves its running marker"
        crashed_s = time.perf_counter() - t0

        # --- second run: the restore offer brings the edit back --------------------------------
        app2 = _App(root, "second-run.log")
        apps.append(app2)
        prompt = x.wait_window(app2.proc.pid, RESTORE_TITLE, LAUNCH_TIMEOUT_S, app2.alive)
        assert (prompt.width, prompt.height) == geo["prompt"]
        time.sleep(0.3)
        x.click(prompt.x + geo["yes"][0], prompt.y + geo["yes"][1])

        def restored():
            try:
                return autosave.stat().st_ino != saved_inode and autosave.read_bytes() == saved_bytes
            except FileNotFoundError:
                return False

        try:
            _wait("the relaunched app's autosave of the restored session", restored, app2)
        except AssertionError:
            now = _read_session(autosave) or {}
            then = json.loads(saved_bytes)
            diff = {k: (then.get(k), now.get(k)) for k in set(then) | set(now) if then.get(k) != now.get(k)}
            raise AssertionError(f"the restored session differs from the killed one: {diff}") from None
        assert marker.read_text() == str(app2.proc.pid)
        restored_s = time.perf_counter() - t0

        # --- a clean quit: Ctrl+Q in the window --------------------------------------------------
        x.click(*at(geo["status"]))
        x.key("Control_L", "q")
        assert app2.proc.wait(60) == 0, app2.output()
        assert not marker.exists(), "a clean exit removes the running marker"
        assert autosave.read_bytes() == saved_bytes
        assert not list(app2.data_dir.glob(".*.part*")), "a temporary autosave file was left behind"
        print(
            f"\ncrash recovery: edit autosaved and killed after {crashed_s:.0f} s, restored byte for byte after "
            f"{restored_s:.0f} s, clean quit after {time.perf_counter() - t0:.0f} s; session "
            f"alpha={edit['alpha']} attributes={edit['attributes']} sketch PNG {len(edit['sketch_png'])} base64 chars"
        )
    finally:
        for a in apps:
            a.stop()
        x.close()


# --- exports ----------------------------------------------------------------------------------------

SLOW_WRITER = textwrap.dedent(
    """
    import sys, time
    import trimesh
    import app.export
    from pathlib import Path

    def slow_export_mesh(mesh, path):  # a slow disk: the real OBJ bytes, a trickle at a time
        data = mesh.export(file_type="obj").encode()
        with open(path, "wb") as fh:
            for i in range(0, len(data), 4096):
                fh.write(data[i:i + 4096])
                fh.flush()
                time.sleep(0.01)
        return Path(path)

    app.export.export_mesh = slow_export_mesh
    mesh = trimesh.creation.icosphere(subdivisions=4)
    print("exporting", flush=True)
    app.export.export_shape(mesh, sys.argv[1])
    print("done", flush=True)
    """
)


def _parts(target: Path) -> list[Path]:
    return sorted(target.parent.glob(f".{target.stem}.*.part{target.suffix}"))


def _mesh_bytes(mesh, fmt: str) -> bytes:
    data = mesh.export(file_type=fmt)
    return data.encode() if isinstance(data, str) else data


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_an_export_killed_half_way_leaves_the_old_file(tmp_path):
    target = tmp_path / "my chair.obj"
    old_mesh = trimesh.creation.box()
    app_export.export_shape(old_mesh, target)
    old = _sha(target)
    new_mesh = trimesh.creation.icosphere(subdivisions=4)
    full_size = len(_mesh_bytes(new_mesh, "obj"))
    proc = subprocess.Popen(
        [sys.executable, "-c", SLOW_WRITER, str(target)], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT
    )
    try:
        end = time.monotonic() + 60
        part_size = 0
        while time.monotonic() < end and proc.poll() is None:
            parts = _parts(target)
            if parts and parts[0].stat().st_size >= full_size // 2:
                part_size = parts[0].stat().st_size
                break
            time.sleep(0.005)
        assert part_size, f"the export never got half-way: {proc.communicate(timeout=30)[0]!r}"
        proc.send_signal(signal.SIGKILL)
        assert proc.wait(30) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(30)
    out = proc.stdout.read().decode()
    proc.stdout.close()
    assert "done" not in out
    # the target is the old file, whole; the half-written one is a temporary beside it
    assert _sha(target) == old
    assert len(trimesh.load(target, force="mesh").faces) == len(old_mesh.faces)
    parts = _parts(target)
    assert len(parts) == 1 and full_size // 2 <= parts[0].stat().st_size < full_size
    # the next export removes the dead writer's leftover and writes the new file whole
    app_export.export_shape(new_mesh, target)
    assert _parts(target) == []
    assert target.stat().st_size == full_size
    assert len(trimesh.load(target, force="mesh").faces) == len(new_mesh.faces)
    print(f"\nexport killed at {part_size} of {full_size} bytes: the old file stayed, the leftover was cleaned up")


def test_a_failing_exporter_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    target = tmp_path / "shape.ply"
    app_export.export_shape(trimesh.creation.box(), target)
    old = _sha(target)

    def half_then_fail(mesh, path):
        data = _mesh_bytes(mesh, "ply")
        Path(path).write_bytes(data[: len(data) // 2])
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(app_export, "export_mesh", half_then_fail)
    with pytest.raises(OSError, match="No space left"):
        app_export.export_shape(trimesh.creation.icosphere(subdivisions=3), target)
    assert _sha(target) == old
    assert _parts(target) == []


@needs_display
def test_an_export_failing_in_the_window_is_reported_and_keeps_the_old_file(qtbot, make_window, tmp_path, monkeypatch):
    w = make_window()
    start_demo(qtbot, w, 0)
    settle(qtbot, w)
    target = tmp_path / "explored.stl"
    with qtbot.waitSignal(w.fileWritten, timeout=SIGNAL_TIMEOUT_MS):
        w.export_shape(target)
    old = _sha(target)
    written = trimesh.load(target, force="mesh")
    assert np.allclose(written.bounds, w.state.mesh.bounds, atol=1e-4)

    def half_then_fail(mesh, path):
        data = _mesh_bytes(mesh, "stl")
        Path(path).write_bytes(data[: len(data) // 2])
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(app_export, "export_mesh", half_then_fail)
    with qtbot.waitSignal(w.reporter.reported, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        w.export_shape(target)
    assert "explored.stl" in blocker.args[0].title
    assert w.reporter.dialog is not None and w.reporter.dialog.isVisible()
    w.reporter.close_dialog()
    assert _sha(target) == old
    assert _parts(target) == []
