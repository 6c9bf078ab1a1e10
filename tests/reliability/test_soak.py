"""Long sessions: the engine through thousands of α changes, the window through a burst of
slider moves and strokes, on the shipped bundles.

Engine soak (``core.bench.soak.run_soak``, the same code scripts/bench/soak_engine.py
runs, there with 2,000 and 200): chair and table explorers, two demo shapes each, 1,200 α
changes through ``mesh_at`` and 120 mode switches (attribute, text and sketch directions in
turn, over the four starts). Each block's first α is decoded at the preview resolution (65³), the others
on a 33³ grid to keep the run short. No call fails, every decode cache stays within its
bound, and the process's memory after warm-up (200 changes) and at the end differ by
under 50 MB: anonymous resident memory after ``gc.collect()`` and ``malloc_trim(0)``
(core/bench/soak.py says why; total RSS and the untrimmed figures are printed beside
it). The memory curve is written as JSON under the test's tmp folder and printed.

Window soak (pytest-qt, the real window on the real chair engine): 300 rapid slider moves
(arrow keys, Page keys and direct values, a few ms apart) and 50 strokes on the canvas in
the sketch mode with live updates. Checked exactly, whatever the machine's speed: no engine
call ran on the GUI thread; the requests were coalesced (every mesh or direction request
either ran or was replaced by a newer one while it waited, and far fewer ran than were
asked for); the queue stayed bounded (at most one request waiting per channel, however many
came); and the view settles on the last request: the label shows the last α, the 3D view
holds the engine's final-resolution mesh of the last sketch's direction at that α, the undo
stack holds the 50 strokes, and no error was reported. (How long the GUI thread's turns take
is scripts/bench/bench_app.py's to measure.)

Both are marked ``soak``; the default run (``.ci/run`` -> scripts/test.sh -> pytest) runs them.
"""

from __future__ import annotations

import json
import sys
import threading
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "app"))  # the app tests' shared harness

from app_harness import (  # noqa: F401  (make_window is a fixture)
    draw_stroke,
    make_window,
    needs_display,
    recording_factory,
    settle,
    wait_demos,
)
from PySide6.QtCore import Qt

from core.bench.soak import run_soak

REPO = Path(__file__).resolve().parents[2]
BUNDLES = REPO / "resources" / "bundles"
ALPHA_CHANGES = 1200
MODE_SWITCHES = 120
WARMUP = 200
MAX_GROWTH_MB = 50.0
SLIDER_MOVES = 300
STROKES = 50
TIMEOUT_MS = 60_000
DEMO_WITHOUT_ARMRESTS = 2

pytestmark = [
    pytest.mark.soak,
    pytest.mark.skipif(
        not all((BUNDLES / c / "manifest.json").is_file() for c in ("chair", "table")),
        reason="the chair and table bundles (resources/bundles) are not built",
    ),
]


@pytest.fixture(scope="module")
def engines():
    """The real chair and table explorers, loaded once (torch on one thread: the GUI thread
    and the other tests share the machine's two cores)."""
    import torch

    from core.explore import load_explorer

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield {c: load_explorer(c) for c in ("chair", "table")}
    torch.set_num_threads(threads)


def _mb(value) -> str:
    return "n/a" if value is None else f"{value:+.1f} MB"


def test_engine_soak_memory_stays_flat(engines, tmp_path):
    t0 = time.perf_counter()
    record = run_soak(engines, ALPHA_CHANGES, MODE_SWITCHES, warmup=WARMUP, record_every=100, low_resolution=33, seed=0)
    elapsed = time.perf_counter() - t0
    out = tmp_path / "reliability_soak.json"
    out.write_text(json.dumps(record, indent=1))
    key = "anon_mb" if "anon_mb" in record["curve"][-1] else "rss_mb"
    curve = ", ".join(f"{p['step']}:{p[key]:.0f}/{p['rss_mb']:.0f}" for p in record["curve"])
    print(
        f"\nengine soak: {record['alpha_changes']} α changes, {record['mode_switches']} mode switches "
        f"{record['switches_by_mode']} over {record['switches_by_category']}, {elapsed:.0f} s "
        f"(set-up {record['setup_s']:.0f} s, soak {record['soak_s']:.0f} s)\n"
        f"{record['measure']}: {record['warmup_mb']:.1f} MB after warm-up, {record['end_mb']:.1f} MB at the end, "
        f"growth {record['growth_mb']:+.1f} MB; total RSS {record['rss_warmup_mb']:.1f} -> {record['rss_end_mb']:.1f} MB "
        f"({_mb(record['rss_growth_mb'])}, file-backed {_mb(record['file_growth_mb'])}); "
        f"C heap in use {_mb(record['heap_in_use_growth_mb'])}; "
        f"before malloc_trim {_mb(record['untrimmed_growth_mb'])}; Python objects {record['python_objects_growth']:+d}\n"
        f"curve (step:anonymous/total MB) {curve}\nwritten to {out}"
    )
    assert record["alpha_changes"] == ALPHA_CHANGES
    assert record["mode_switches"] == MODE_SWITCHES
    assert min(record["switches_by_mode"].values()) >= MODE_SWITCHES // 3
    assert set(record["switches_by_category"]) == {"chair", "table"}
    assert record["counts"]["preview"] == MODE_SWITCHES and record["counts"]["cache_hits"] == MODE_SWITCHES
    assert len(record["curve"]) == ALPHA_CHANGES // 100 + 1
    # the decode cache stays within its bound however many α were asked for
    for category, cache in record["decode_cache"].items():
        assert 0 < cache["entries"] <= cache["limit"], (category, cache)
    assert record["growth_mb"] < MAX_GROWTH_MB, f"memory grew {record['growth_mb']:.1f} MB after warm-up: {curve}"


def _slider_moves(rng: np.random.Generator, n: int):
    """``n`` user moves of the slider: arrow and page keys, Home/End, and direct values."""
    keys = [Qt.Key.Key_Right, Qt.Key.Key_Left, Qt.Key.Key_Up, Qt.Key.Key_Down, Qt.Key.Key_PageUp, Qt.Key.Key_PageDown]
    for k in range(n):
        if k % 3 == 2:
            yield ("value", float(rng.random()))  # a fraction of the groove
        elif k % 50 == 49:
            yield ("key", Qt.Key.Key_End if k % 100 == 49 else Qt.Key.Key_Home)
        else:
            yield ("key", keys[int(rng.integers(0, len(keys)))])


def _stroke_points(k: int, rng: np.random.Generator) -> list[tuple[float, float]]:
    """A short three-segment stroke in cell ``k`` of a 10 x 5 grid over the sketch."""
    x0, y0 = 16 + 22 * (k % 10), 30 + 42 * (k // 10)
    return [(x0 + float(dx), y0 + float(dy)) for dx, dy in zip((0, 8, 16, 10), rng.integers(0, 24, 4), strict=True)]


class _Traffic:
    """What the window asked of its engine queue, channel by channel: submitted, run, failed,
    replaced while waiting (coalesced); and, after every gesture, how many requests waited at once."""

    def __init__(self, w) -> None:
        self.submitted: Counter[str] = Counter()
        self.ran: Counter[str] = Counter()
        self.failed: Counter[str] = Counter()
        self.replaced: Counter[str] = Counter()
        self.waiting: list[int] = []
        self.outstanding: list[int] = []
        self._w = w
        queue, submit = w.queue, w.queue.submit

        def counted(channel, fn):
            self.submitted[channel] += 1
            return submit(channel, fn)

        queue.submit = counted  # the controller submits through the queue object
        queue.finished.connect(lambda channel, _t, _r: self.ran.update([channel]))
        queue.failed.connect(lambda channel, _t, _f: self.failed.update([channel]))
        queue.dropped.connect(lambda channel, _t: self.replaced.update([channel]))

    def sample(self) -> None:
        self.waiting.append(self._w.queue.waiting())
        self.outstanding.append(self._w.controller.outstanding())


@needs_display
def test_window_soak_rapid_slider_and_strokes(qtbot, make_window, engines):
    from core.explore import load_explorer

    w = make_window(factory=recording_factory(load_explorer, engines))
    w.controller.scrub.exact_ahead = False  # the lattice's grids only: 144 more decodes a direction would hold each settle
    wait_demos(qtbot, w)
    with qtbot.waitSignal(w.startFinished, timeout=TIMEOUT_MS):
        demo = w.browser.item_rect_center(DEMO_WITHOUT_ARMRESTS)
        qtbot.mouseClick(w.browser.list.viewport(), Qt.MouseButton.LeftButton, pos=demo)
    with qtbot.waitSignal(w.directionShown, timeout=TIMEOUT_MS):
        w.modes.checkbox("armrests").click()
    settle(qtbot, w, TIMEOUT_MS)
    reports = []
    w.reporter.reported.connect(reports.append)
    traffic = _Traffic(w)
    recorder = w.factory.made["chair"]
    calls_before = Counter(name for name, _t in recorder.calls)
    slider = w.slider.slider
    rng = np.random.default_rng(7)
    moves = list(_slider_moves(rng, SLIDER_MOVES))
    per_stroke = 2  # slider moves after each stroke in the sketch phase
    first_phase = SLIDER_MOVES - per_stroke * STROKES
    strokes_done = 0

    def move(kind, value) -> None:
        if kind == "key":
            slider.setFocus()
            qtbot.keyClick(slider, value)
        else:
            slider.setValue(round(value * w.slider.steps))
        qtbot.wait(int(rng.integers(2, 9)))  # rapid: a few ms apart, the worker far behind
        traffic.sample()

    for kind, value in moves[:first_phase]:  # attribute mode
        move(kind, value)
    w.modes.tabs.setCurrentIndex(2)  # sketch mode, live
    qtbot.wait(5)
    for k in range(STROKES):
        draw_stroke(qtbot, w.canvas, _stroke_points(k, rng))
        strokes_done += 1
        # mostly faster than the live-sketch delay; every tenth stroke rests past it, so
        # sketch directions are computed mid-burst too
        qtbot.wait(w.canvas.config.live_delay_ms + 40 if k % 10 == 9 else int(rng.integers(5, 30)))
        traffic.sample()
        for kind, value in moves[first_phase + per_stroke * k : first_phase + per_stroke * (k + 1)]:
            move(kind, value)
    # let the live sketch timer fire, the direction and the final mesh come back
    qtbot.wait(w.canvas.config.live_delay_ms + w.slider.config.final_delay_ms + 50)

    def on_last_sketch() -> bool:
        spec = w.state.spec
        return spec is not None and spec.sketch is not None and np.array_equal(spec.sketch, w.canvas.sketch())

    qtbot.waitUntil(on_last_sketch, timeout=TIMEOUT_MS)
    settle(qtbot, w, TIMEOUT_MS)
    qtbot.waitUntil(lambda: "preview" not in w.viewport.labels()[1], timeout=TIMEOUT_MS)
    settle(qtbot, w, TIMEOUT_MS)
    assert strokes_done == STROKES

    # final state: the label and the view agree with the last slider value
    alpha = w.slider.alpha()
    assert w.slider.value_label.text() == f"α = {alpha:.2f}"
    assert abs(w.state.alpha - alpha) < 1e-12 and w.state.resolution == "final"
    assert w.modes.mode() == "sketch" and w.state.direction is not None and w.state.direction.mode == "sketch"
    # the direction is the last sketch's, and the view holds the engine's final mesh at that α
    ex = engines["chair"]  # the unrecorded engine, called here only once the worker is idle
    start = w.state.started.start
    expected_direction = ex.sketch_direction(start, w.canvas.sketch())
    assert np.array_equal(w.state.direction.vector, expected_direction.vector)
    expected = ex.mesh_at(start, expected_direction, alpha, "final")
    shown = w.viewport.mesh("result")
    assert shown is w.state.mesh
    assert len(shown.faces) > 0
    assert np.array_equal(shown.faces, expected.faces) and np.allclose(shown.vertices, expected.vertices)
    # every stroke is one undoable step, and nothing went wrong on the way
    assert w.canvas.undo_stack.count() == STROKES and w.canvas.undo_stack.canUndo()
    assert w.reporter.dialog is None and reports == []
    assert w.session_state().alpha == round(alpha, 6)

    # no engine call ran on the GUI thread
    assert threading.main_thread().name not in recorder.threads()
    # coalesced: every request either ran or was replaced while it waited, and far fewer ran than came
    assert sum(traffic.failed.values()) == 0, traffic.failed
    for channel in ("mesh", "direction"):
        assert traffic.submitted[channel] == traffic.ran[channel] + traffic.replaced[channel], (channel, traffic.__dict__)
    assert traffic.replaced["mesh"] > 0 and traffic.ran["mesh"] < traffic.submitted["mesh"]
    calls = Counter(name for name, _t in recorder.calls) - calls_before
    # one each: no call behind the queue's back (a release over a blend asks its exact shape on "settle")
    assert calls["mesh_at"] == traffic.ran["mesh"] + traffic.ran["direction"] + traffic.ran["settle"]
    # the grids decoded ahead, one a job, never replaced (one may have been asked before the count began)
    assert traffic.replaced["decode-ahead"] == 0 and 0 <= traffic.ran["decode-ahead"] - traffic.submitted["decode-ahead"] <= 1
    # a job whose grids were closed meanwhile decodes nothing (the composed grids come from result_at)
    assert calls["grid_at"] + calls["result_at"] <= traffic.ran["decode-ahead"]
    assert 1 <= calls["sketch_direction"] == traffic.ran["direction"] < STROKES
    # bounded: one request waiting per engine channel at most (mesh, direction, the decode ahead, settle),
    # one running; besides them the frame worker's and the difference colours' (one running, one waiting each)
    channels = len(traffic.submitted)
    assert channels <= 4, dict(traffic.submitted)
    assert max(traffic.waiting) <= channels and max(traffic.outstanding) <= channels + 1 + 4, (
        traffic.waiting,
        traffic.outstanding,
    )
    print(
        f"\nwindow soak: {SLIDER_MOVES} slider moves and {strokes_done} strokes; requests submitted "
        f"{dict(traffic.submitted)}, run {dict(traffic.ran)}, replaced while waiting {dict(traffic.replaced)}; "
        f"at most {max(traffic.waiting)} waiting and {max(traffic.outstanding)} outstanding; engine calls {dict(calls)}"
    )
