#!/usr/bin/env python
"""Screenshots of the app on the real engine: one scripted exploration per mode.

Opens the real window (``MainWindow`` with ``core.explore.load_explorer``) at 1280×800 on
the current DISPLAY (run it under ``xvfb-run -a -s "-screen 0 1600x1200x24"`` on a
headless machine) with throw-away settings, and saves:

- ``docs/app_attribute.png``: a demo chair without armrests, "armrests" ticked, α moved,
  the candidates strip shown and one picked;
- ``docs/app_text.png``: the target "a chair with a tall back";
- ``docs/app_sketch.png``: the sketch edited (the arms drawn on it, the original shown
  in blue under the edit) and Auto α, the automatic choice starred in the strip;
- ``docs/app_welcome.png``: the first window, before anything is explored;
- ``docs/app_restored.png``: the next launch after an exploration, its session restored
  with File ▸ Restore last session;
- ``docs/app_compare.png``: the comparison view: the armrests added, input and result in
  the linked twin views with the difference colours (green gained, red lost).

The 3D view is a native OpenGL window that ``QWidget.grab`` cannot see, so each picture
is the window's grab with the plotter's own screenshot painted where the view is.
Needs resources/bundles/chair.

    xvfb-run -a -s "-screen 0 1600x1200x24" .venv/bin/python scripts/figures/app_screenshots.py [--out docs]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from PySide6.QtCore import QPoint, QRect, QSettings, Qt
from PySide6.QtGui import QImage, QPainter
from PySide6.QtTest import QTest
from PySide6.QtWidgets import QApplication

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))


WINDOW = (1280, 800)
DEMO_WITHOUT_ARMRESTS = 2  # the chair bundle's third demo: back hole and rockers
DEMO_SHORT_BACK = 7  # a spindle back and rockers, no tall back
MAX_BYTES = 300_000


class Timeout(RuntimeError):
    pass


def spin(app: QApplication, seconds: float) -> None:
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        app.processEvents()
        time.sleep(0.005)


def wait_until(app: QApplication, predicate, timeout: float = 120.0, what: str = "") -> None:
    end = time.perf_counter() + timeout
    while not predicate():
        if time.perf_counter() > end:
            raise Timeout(f"timed out waiting for {what or predicate}")
        app.processEvents()
        time.sleep(0.005)


class Waiter:
    """Counts a signal's emissions, so a script can wait for the next one."""

    def __init__(self, signal, accept=lambda *a: True) -> None:
        self.args: list[tuple] = []
        signal.connect(lambda *a: self.args.append(a) if accept(*a) else None)

    def wait(self, app: QApplication, before: int, timeout: float = 120.0, what: str = "") -> tuple:
        wait_until(app, lambda: len(self.args) > before, timeout, what)
        return self.args[-1]


def open_window(app: QApplication, folder: Path):
    from app.main_window import AppConfig, MainWindow, engine_factory
    from app.settings import AppSettings

    settings = QSettings(str(folder / "settings.ini"), QSettings.Format.IniFormat)
    window = MainWindow(
        engine_factory(AppSettings(settings)), settings=settings, data_dir=folder / "data", config=AppConfig(window_size=WINDOW)
    )
    window.confirm = lambda _title, _question: True  # a scripted tour answers its own questions
    window.resize(*WINDOW)
    window.show()
    wait_until(app, lambda: window.browser.list.count() > 0, what="the demo shapes")
    wait_until(app, lambda: window.viewport.warmed_up, what="the 3D view")
    return window


def settle(app: QApplication, window, extra: float = 0.3) -> None:
    wait_until(app, lambda: not window.queue.is_busy() and not window.io.is_busy(), what="the engine")
    spin(app, extra)


def grab(window) -> QImage:
    """The window as the user sees it: its grab, with the 3D view's own picture composited."""
    image = window.grab().toImage().convertToFormat(QImage.Format.Format_RGB888)
    shot = np.ascontiguousarray(window.viewport.screenshot(), dtype=np.uint8)
    h, w = shot.shape[:2]
    view = QImage(shot.data, w, h, 3 * w, QImage.Format.Format_RGB888).copy()
    interactor = window.viewport.plotter.interactor
    top_left = interactor.mapTo(window, QPoint(0, 0))
    painter = QPainter(image)
    painter.drawImage(QRect(top_left, interactor.size()), view)
    painter.end()
    return image


def save(image: QImage, path: Path) -> int:
    """PNG under MAX_BYTES (quantised to a 256-colour palette when the plain PNG is larger)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    image.save(str(path), "PNG", 0)  # quality 0: the most compression
    if path.stat().st_size > MAX_BYTES:
        from PIL import Image

        rgb = np.frombuffer(image.constBits(), np.uint8).reshape(image.height(), image.bytesPerLine())[:, : 3 * image.width()]
        pil = Image.fromarray(rgb.reshape(image.height(), image.width(), 3).copy())
        pil.quantize(256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).save(path, optimize=True)
    return path.stat().st_size


def start_demo(app: QApplication, window, index: int) -> None:
    started = Waiter(window.startFinished)
    before = len(started.args)
    lst = window.browser.list
    QTest.mouseClick(lst.viewport(), Qt.MouseButton.LeftButton, pos=window.browser.item_rect_center(index))
    started.wait(app, before, what=f"demo {index} to start")
    settle(app, window)


def wait_final(app: QApplication, window, action, what: str) -> None:
    finals = Waiter(window.meshShown, accept=lambda res, _a: res == "final")
    action()
    finals.wait(app, 0, what=what)
    settle(app, window)


def attribute_scene(app, window, out: Path) -> int:
    start_demo(app, window, DEMO_WITHOUT_ARMRESTS)
    window.modes.tabs.setCurrentIndex(0)
    wait_final(app, window, lambda: window.modes.checkbox("armrests").click(), "the armrests direction")
    wait_final(app, window, lambda: window.slider.set_alpha(1.2, notify=True), "the shape at α = 1.2")
    shown = Waiter(window.candidatesShown)
    window.strip.set_count(6)
    window.strip.show_button.click()
    shown.wait(app, 0, what="the candidates")
    settle(app, window)
    wait_final(
        app,
        window,
        lambda: QTest.mouseClick(window.strip.list.viewport(), Qt.MouseButton.LeftButton, pos=window.strip.item_rect_center(3)),
        "the picked candidate",
    )
    return save(grab(window), out)


def text_scene(app, window, out: Path) -> int:
    start_demo(app, window, DEMO_SHORT_BACK)
    window.modes.tabs.setCurrentIndex(1)
    window.modes.target_edit.clear()
    QTest.keyClicks(window.modes.target_edit, "a chair with a tall back")
    wait_final(app, window, lambda: window.modes.text_button.click(), "the text direction")
    return save(grab(window), out)


def sketch_scene(app, window, out: Path) -> int:
    from core.shapes import toggle
    from core.sketch import render_sketch

    start_demo(app, window, DEMO_WITHOUT_ARMRESTS)
    window.modes.live_box.setChecked(False)
    window.modes.tabs.setCurrentIndex(2)
    shape = window.browser.shapes()[DEMO_WITHOUT_ARMRESTS]
    window.canvas.set_edited(render_sketch(toggle(shape, "armrests"), category="chair"))  # the arms drawn in
    window.overlay_action.trigger()  # the rendered sketch in blue under the edit: the arms stand out in black
    shown = Waiter(window.candidatesShown)
    window.strip.set_count(8)
    window.modes.auto_button.click()
    shown.wait(app, 0, what="auto alpha")
    settle(app, window, 1.0)
    return save(grab(window), out)


def welcome_scene(app, window, out: Path) -> int:
    browser = window.browser
    wait_until(app, lambda: browser.thumbnail_count() >= browser.list.count(), what="the demo thumbnails")
    settle(app, window, 0.5)
    return save(grab(window), out)


def compare_scene(app, window, out: Path) -> int:
    start_demo(app, window, DEMO_WITHOUT_ARMRESTS)
    window.modes.tabs.setCurrentIndex(0)
    if not window.difference_action.isChecked():
        window.difference_action.trigger()
    wait_final(app, window, lambda: window.modes.checkbox("armrests").click(), "the armrests direction")
    wait_until(app, lambda: window.viewport.changed("result") is not None, what="the difference colours")
    settle(app, window, 0.5)
    return save(grab(window), out)


def restored_scene(app, window, out: Path, folder: Path) -> int:
    """Explore, close (the autosave is written on close), launch again on the same data, restore."""
    start_demo(app, window, DEMO_SHORT_BACK)
    window.modes.tabs.setCurrentIndex(1)
    window.modes.target_edit.clear()
    QTest.keyClicks(window.modes.target_edit, "a chair with a tall back")
    wait_final(app, window, lambda: window.modes.text_button.click(), "the text direction")
    window.close()
    again = open_window(app, folder)
    try:
        wait_final(app, again, again.restore_last_action.trigger, "the restored session")
        return save(grab(again), out)
    finally:
        again.close()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=REPO / "docs")
    parser.add_argument("--only", choices=("welcome", "attribute", "text", "sketch", "compare", "restored"), nargs="*")
    args = parser.parse_args()
    if not (REPO / "resources" / "bundles" / "chair" / "manifest.json").is_file():
        print("app_screenshots: resources/bundles/chair is not built", file=sys.stderr)
        return 2
    app = QApplication.instance() or QApplication(sys.argv[:1])
    scenes = {
        "welcome": welcome_scene,
        "attribute": attribute_scene,
        "text": text_scene,
        "sketch": sketch_scene,
        "compare": compare_scene,
    }
    names = args.only or [*scenes, "restored"]
    with tempfile.TemporaryDirectory() as tmp:
        window = open_window(app, Path(tmp))
        try:
            for name in names:
                path = args.out / f"app_{name}.png"
                # "restored" last: it closes the window
                size = restored_scene(app, window, path, Path(tmp)) if name == "restored" else scenes[name](app, window, path)
                print(f"{path.relative_to(REPO) if path.is_relative_to(REPO) else path}: {size / 1000:.0f} KB")
        finally:
            window.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
