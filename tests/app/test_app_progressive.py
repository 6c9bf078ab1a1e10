"""What keeps start-up and dragging fast: demo shapes are listed before their thumbnails
are drawn, the thumbnails arrive in groups (and wait while a start runs and its result is
shown), a drag asks for previews and its release for the final shape, closed meshes are
drawn with their back faces culled (and look the same)."""

from __future__ import annotations

import dataclasses
import threading
import time

import numpy as np
from app_harness import (  # noqa: F401  (make_window is a fixture)
    SIGNAL_TIMEOUT_MS,
    TEST_CONFIG,
    drag_slider,
    make_window,
    needs_display,
    settle,
    start_demo,
    wait_demos,
)
from fake_engine import fake_factory
from PySide6.QtCore import Qt

from app import jobs

pytestmark = needs_display

CONFIG = dataclasses.replace(TEST_CONFIG, demo_count=6)


def _slow_thumbnails(monkeypatch, seconds: float, events: list[str] | None = None):
    """Make every thumbnail take ``seconds``, and record the thread each was drawn on (and,
    into ``events``, that one was drawn: the order of what happened, not a clock)."""
    drawn: list[str] = []
    real = jobs.sketch_thumbnail

    def slow(shape, size):
        time.sleep(seconds)
        drawn.append(threading.current_thread().name)
        if events is not None:
            events.append("thumbnail")
        return real(shape, size)

    monkeypatch.setattr(jobs, "sketch_thumbnail", slow)
    return drawn


def _is_placeholder(item, side: int) -> bool:
    image = item.icon().pixmap(side, side).toImage()
    colours = {image.pixel(x, y) for x in range(0, image.width(), 4) for y in range(0, image.height(), 4)}
    return len(colours) == 1


def test_demo_shapes_are_listed_at_once_and_their_thumbnails_follow(qtbot, make_window, monkeypatch):
    drawn = _slow_thumbnails(monkeypatch, 0.15)
    w = make_window(config=CONFIG)
    wait_demos(qtbot, w)
    side = CONFIG.browser.thumb_size
    n = w.browser.list.count()
    assert n == 6
    assert w.browser.thumbnail_count() < n  # listed before every picture is drawn
    assert _is_placeholder(w.browser.list.item(n - 1), side)
    with qtbot.waitSignal(w.thumbnailsShown, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        pass
    assert blocker.args == ["chair"]
    assert w.browser.thumbnail_count() == n
    assert not any(_is_placeholder(w.browser.list.item(i), side) for i in range(n))
    assert len(drawn) == n
    assert threading.main_thread().name not in drawn  # drawn on the worker


def test_a_demo_can_be_explored_before_its_thumbnail_is_drawn(qtbot, make_window, monkeypatch):
    _slow_thumbnails(monkeypatch, 0.3)
    w = make_window(config=CONFIG)
    wait_demos(qtbot, w)
    assert w.browser.thumbnail_count() < w.browser.list.count()
    with qtbot.waitSignal(w.startFinished, timeout=SIGNAL_TIMEOUT_MS):
        qtbot.mouseClick(w.browser.list.viewport(), Qt.MouseButton.LeftButton, pos=w.browser.item_rect_center(5))
    qtbot.waitSignal(w.thumbnailsShown, timeout=SIGNAL_TIMEOUT_MS).wait()
    assert w.browser.thumbnail_count() == w.browser.list.count()


def test_thumbnails_wait_until_a_started_shape_is_shown(qtbot, make_window, monkeypatch):
    events: list[str] = []  # in the order they happened, from the worker and the GUI thread
    drawn = _slow_thumbnails(monkeypatch, 0.03, events)
    config = dataclasses.replace(TEST_CONFIG, demo_count=12)
    w = make_window(factory=fake_factory(start_delay=0.5), config=config)
    wait_demos(qtbot, w)
    first = config.browser.thumbs_per_job
    assert w.browser.thumbnail_count() == first == len(drawn)  # the first group comes with the list
    events.append("start asked")
    w.queue.finished.connect(lambda ch, _t, _r: events.append("start arrived") if ch == "start" else None)
    w.startFinished.connect(lambda _s: events.append("start shown"))
    w.explore_shape(w.browser.shapes()[0])  # before the next group is asked for
    qtbot.waitSignal(w.startFinished, timeout=SIGNAL_TIMEOUT_MS).wait()
    assert w.browser.thumbnail_count() == first
    qtbot.waitSignal(w.thumbnailsShown, timeout=SIGNAL_TIMEOUT_MS).wait()
    # none was drawn while the start ran nor while its result was being put on screen
    after_ask = events[events.index("start asked") :]
    assert after_ask[:3] == ["start asked", "start arrived", "start shown"], events
    assert set(after_ask[3:]) == {"thumbnail"}
    assert len(drawn) == w.browser.list.count() == 12
    assert threading.main_thread().name not in drawn


class _ListingFactory:
    """A fake engine factory that, like the real one (app.engine.EngineFactory), lists demos
    without loading the engine; loading it waits on ``gate``."""

    def __init__(self) -> None:
        self.inner = fake_factory()
        self.made = self.inner.made
        self.gate = threading.Event()
        self.loads: list[str] = []

    def __call__(self, category: str):
        if not self.gate.wait(30):
            raise AssertionError("the test never let the engine load")
        self.loads.append(category)
        return self.inner(category)

    def demo_shapes(self, category: str, n: int):
        from core.shapes import generate

        return [generate(category, seed) for seed in range(n)]


def test_demos_are_listed_while_the_engine_loads_behind_them(qtbot, make_window):
    factory = _ListingFactory()
    w = make_window(factory=factory, config=CONFIG)
    wait_demos(qtbot, w)  # listed while the engine is held
    assert w.browser.list.count() == CONFIG.demo_count
    # every thumbnail drawn on its own worker while the engine's load still waits
    qtbot.waitUntil(lambda: w.browser.thumbnail_count() == CONFIG.demo_count, timeout=SIGNAL_TIMEOUT_MS)
    assert factory.loads == [] and w.statusBar().currentMessage() == "Loading the chair model…"
    with qtbot.waitSignal(w.controller.engineLoaded, timeout=SIGNAL_TIMEOUT_MS) as loaded:
        factory.gate.set()
    assert loaded.args == ["chair"] and factory.loads == ["chair"]
    assert w.statusBar().currentMessage() == ""
    started = start_demo(qtbot, w, 1)  # the engine loaded once: the start uses it
    assert started.obj == w.browser.shapes()[1] and factory.loads == ["chair"]


def _click_demo(qtbot, w, index: int) -> None:
    qtbot.mouseClick(w.browser.list.viewport(), Qt.MouseButton.LeftButton, pos=w.browser.item_rect_center(index))


def test_the_first_demo_is_on_screen_while_the_engine_loads(qtbot, make_window):
    from core.shapes.mesh import shape_mesh
    from core.sketch import render_sketch

    factory = _ListingFactory()
    w = make_window(factory=factory, config=CONFIG)
    wait_demos(qtbot, w)
    previews: list = []
    w.controller.inputPreviewed.connect(previews.append)
    shape = w.browser.shapes()[0]
    with qtbot.waitSignal(w.controller.inputPreviewed, timeout=SIGNAL_TIMEOUT_MS):
        _click_demo(qtbot, w, 0)
    qtbot.waitUntil(lambda: w.viewport.mesh("input") is previews[0], timeout=SIGNAL_TIMEOUT_MS)
    assert factory.loads == []  # the engine is still held: no start yet
    assert w.state.started is None and not w.modes.isEnabled()
    # the input's own mesh and sketch, as a start draws them
    assert np.array_equal(w.canvas.sketch(), render_sketch(shape, size=256, category="chair"))
    assert len(w.viewport.mesh("input").faces) == len(shape_mesh(shape, 128).faces)
    assert w.sketch_side.currentIndex() == 1  # the welcome gave way
    with qtbot.waitSignal(w.startFinished, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        factory.gate.set()
    started = blocker.args[0]
    assert w.viewport.mesh("input") is started.start.input_mesh  # the start's own, once it lands
    assert np.array_equal(w.canvas.sketch(), started.start.sketch)
    start_demo(qtbot, w, 1)  # the engine loaded, a shape explored: nothing is drawn ahead
    assert len(previews) == 1


def test_a_cancelled_first_start_takes_its_preview_away(qtbot, make_window):
    factory = _ListingFactory()
    w = make_window(factory=factory, config=CONFIG)
    wait_demos(qtbot, w)
    with qtbot.waitSignal(w.controller.inputPreviewed, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        _click_demo(qtbot, w, 2)
    qtbot.waitUntil(lambda: w.viewport.mesh("input") is blocker.args[0], timeout=SIGNAL_TIMEOUT_MS)
    w.cancel_button.click()
    with qtbot.waitSignal(w.startFailed, timeout=SIGNAL_TIMEOUT_MS):
        factory.gate.set()  # the start finds itself cancelled once the engine has loaded
    assert w.sketch_side.currentIndex() == 0  # the welcome again
    assert w.viewport.mesh("input") is None and w.viewport.mesh("result") is None
    assert w.state.started is None and w.browser.isEnabled()


def test_switching_category_drops_the_old_categorys_thumbnails(qtbot, make_window, monkeypatch):
    _slow_thumbnails(monkeypatch, 0.1)
    w = make_window(config=CONFIG)
    wait_demos(qtbot, w)
    with qtbot.waitSignal(w.thumbnailsShown, timeout=SIGNAL_TIMEOUT_MS, check_params_cb=lambda c: c == "table") as blocker:
        w.browser.set_category("table", notify=True)
    assert blocker.args == ["table"]
    assert all(s.category == "table" for s in w.browser.shapes())
    assert w.browser.thumbnail_count() == w.browser.list.count() == 6


def test_a_drag_shows_previews_and_its_release_the_final_shape(qtbot, make_window):
    w = make_window()
    start_demo(qtbot, w)
    with qtbot.waitSignal(w.directionShown, timeout=SIGNAL_TIMEOUT_MS):
        w.modes.checkbox(w.modes.attribute_names()[0]).click()
    settle(qtbot, w)
    shown: list[tuple[str, float]] = []
    w.meshShown.connect(lambda res, a: shown.append((res, a)))
    drag_slider(qtbot, w.slider, np.linspace(0.3, 0.8, 6), pause_ms=40)
    settle(qtbot, w)
    assert shown, "nothing was shown"
    assert shown[-1][0] == "final" and abs(shown[-1][1] - w.slider.alpha()) < 1e-9
    assert {res for res, _a in shown[:-1]} == {"preview"} and len(shown) >= 3
    assert sum(1 for res, _a in shown if res == "final") == 1


def test_closed_meshes_are_culled_and_look_the_same(qtbot, make_window):
    from core.shapes import generate
    from core.shapes.mesh import shape_mesh

    w = make_window()
    vp = w.viewport
    closed = shape_mesh(generate("chair", 7), 64)  # marching cubes: closed, wound outward
    vp.show_mesh("input", closed)  # the input slot: a file's mesh may be open or wound either way
    vp.show_mesh("result", closed.copy(), outline=False)
    vp.reset_camera()
    surfaces = {name: vp._slots[name].surface.GetProperty() for name in ("input", "result")}
    assert not surfaces["input"].GetBackfaceCulling() and surfaces["result"].GetBackfaceCulling()
    culled_result = vp.screenshot()
    vp.show_mesh("input", closed, closed=True)
    assert surfaces["input"].GetBackfaceCulling()
    both_culled = vp.screenshot()
    for p in surfaces.values():
        p.BackfaceCullingOff()
    plain = vp.screenshot()
    for picture in (culled_result, both_culled):
        changed = (np.abs(picture.astype(int) - plain.astype(int)).sum(-1) > 0).mean()
        assert changed < 1e-3, changed
    assert (plain != plain[0, 0]).any(axis=-1).mean() > 0.02  # the shapes are on the picture


def test_opening_text_mode_loads_the_text_encoder_on_the_worker(qtbot, make_window):
    loads: list[str] = []

    class Tower:
        def load(self):
            loads.append(threading.current_thread().name)

    inner = fake_factory()

    def factory(category):
        ex = inner(category)
        ex.vl = type("VL", (), {"text_tower": Tower()})()  # as the embedded backend carries its text tower
        return ex

    factory.made = inner.made
    w = make_window(factory=factory)
    start_demo(qtbot, w)
    w.modes.set_mode("attribute", notify=True)
    settle(qtbot, w)
    assert loads == []  # nothing before text mode is opened
    w.modes.set_mode("text", notify=True)
    settle(qtbot, w)
    assert len(loads) == 1 and loads[0] != threading.main_thread().name


def test_a_start_is_shown_before_its_fit_and_the_confidence_follows_the_fit(qtbot, make_window):
    gate = threading.Event()
    w = make_window(factory=fake_factory(fit_gate=gate), config=CONFIG)
    fitted: list = []
    w.controller.startFitted.connect(fitted.append)
    started = start_demo(qtbot, w, 0)
    # on screen, explorable, before the fit: its figures say nothing of the fit yet
    assert fitted == [] and "start_iou" not in started.start.fit and w.state.started is started
    # its figure would read the fit: none yet, and the label says what is happening
    assert w.confidence_label.conf is None and w.confidence_label.plain_text() == "Confidence: fitting your shape…"
    assert w.modes.isEnabled()  # the user may pick a direction meanwhile: it is found after the fit
    gate.set()
    qtbot.waitUntil(lambda: bool(fitted), timeout=SIGNAL_TIMEOUT_MS)
    done = fitted[0]
    assert w.state.started is done and done.obj is started.obj and done.start.fit["start_iou"] == 0.9
    assert w.confidence_label.conf is done.start.confidence and done.start.confidence.start_iou == 0.9
    ex = w.factory.made["chair"]
    assert ex.count("finish_start") == 1 and ex.count("start") == 1


def test_a_fit_left_behind_by_another_input_is_never_shown(qtbot, make_window):
    gate = threading.Event()
    w = make_window(factory=fake_factory(fit_gate=gate), config=CONFIG)
    fitted: list = []
    w.controller.startFitted.connect(fitted.append)
    first = start_demo(qtbot, w, 0)  # its fit now holds the engine's worker
    with qtbot.waitSignal(w.startFinished, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        w.explore_shape(w.browser.shapes()[1])  # asked while the first one's fit runs
        gate.set()
    second = blocker.args[0]
    qtbot.waitUntil(lambda: bool(fitted), timeout=SIGNAL_TIMEOUT_MS)
    settle(qtbot, w)
    assert first.obj is not second.obj
    assert [f.obj for f in fitted] == [second.obj] and w.state.started.obj is second.obj
    assert w.state.started.start.fit["start_iou"] == 0.9
