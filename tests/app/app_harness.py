"""Shared fixtures and gestures of the app tests: a window on the fake engine, clicks, strokes, drags.

Import the fixture into a test module (``from app_harness import make_window``); every
window made is closed in teardown, which closes its pyvistaqt plotter.

``make_window(factory=...)`` takes any ``category -> explorer`` factory whose explorers
record their calls (``calls``, ``threads()``, ``count()``) and that lists them in
``factory.made``: :func:`fake_factory` for the test double, :func:`recording_factory`
around the real engine (``core.explore.load_explorer``).
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Iterable

import numpy as np
import pytest
from fake_engine import fake_factory
from PySide6.QtCore import QPoint, QPointF, QSettings, Qt
from PySide6.QtWidgets import QStyle, QStyleOptionSlider

from app.browser import BrowserConfig
from app.candidates import StripConfig
from app.main_window import AppConfig, MainWindow


class RecordingExplorer:
    """A real Explorer seen through a recorder: every method call is delegated, with its
    name and calling thread recorded (as FakeExplorer records them), and a second caller
    while one is inside fails the test (the engine takes one caller at a time)."""

    def __init__(self, inner) -> None:
        self._inner = inner
        self._inside = threading.Lock()
        self.calls: list[tuple[str, str]] = []

    def __getattr__(self, name: str):
        attr = getattr(self._inner, name)
        if name.startswith("_") or not callable(attr):
            return attr

        def call(*args, **kwargs):
            if not self._inside.acquire(blocking=False):
                raise AssertionError(f"two callers inside the explorer at once ({name})")
            # the contract's direction(spec, start) is recorded by mode, as FakeExplorer records it
            recorded = f"{args[0].mode}_direction" if name == "direction" and args else name
            self.calls.append((recorded, threading.current_thread().name))
            try:
                return attr(*args, **kwargs)
            finally:
                self._inside.release()

        return call

    def threads(self) -> set[str]:
        return {t for _n, t in self.calls}

    def count(self, method: str) -> int:
        return sum(1 for n, _t in self.calls if n == method)


def recording_factory(load, loaded: dict | None = None):
    """``category -> RecordingExplorer`` around ``load(category)`` (e.g. ``core.explore.load_explorer``).

    ``loaded`` (category -> Explorer) shares engines already loaded between windows, so a
    test module pays a bundle's load once; each window still gets its own recorder.
    """
    loaded = {} if loaded is None else loaded
    made: dict[str, RecordingExplorer] = {}

    def factory(category: str) -> RecordingExplorer:
        if category not in loaded:
            loaded[category] = load(category)
        made[category] = RecordingExplorer(loaded[category])
        return made[category]

    factory.made = made  # type: ignore[attr-defined]
    return factory


needs_display = pytest.mark.skipif(not os.environ.get("DISPLAY"), reason="the 3D viewport needs an X server (Xvfb)")

TEST_CONFIG = AppConfig(
    demo_count=4,
    autosave_ms=60_000,  # tests call autosave_now() themselves
    window_size=(1100, 720),
    browser=BrowserConfig(thumb_size=48),
    strip=StripConfig(thumb_size=48, default_count=4),
)
# how long a wait for a signal may take before the test fails: generous, since a test never times
# anything and the suite must pass while other jobs load the machine (a CI run beside four app
# benchmarks once took over 10 s for a fake engine's first start: its worker imports VTK then)
SIGNAL_TIMEOUT_MS = 30_000


@pytest.fixture
def make_window(qtbot, tmp_path):
    """``make_window(factory=None, data_dir=None, settings_file=None)`` -> a shown MainWindow."""
    windows: list[MainWindow] = []

    def make(factory=None, data_dir=None, settings_file=None, config: AppConfig = TEST_CONFIG) -> MainWindow:
        factory = factory or fake_factory()
        settings = QSettings(str(settings_file or tmp_path / "settings.ini"), QSettings.Format.IniFormat)
        window = MainWindow(factory, settings=settings, data_dir=data_dir or tmp_path / "data", config=config)
        window.factory = factory
        window.confirm = lambda _title, _question: True  # no modal question in a test, unless it asks for one
        windows.append(window)
        qtbot.addWidget(window)
        window.show()
        qtbot.waitExposed(window)
        return window

    yield make
    for window in windows:
        window.close()
        assert window.viewport.closed
        # the rule the whole app rests on: the GUI thread never called the engine
        for ex in getattr(window.factory, "made", {}).values():
            assert threading.main_thread().name not in ex.threads(), f"the GUI thread called {ex.calls}"


def explorer(window: MainWindow, category: str = "chair"):
    return window.factory.made[category]


def wait_demos(qtbot, window: MainWindow) -> None:
    qtbot.waitUntil(lambda: window.browser.list.count() > 0, timeout=SIGNAL_TIMEOUT_MS)


def start_demo(qtbot, window: MainWindow, index: int = 0):
    """Click demo shape ``index`` in the browser and wait until its start has finished."""
    wait_demos(qtbot, window)
    with qtbot.waitSignal(window.startFinished, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        qtbot.mouseClick(window.browser.list.viewport(), Qt.MouseButton.LeftButton, pos=window.browser.item_rect_center(index))
    return blocker.args[0]


def wait_fitted(qtbot, window: MainWindow, ms: int = SIGNAL_TIMEOUT_MS) -> None:
    """Wait until the explored start's fit (run after the start is shown) has come back."""
    qtbot.waitUntil(lambda: window.state.started is not None and window.controller.fitted(window.state.started), timeout=ms)


def settle(qtbot, window: MainWindow, ms: int = SIGNAL_TIMEOUT_MS) -> None:
    """Wait until the worker queues are empty, their results delivered, and still empty after
    that (a delivered result may ask for the next job: the grids decoded ahead go on in a chain)."""
    queues = (window.queue, window.io, window.controller.frames)

    def idle() -> bool:
        return not any(q.is_busy() for q in queues)

    deadline = time.monotonic() + ms / 1000.0
    while True:
        qtbot.waitUntil(idle, timeout=max(1, int((deadline - time.monotonic()) * 1000)))
        qtbot.wait(30)  # the results' signals delivered, and what they ask for submitted
        if idle():
            return
        if time.monotonic() > deadline:
            raise TimeoutError(f"the window's queues did not settle in {ms} ms")


def draw_stroke(qtbot, canvas, points: Iterable[tuple[float, float]], button=Qt.MouseButton.LeftButton) -> None:
    """Press, move and release the mouse through ``points`` given in sketch pixels."""
    pts = [canvas.to_widget(QPointF(x, y)).toPoint() for x, y in points]
    qtbot.mousePress(canvas, button, pos=pts[0])
    for p in pts[1:]:
        qtbot.mouseMove(canvas, p)
    qtbot.mouseRelease(canvas, button, pos=pts[-1])


def slider_handle(slider) -> QPoint:
    opt = QStyleOptionSlider()
    slider.initStyleOption(opt)
    rect = slider.style().subControlRect(QStyle.ComplexControl.CC_Slider, opt, QStyle.SubControl.SC_SliderHandle, slider)
    return rect.center()


def drag_slider(qtbot, alpha_slider, fractions: Iterable[float], pause_ms: int = 15) -> None:
    """Drag the alpha slider's handle with the mouse through ``fractions`` of the groove's width."""
    slider = alpha_slider.slider
    fractions = list(fractions)
    start = slider_handle(slider)
    qtbot.mousePress(slider, Qt.MouseButton.LeftButton, pos=start)
    assert slider.isSliderDown(), "the press did not grab the handle"
    y = start.y()
    for f in fractions:
        qtbot.mouseMove(slider, QPoint(int(f * slider.width()), y))
        qtbot.wait(pause_ms)
    qtbot.mouseRelease(slider, Qt.MouseButton.LeftButton, pos=QPoint(int(fractions[-1] * slider.width()), y))


def not_blank(image: np.ndarray, min_colours: int = 10) -> bool:
    """A picture that is not one flat colour (something is drawn)."""
    return np.unique(image.reshape(-1, image.shape[-1]), axis=0).shape[0] >= min_colours


class StartSteps:
    """Records how the window puts a finished start on screen (app.start_display.StartDisplay):
    each step of its staged display, the new meshes and renders each step makes, and whether
    a step ran from inside another call of the display (it must not: after the first, each
    runs from the event loop, in a turn of its own). No clock: the order of events only."""

    STEPS = ("_panels", "_input", "_result", "_finish")

    def __init__(self, window: MainWindow) -> None:
        self.log: list[tuple[str, str]] = []  # ("step", name) | ("mesh", slot) | ("render", "") | ("shown", "")
        self.nested = 0  # display calls made while another was running
        self._depth = 0
        display, viewport = window.start_display, window.viewport
        for name in self.STEPS:
            setattr(display, name, self._wrap(getattr(display, name), ("step", name)))
        run = display._run
        display._run = lambda *args, **kwargs: self._call(run, args, kwargs)  # the steps' chain looks it up each time
        # connected after the window's own slot: runs as soon as that slot (the first step) returns
        window.controller.started.connect(lambda _started: self.log.append(("shown", "")))
        show_mesh, render_now = viewport.show_mesh, viewport.render_now

        def mesh(slot, mesh, *args, **kwargs):
            if mesh is not None and len(mesh.faces):
                self.log.append(("mesh", slot))
            return show_mesh(slot, mesh, *args, **kwargs)

        def render():
            self.log.append(("render", ""))
            return render_now()

        viewport.show_mesh, viewport.render_now = mesh, render

    def _call(self, fn, args, kwargs):
        if self._depth:
            self.nested += 1
        self._depth += 1
        try:
            return fn(*args, **kwargs)
        finally:
            self._depth -= 1

    def _wrap(self, fn, entry):
        def step(*args, **kwargs):
            self.log.append(entry)
            return fn(*args, **kwargs)

        return step

    def steps(self) -> list[str]:
        return [name for kind, name in self.log if kind == "step"]

    def per_step(self) -> list[tuple[str, int, int]]:
        """(step, new meshes shown, renders) for each step run, in order."""
        out: list[tuple[str, int, int]] = []
        for kind, name in self.log:
            if kind == "step":
                out.append((name, 0, 0))
            elif out and kind in ("mesh", "render"):
                step, meshes, renders = out[-1]
                out[-1] = (step, meshes + (kind == "mesh"), renders + (kind == "render"))
        return out

    def check_staged(self, starts: int = 1) -> None:
        """Every one of ``starts`` starts was shown in the four steps, at most one new mesh and one
        render each, the first inside the result's slot and every later one from the event loop."""
        assert self.nested == 0, f"a step ran inside another call of the display: {self.log}"
        assert self.steps() == list(self.STEPS) * starts, self.log
        for step, meshes, renders in self.per_step():
            assert meshes <= 1 and renders <= 1, f"{step} drew {meshes} new meshes and rendered {renders} times: {self.log}"
        # the slot that receives the result runs the first step only; the others come later
        firsts = [i for i, entry in enumerate(self.log) if entry == ("step", "_panels")]
        for i in firsts:
            following = [kind for kind, _n in self.log[i + 1 :] if kind in ("shown", "step")]
            assert following[:1] == ["shown"], f"a later step ran within the result's own slot: {self.log}"
