"""The GUI never waits on the engine: every engine call runs on the worker, requests
coalesce (one waiting per channel), results of an exploration the user has left are
dropped and the view settles on the last request, a start is shown in steps, starts cancel.

Nothing here reads a clock: a fake engine held on a gate keeps the worker busy exactly as
long as a test needs, and the checks are counts and orders. (How long the GUI thread's turns
take is measured by scripts/bench/bench_app.py.)"""

from __future__ import annotations

import threading

from app_harness import (  # noqa: F401
    SIGNAL_TIMEOUT_MS,
    StartSteps,
    explorer,
    make_window,
    needs_display,
    settle,
    slider_handle,
    start_demo,
    wait_demos,
)
from fake_engine import fake_factory
from PySide6.QtCore import QPoint, Qt

from app.workers import EngineQueue
from core.errors import ClipXploreError


def test_the_queue_runs_only_the_latest_waiting_request_per_channel(qtbot):
    queue = EngineQueue()
    gate, running = threading.Event(), threading.Event()
    ran: list[int] = []
    done: list[int] = []
    queue.finished.connect(lambda _c, _t, r: done.append(r))
    queue.submit("mesh", lambda: (running.set(), gate.wait(60), ran.append(0), 0)[-1])  # occupies the worker
    assert running.wait(30)
    tickets = [queue.submit("mesh", lambda i=i: (ran.append(i), i)[-1]) for i in range(1, 6)]
    assert tickets == sorted(tickets)
    gate.set()
    qtbot.waitUntil(lambda: len(done) == 2, timeout=SIGNAL_TIMEOUT_MS)
    assert ran == [0, 5]  # 1..4 were replaced before the worker got to them
    queue.shutdown()


def test_a_failing_job_reports_its_exception_not_a_crash(qtbot):
    queue = EngineQueue()
    with qtbot.waitSignal(queue.failed, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        queue.submit("x", lambda: 1 / 0)
    failure = blocker.args[2]
    assert isinstance(failure.error, ZeroDivisionError) and "Traceback" in failure.details
    queue.shutdown()


def test_the_queue_holds_one_waiting_request_per_channel_however_many_come(qtbot):
    queue = EngineQueue()
    gate, running = threading.Event(), threading.Event()
    dropped: list[int] = []
    queue.dropped.connect(lambda _c, t: dropped.append(t))
    queue.submit("busy", lambda: (running.set(), gate.wait(60))[-1])
    assert running.wait(30)
    for k in range(100):
        queue.submit(("mesh", "direction", "candidates")[k % 3], lambda k=k: k)
        assert queue.waiting() <= 3
    assert queue.waiting() == 3 and len(dropped) == 97
    gate.set()
    assert queue.wait(SIGNAL_TIMEOUT_MS)
    assert queue.waiting() == 0
    queue.shutdown()


def _gated_window(qtbot, make_window):
    """A window on a fake engine whose mesh_at waits for the returned gate (open until cleared),
    no decode ahead (every preview is a mesh_at), a demo started and its first attribute ticked."""
    gate = threading.Event()
    gate.set()
    w = make_window(factory=fake_factory(mesh_gate=gate))
    w.controller.scrub.spacing = None  # every preview an exact decode: these tests hold the engine's
    start_demo(qtbot, w)
    with qtbot.waitSignal(w.directionShown, timeout=SIGNAL_TIMEOUT_MS):
        w.modes.checkbox(w.modes.attribute_names()[0]).click()
    settle(qtbot, w)
    return w, gate, explorer(w)


@needs_display
def test_a_drag_against_a_busy_engine_is_coalesced_and_shows_the_last_request(qtbot, make_window):
    # the engine stays busy with the drag's first preview for the whole drag (its mesh_at waits
    # on a gate): every later move replaces the one waiting, so exactly two meshes are computed,
    # that first preview and the release's final shape, whatever the machine's speed
    w, gate, ex = _gated_window(qtbot, make_window)
    before = ex.count("mesh_at")
    shown: list[tuple[str, float]] = []
    w.meshShown.connect(lambda res, a: shown.append((res, a)))
    dropped: list[int] = []
    w.queue.dropped.connect(lambda _c, t: dropped.append(t))
    gate.clear()
    slider = w.slider.slider
    positions = [0.1 + 0.8 * k / 39 for k in range(40)]
    qtbot.mousePress(slider, Qt.MouseButton.LeftButton, pos=slider_handle(slider))
    assert slider.isSliderDown()
    y = slider_handle(slider).y()
    qtbot.mouseMove(slider, QPoint(int(positions[0] * slider.width()), y))
    qtbot.waitUntil(lambda: ex.count("mesh_at") == before + 1, timeout=SIGNAL_TIMEOUT_MS)  # the worker is held
    first_alpha = w.slider.alpha()
    waiting, outstanding = [], []
    for f in positions[1:]:
        qtbot.mouseMove(slider, QPoint(int(f * slider.width()), y))
        qtbot.wait(2)
        waiting.append(w.queue.waiting())
        outstanding.append(w.controller.outstanding())
    qtbot.mouseRelease(slider, Qt.MouseButton.LeftButton, pos=QPoint(int(positions[-1] * slider.width()), y))
    released = w.slider.alpha()
    assert w.queue.pending("mesh") and w.queue.waiting() == 1
    # bounded: one waiting request (the latest) beside the running one, however many moves came
    assert max(waiting) == 1 and max(outstanding) == 2, (waiting, outstanding)
    assert len(dropped) >= 10, "the drag did not move the slider"  # previews replaced while the worker was held
    assert shown == []  # nothing shown while the worker is held
    gate.set()
    with qtbot.waitSignal(w.meshShown, timeout=SIGNAL_TIMEOUT_MS, check_params_cb=lambda res, _a: res == "final"):
        pass
    settle(qtbot, w)
    # coalesced: two engine calls for all those moves, the held preview and the final shape
    assert ex.count("mesh_at") - before == 2
    # shown in the order asked for, ending on the last request: the released alpha, final resolution
    assert shown == [("preview", first_alpha), ("final", released)]
    assert w.state.alpha == released == w.slider.alpha() and w.state.resolution == "final"
    assert w.viewport.mesh("result") is w.state.mesh
    assert len(w.state.mesh.faces) > len(w.state.started.start.input_mesh.faces)  # the final resolution
    # and every engine call ran on the worker, none on the GUI thread
    assert threading.main_thread() not in ex.call_threads


@needs_display
def test_a_result_from_before_a_pick_is_dropped(qtbot, make_window):
    # a mesh asked for at the slider's alpha is still computing when a candidate is picked: the
    # pick is a new version, so that late mesh is never shown; the candidate's final shape is
    w, gate, ex = _gated_window(qtbot, make_window)
    with qtbot.waitSignal(w.candidatesShown, timeout=SIGNAL_TIMEOUT_MS):
        w.request_candidates(4)
    settle(qtbot, w)
    before = ex.count("mesh_at")
    gate.clear()
    w.slider.set_alpha(w.slider.range()[0], notify=True)  # a final mesh at the low end, held on the worker
    qtbot.waitUntil(lambda: ex.count("mesh_at") == before + 1, timeout=SIGNAL_TIMEOUT_MS)
    version = w.state.version
    shown: list[tuple[str, float]] = []
    w.meshShown.connect(lambda res, a: shown.append((res, a)))
    w.pick_candidate(2)
    assert w.state.version == version + 1 and w.state.picked == 2
    picked_alpha = w.strip.alphas()[2]
    gate.set()
    with qtbot.waitSignal(w.meshShown, timeout=SIGNAL_TIMEOUT_MS, check_params_cb=lambda res, _a: res == "final"):
        pass
    settle(qtbot, w)
    # the candidate, then its final shape; never the mesh that was held
    assert [res for res, _a in shown] == ["preview", "final"]
    assert all(abs(a - picked_alpha) < 2e-3 for _res, a in shown)
    assert ex.count("mesh_at") - before == 2


@needs_display
def test_a_finished_start_is_shown_in_steps_of_one_mesh_each(qtbot, make_window):
    # showing a start: panels, the input, the reconstruction, then the controls, each step in an
    # event-loop turn of its own and drawing at most one new mesh (the order is checked, not a clock)
    w = make_window()
    wait_demos(qtbot, w)
    qtbot.waitUntil(lambda: w.viewport.warmed_up, timeout=SIGNAL_TIMEOUT_MS)
    steps = StartSteps(w)
    for index in (0, 1):  # the first start (nothing on stage yet), then one replacing it
        with qtbot.waitSignal(w.startFinished, timeout=SIGNAL_TIMEOUT_MS):
            qtbot.mouseClick(w.browser.list.viewport(), Qt.MouseButton.LeftButton, pos=w.browser.item_rect_center(index))
        settle(qtbot, w)
        assert w.viewport.mesh("input") is w.state.started.start.input_mesh
        assert w.viewport.mesh("result") is w.state.started.start.reconstruction
    steps.check_staged(starts=2)
    meshes = [(step, n) for step, n, _renders in steps.per_step()]
    assert meshes == [("_panels", 0), ("_input", 1), ("_result", 1), ("_finish", 0)] * 2


@needs_display
def test_a_new_input_stops_the_display_of_the_old_start(qtbot, make_window):
    w = make_window()
    wait_demos(qtbot, w)
    steps = StartSteps(w)
    first, second = w.browser.shapes()[0], w.browser.shapes()[1]
    # as soon as the first start's display has begun, the user picks another shape
    w.controller.started.connect(lambda started: w.explore_shape(second) if started.obj == first else None)
    with qtbot.waitSignal(w.startFinished, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        w.explore_shape(first)
    settle(qtbot, w)
    assert blocker.args[0].obj == second
    # the first start got its first step only, the second all four; the view shows the second
    assert steps.steps() == ["_panels", *StartSteps.STEPS]
    assert w.state.started.obj == second and w.viewport.mesh("result") is w.state.started.start.reconstruction


@needs_display
def test_a_start_can_be_cancelled(qtbot, make_window):
    w = make_window(factory=fake_factory(start_delay=3.0, iterations=2000))
    wait_demos(qtbot, w)
    qtbot.mouseClick(w.browser.list.viewport(), Qt.MouseButton.LeftButton, pos=w.browser.item_rect_center(0))
    qtbot.waitUntil(lambda: w.progress.isVisible() and w.progress.maximum() > 0, timeout=SIGNAL_TIMEOUT_MS)
    assert w.cancel_button.isVisible()
    with qtbot.waitSignal(w.startFailed, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        qtbot.mouseClick(w.cancel_button, Qt.MouseButton.LeftButton)
    assert blocker.args[0] is None  # cancelled, not failed
    assert not w.progress.isVisible() and w.state.started is None
    assert "Cancelled" in w.statusBar().currentMessage()
    assert w.reporter.dialog is None


@needs_display
def test_a_new_shape_cancels_the_running_start(qtbot, make_window):
    w = make_window(factory=fake_factory(start_delay=2.0, iterations=2000))
    wait_demos(qtbot, w)
    w.explore_shape(w.browser.shapes()[0])
    qtbot.waitUntil(lambda: w.progress.maximum() > 0, timeout=SIGNAL_TIMEOUT_MS)
    fast = w.browser.shapes()[1]
    explorer(w).start_delay = 0.0
    with qtbot.waitSignal(w.startFinished, timeout=SIGNAL_TIMEOUT_MS) as blocker:
        w.explore_shape(fast)
    assert blocker.args[0].obj == fast


@needs_display
def test_a_missing_model_bundle_is_explained_in_plain_words(qtbot, make_window):
    class BundleMissing(ClipXploreError):
        pass

    def factory(category):
        raise BundleMissing(f"no model bundle for {category} in resources/bundles/{category}: reinstall CLIPXPlore")

    w = make_window(factory=factory)
    qtbot.waitUntil(lambda: w.reporter.dialog is not None, timeout=SIGNAL_TIMEOUT_MS)
    box = w.reporter.dialog
    assert "no model bundle for chair" in box.text().lower()
    assert "Traceback" not in box.text() and "Traceback" in box.detailedText()
    assert "not available" in w.browser.status.text()
    box.close()


@needs_display
def test_the_long_lived_session_is_out_of_the_collectors_reach(qtbot, make_window):
    # a full garbage collection scanned the whole heap (torch, weights, the window): 100-180 ms
    # pauses mid-drag; once a start is shown that state is frozen, and closing gives it back
    import gc

    gc.unfreeze()
    w = make_window()
    wait_demos(qtbot, w)
    start_demo(qtbot, w, 0)
    frozen = gc.get_freeze_count()
    assert frozen > 1000, f"only {frozen} objects frozen after a start"
    gc.collect()
    unfrozen = len(gc.get_objects())  # what a full collection still scans
    assert unfrozen < frozen / 4, f"{unfrozen} objects left to scan beside {frozen} frozen"
    w.close()
    assert gc.get_freeze_count() == 0
