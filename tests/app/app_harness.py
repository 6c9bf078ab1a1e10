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
from PySide6.QtCore import QPoint, QPointF, QSettings, Qt, QTimer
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
            self.calls.append((name, threading.current_thread().name))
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
SIGNAL_TIMEOUT_MS = 10_000


@pytest.fixture
def make_window(qtbot, tmp_path):
    """``make_window(factory=None, data_dir=None, settings_file=None)`` -> a shown MainWindow."""
    windows: list[MainWindow] = []

    def make(factory=None, data_dir=None, settings_file=None, config: AppConfig = TEST_CONFIG) -> MainWindow:
        factory = factory or fake_factory()
        settings = QSettings(str(settings_file or tmp_path / "settings.ini"), QSettings.Format.IniFormat)
        window = MainWindow(factory, settings=settings, data_dir=data_dir or tmp_path / "data", config=config)
        window.factory = factory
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


def settle(qtbot, window: MainWindow, ms: int = SIGNAL_TIMEOUT_MS) -> None:
    """Wait until the worker queue is empty and its results are delivered."""
    qtbot.waitUntil(lambda: not window.queue.is_busy() and not window.io.is_busy(), timeout=ms)
    qtbot.wait(30)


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


class StallMeter:
    """The GUI thread's longest stall: the largest gap between ticks of a 10 ms QTimer."""

    def __init__(self, interval_ms: int = 10) -> None:
        self.interval_ms = interval_ms
        self.gaps: list[float] = []
        self.ends: list[float] = []  # perf_counter() at the end of each gap
        self._last = None
        self._timer = QTimer()
        self._timer.setTimerType(Qt.TimerType.PreciseTimer)
        self._timer.setInterval(interval_ms)
        self._timer.timeout.connect(self._tick)

    def _tick(self) -> None:
        now = time.perf_counter()
        if self._last is not None:
            self.gaps.append((now - self._last) * 1000.0)
            self.ends.append(now)
        self._last = now

    def __enter__(self) -> StallMeter:
        self._last = time.perf_counter()
        self._timer.start()
        return self

    def __exit__(self, *exc) -> None:
        self._timer.stop()

    @property
    def longest_ms(self) -> float:
        return max(self.gaps) if self.gaps else float("inf")

    def longest_since(self, t: float) -> float:
        """The longest gap that ended after ``t`` (a ``time.perf_counter()``)."""
        gaps = [g for g, end in zip(self.gaps, self.ends) if end > t]
        return max(gaps) if gaps else float("inf")
