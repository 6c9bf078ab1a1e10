#!/usr/bin/env python
"""Desktop app on the real engine: cold start, slider frame time, peak memory (medians, JSON).

- cold start: from process start (a fresh interpreter, in a subprocess) to the window shown
  (``window_shown_s``, target ≤ 2 s) and to a usable window with the first demo chair explored:
  the ``Started`` result shown (panels, sketch, both meshes drawn; ``cold_start_s``, target
  ≤ 4 s), and to its fit done (``start_fitted_s``: the app shows a start before fitting it;
  a direction asked for meanwhile waits for the fit). Medians of ``--cold-runs`` (3).
- slider frame (slow drag): one preview step of α along "armrests" on a demo chair, as a drag
  makes it, from the slider's move to the render that shows it (``frame_ms``) and to the
  window's buffer swap after it (``frame_on_screen_ms``: Qt composes the whole window around
  its OpenGL view, 20-25 ms a frame in llvmpipe at 1280×800). With scrubbing (the app's
  default, core.explore.scrub) the trajectory's grids are decoded ahead first (``decode_ahead_s``
  from the tick) and a frame is a blend meshed on the frame worker; the baseline session
  (``exact_previews``, scrubbing off, run in turn with the blended one) decodes every preview
  with ``mesh_at``. Median, p90, p99 over ``--steps`` (30) new α. Targets ≤ 16 ms, p90 ≤ 25 ms.
- fast drag: the handle moved every 8 ms across the groove without waiting; previews drawn
  per second, and from the release the time to the exact shape (``release_to_exact_ms``,
  target ≤ 60 ms; 0 when the exact frame at the hand's α, decoded ahead, is on screen as the
  hand lets go: ``exact_at_release``) and to the final resolution. It runs once the exact
  frames between lattice points are decoded (``exact_frames_ahead_s`` from the tick).
- peak memory: ``ru_maxrss`` of the app process after the slider run, candidates and
  auto α. Target ≤ 2 GB.
- GUI responsiveness: the GUI thread's longest turn (the largest gap between ticks of a
  10 ms timer), from the moment a cold start's result reaches the GUI thread until it is
  shown (median of the cold runs), and through the slider run (with the number of turns
  over 50 ms). The app tests check that no engine call runs on the GUI thread and that
  requests coalesce; how long its turns take is measured here, not asserted there.

Runs the window on the current DISPLAY (``xvfb-run -a -s "-screen 0 1600x1200x24"`` on a
headless machine). ``--torch-threads N`` sets OMP_NUM_THREADS for the app processes (by
default the app gives the engine one core less than the machine has:
``app.engine.engine_threads``). Needs resources/bundles/chair.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
EXACT_KEYS = (
    "frame_ms",
    "frame_ms_p90",
    "frame_ms_p99",
    "frame_on_screen_ms",
    "frame_engine_mesh_at_ms",
    "fast_drag_fps",
    "release_to_final_ms",
)
# issue 28: 60 frames a second while dragging, the window in 2 s, the first explored shape in 4 s
TARGETS = {
    "window_shown_s": 2.0,
    "cold_start_s": 4.0,
    "frame_on_screen_ms": 16.0,  # issue 28's frame: what the eye sees, to the window's buffer swap
    "frame_on_screen_ms_p90": 25.0,
    "release_to_exact_ms": 60.0,
    "peak_rss_mb": 2048.0,
}
COLD_DEMO = 0  # the first demo chair, as a user would click it
SESSION_DEMO = 2  # the chair bundle's third demo: no armrests, for the "armrests" slider run


# --- the app process (child) ---------------------------------------------------------------


def _child(mode: str, t0: float, steps: int, scrub: bool = True) -> dict:
    """Open the window, explore a demo; for ``session`` also run the slider, candidates, auto α."""
    sys.path.insert(0, str(REPO))
    from PySide6.QtCore import QSettings
    from PySide6.QtWidgets import QApplication

    app = QApplication(sys.argv[:1])
    from app.engine import engine_factory
    from app.main_window import AppConfig, MainWindow
    from app.settings import AppSettings

    out: dict = {"imports_s": time.time() - t0}
    timings = _TimedFactory(t0)
    _time_frame_jobs(timings)

    def spin_until(predicate, timeout: float = 300.0) -> None:
        end = time.perf_counter() + timeout
        while not predicate():
            if time.perf_counter() > end:
                raise TimeoutError("the app did not get there in time")
            app.processEvents()
            time.sleep(0.001)

    with tempfile.TemporaryDirectory() as tmp:
        settings = QSettings(str(Path(tmp) / "settings.ini"), QSettings.Format.IniFormat)
        real = engine_factory(AppSettings(settings))
        w = MainWindow(
            timings.wrap(real), settings=settings, data_dir=Path(tmp) / "data", config=AppConfig(window_size=(1280, 800))
        )
        w.confirm = lambda _title, _question: True  # a benchmark answers its own questions
        thumbs_done: list[float] = []
        progressive = hasattr(w, "thumbnailsShown")  # older windows drew every thumbnail before listing the demos
        if progressive:
            w.thumbnailsShown.connect(lambda _c: thumbs_done.append(time.time() - t0))
        arrived: list[float] = []  # the start's result reaching the GUI thread
        arrived_at: list[float] = []  # ... on the stall meter's clock
        w.queue.finished.connect(lambda ch, _t, _r: arrived.append(time.time() - t0) if ch == "start" else None)
        w.queue.finished.connect(lambda ch, _t, _r: arrived_at.append(time.perf_counter()) if ch == "start" else None)
        w.show()
        app.processEvents()
        out["window_shown_s"] = time.time() - t0
        handle = w.windowHandle()
        spin_until(lambda: handle is not None and handle.isExposed())  # mapped by the X server: on screen
        app.processEvents()  # and painted
        out["window_exposed_s"] = time.time() - t0
        spin_until(lambda: w.browser.list.count() > 0)
        out["demos_shown_s"] = time.time() - t0
        if not progressive:
            thumbs_done.append(out["demos_shown_s"])
        started: list = []
        w.startFinished.connect(started.append)
        fitted: list[float] = []  # the start's fit, run after it is shown (where the app does so)
        if hasattr(w.controller, "startFitted"):
            w.controller.startFitted.connect(lambda _s: fitted.append(time.time() - t0))
        with StallMeter() as meter:
            sketched: list[float] = []  # the input's sketch drawn while the engine loads (where the app does so)
            if hasattr(w.controller, "sketchPreviewed"):
                w.controller.sketchPreviewed.connect(lambda _s: sketched.append(time.time() - t0))
            w.explore_shape(w.browser.shapes()[COLD_DEMO if mode == "cold" else SESSION_DEMO])
            # the input on screen (drawn while the engine loads, where the app does so), then the start
            spin_until(lambda: bool(started) or (w.viewport.is_built and w.viewport.mesh("input") is not None))
            spin_until(lambda: bool(started) or not w.viewport._render_queued)
            out["input_shown_s"] = time.time() - t0
            out["sketch_previewed_s"] = sketched[0] if sketched else None
            spin_until(lambda: bool(started))
            spin_until(lambda: not w.viewport._render_queued)
        out["started_shown_s"] = time.time() - t0
        if hasattr(w.controller, "startFitted"):
            spin_until(lambda: bool(fitted))
            out["start_fitted_s"] = fitted[0]
        out["start_show_longest_turn_ms"] = round(meter.longest_since(arrived_at[0]), 1) if arrived_at else None
        out["start_arrived_s"] = arrived[0] if arrived else None
        out["engine_load_began_s"], out["engine_loaded_s"] = timings.load_began, timings.load_ended
        out["thumbnails_at_start_shown"] = w.browser.thumbnail_count() if progressive else w.browser.list.count()
        spin_until(lambda: bool(thumbs_done))
        out["thumbnails_shown_s"] = thumbs_done[0]
        out["start_engine_s"] = round(float(started[0].start.seconds), 3)
        out["start_iterations"] = int(started[0].start.iterations)
        out["start_phases_s"] = {k: round(float(v), 3) for k, v in started[0].start.timings.items()}
        if mode == "session":
            out.update(_slider_frames(app, w, timings, steps, spin_until, scrub))
            out.update(_fast_drag(app, w, spin_until))
            out.update(_candidates_and_auto(w, spin_until))
        out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        import torch

        out["torch_threads"] = torch.get_num_threads()
        w.close()
    return out


def _time_frame_jobs(timings: _TimedFactory) -> None:
    """Time the frame worker's jobs (the blend and its meshing) where the window has them."""
    import app.jobs as jobs

    inner = getattr(jobs, "frame_job", None)
    if inner is None:
        return

    def timed(*args, **kwargs):
        t = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            timings.frame_job_s.append(time.perf_counter() - t)

    jobs.frame_job = timed


class StallMeter:
    """The GUI thread's longest turns: the gaps between ticks of a 10 ms precise QTimer."""

    def __init__(self, interval_ms: int = 10) -> None:
        from PySide6.QtCore import Qt, QTimer

        self.gaps: list[float] = []
        self.ends: list[float] = []  # perf_counter() at the end of each gap
        self._last: float | None = None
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

    def __exit__(self, *exc: object) -> None:
        self._timer.stop()

    @property
    def longest_ms(self) -> float:
        return max(self.gaps, default=0.0)

    def longest_since(self, t: float) -> float:
        """The longest gap that ended after ``t`` (a ``time.perf_counter()``)."""
        return max((g for g, end in zip(self.gaps, self.ends, strict=True) if end > t), default=0.0)


class _TimedFactory:
    """Wraps the real factory: when the engine load began and ended (seconds since the
    process start), and the explorer's ``mesh_at`` calls timed (worker thread)."""

    def __init__(self, t0: float) -> None:
        self.t0 = t0
        self.load_began: float | None = None
        self.load_ended: float | None = None
        self.mesh_at_s: list[float] = []
        self.mesh_at_cpu_s: list[float] = []  # the worker thread's CPU time in each call
        self.frame_job_s: list[float] = []  # the frame worker's blend and meshing of each frame

    def wrap(self, factory):
        bench = self

        class Timed:
            def __init__(self, inner) -> None:
                self._inner = inner

            def __getattr__(self, name):
                return getattr(self._inner, name)

            def mesh_at(self, *args, **kwargs):
                t, c = time.perf_counter(), time.thread_time()
                try:
                    return self._inner.mesh_at(*args, **kwargs)
                finally:
                    bench.mesh_at_s.append(time.perf_counter() - t)
                    bench.mesh_at_cpu_s.append(time.thread_time() - c)

        def load(category):
            bench.load_began = time.time() - bench.t0
            try:
                return Timed(factory(category))
            finally:
                bench.load_ended = time.time() - bench.t0

        if hasattr(factory, "demo_shapes"):  # the demos listed without the engine, as the app does
            load.demo_shapes = factory.demo_shapes  # type: ignore[attr-defined]
        return load


def _slider_frames(app, w, timings: _TimedFactory, steps: int, spin_until, scrub: bool) -> dict:
    import numpy as np

    if not scrub:
        w.controller.scrub.spacing = None  # the baseline: every preview an exact decode
    directions: list = []
    w.directionShown.connect(directions.append)
    t_tick = time.perf_counter()
    w.modes.checkbox("armrests").click()
    spin_until(lambda: bool(directions))
    spin_until(lambda: not w.queue.is_busy())
    ahead_s = meshed_s = exact_s = None
    if scrub:
        spin_until(lambda: w.controller.scrub_grids() is not None and w.controller.scrub_grids().complete())
        ahead_s = round(time.perf_counter() - t_tick, 3)
        frames_ahead = getattr(w.controller, "frames_ahead", lambda: None)
        if frames_ahead() is not None:  # frames meshed ahead of the hand (where the app does so)
            spin_until(lambda: frames_ahead() is not None and frames_ahead().complete())
            meshed_s = round(time.perf_counter() - t_tick, 3)
            if hasattr(frames_ahead(), "exact_complete"):  # and the exact frames between lattice points
                spin_until(lambda: frames_ahead() is not None and frames_ahead().exact_complete())
                exact_s = round(time.perf_counter() - t_tick, 3)
        spin_until(lambda: not w.queue.is_busy())
    rw = w.viewport.plotter.ren_win
    rendered: list[float] = []
    rw.AddObserver("EndEvent", lambda *_a: rendered.append(time.perf_counter()))
    presented = _presented(w)
    shown: list[tuple[str, float, float]] = []
    preview_faces: list[int] = []
    w.meshShown.connect(lambda res, a: shown.append((res, a, time.perf_counter())))
    w.meshShown.connect(lambda res, _a: preview_faces.append(len(w.viewport.mesh("result").faces)) if res == "preview" else None)
    slider = w.slider
    lo, hi = slider.range()
    # new positions only (the default alpha and its final mesh are cached already)
    positions = [int(p) for p in np.linspace(0.08, 0.92, steps) * slider.steps]
    positions = [p + 1 if abs(slider.alpha() - (lo + (hi - lo) * p / slider.steps)) < 1e-6 else p for p in positions]
    frames, on_screen, gui, engine, engine_cpu, frame_jobs = [], [], [], [], [], []
    slider.slider.setSliderDown(True)  # as in a drag: previews only, the final mesh waits for the release
    with StallMeter() as meter:
        try:
            for p in positions:
                n_engine, n_shown, n_frame = len(timings.mesh_at_s), len(shown), len(timings.frame_job_s)
                t0 = time.perf_counter()
                slider.slider.setValue(p)
                spin_until(lambda n=n_shown: len(shown) > n and shown[-1][0] == "preview")
                t_shown = shown[-1][2]
                spin_until(lambda t=t_shown: bool(rendered) and rendered[-1] >= t)
                t1 = rendered[-1]
                frames.append((t1 - t0) * 1000.0)
                if presented is not None:  # the window composed with that render and swapped: on screen
                    spin_until(lambda t=t1: bool(presented) and presented[-1] >= t)
                    on_screen.append((presented[-1] - t0) * 1000.0)
                if len(timings.mesh_at_s) > n_engine:
                    engine.append(timings.mesh_at_s[-1] * 1000.0)
                    engine_cpu.append(timings.mesh_at_cpu_s[-1] * 1000.0)
                gui.append((t1 - t_shown) * 1000.0)
                if len(timings.frame_job_s) > n_frame:
                    frame_jobs.append(timings.frame_job_s[-1] * 1000.0)
                app.processEvents()
        finally:
            slider.slider.setSliderDown(False)
        spin_until(lambda: not w.queue.is_busy())
    faces = int(statistics.median(preview_faces))  # of the previews (the final mesh may have come since)
    return {
        "scrub": scrub,
        "decode_ahead_s": ahead_s,
        "frames_meshed_ahead_s": meshed_s,
        "exact_frames_ahead_s": exact_s,
        "frame_ms": round(statistics.median(frames), 1),
        "frame_ms_p90": round(float(np.percentile(frames, 90)), 1),
        "frame_ms_p99": round(float(np.percentile(frames, 99)), 1),
        # to the window's buffer swap after that render (Qt composes the window around its GL view)
        "frame_on_screen_ms": round(statistics.median(on_screen), 1) if on_screen else None,
        "frame_on_screen_ms_p90": round(float(np.percentile(on_screen, 90)), 1) if on_screen else None,
        "frame_engine_mesh_at_ms": round(statistics.median(engine), 1) if engine else None,
        "frame_engine_mesh_at_cpu_ms": round(statistics.median(engine_cpu), 1) if engine_cpu else None,
        "frame_gui_show_and_render_ms": round(statistics.median(gui), 1),
        "frame_job_ms": round(statistics.median(frame_jobs), 1) if frame_jobs else None,
        "slider_longest_turn_ms": round(meter.longest_ms, 1),
        "slider_turns_over_50ms": sum(g > 50.0 for g in meter.gaps),
        "frame_steps": len(frames),
        "preview_faces": faces,
    }


def _presented(w) -> list[float] | None:
    """Times the window swaps its buffers after composing the 3D view (QOpenGLWidget.frameSwapped):
    when a render reaches the screen. None where the view is not such a widget."""
    interactor = getattr(w.viewport.plotter, "interactor", None)
    signal = getattr(interactor, "frameSwapped", None)
    if signal is None:
        return None
    swapped: list[float] = []
    signal.connect(lambda: swapped.append(time.perf_counter()))
    return swapped


def _fast_drag(app, w, spin_until, moves: int = 60, every_ms: float = 8.0) -> dict:
    """A fast drag: the handle moved every ``every_ms`` (a 125 Hz mouse) across most of the
    groove without waiting for frames; the frames drawn per second while it moves, and from the
    release the time to the exact shape at preview resolution and to the final one."""
    import numpy as np

    rw = w.viewport.plotter.ren_win
    rendered: list[float] = []
    tag = rw.AddObserver("EndEvent", lambda *_a: rendered.append(time.perf_counter()))
    presented = _presented(w)
    shown: list[tuple[str, bool, float]] = []

    def on_shown(res: str, _a: float) -> None:
        shown.append((res, bool(w.state.mesh.metadata.get("blended")), time.perf_counter()))

    w.meshShown.connect(on_shown)
    slider = w.slider.slider
    positions = [int(p) for p in np.linspace(0.9, 0.1, moves) * w.slider.steps]
    slider.setSliderDown(True)
    t0 = time.perf_counter()
    for k, p in enumerate(positions):
        slider.setValue(p)
        while time.perf_counter() < t0 + (k + 1) * every_ms / 1000.0:
            app.processEvents()
    t_release = time.perf_counter()
    during = [t for res, _b, t in shown if res == "preview" and t <= t_release]
    # the exact shape at the hand's α already on screen as the hand lets go (an exact frame decoded ahead)
    exact_at_release = bool(
        shown and w.state.mesh is not None and not w.state.mesh.metadata.get("blended") and w.state.alpha == w.slider.alpha()
    )
    slider.setSliderDown(False)
    w.slider.finalRequested.emit(w.slider.alpha())  # as the release does
    spin_until(lambda: any(res == "final" and t > t_release for res, _b, t in shown))
    exact = [t for res, blended, t in shown if t > t_release and not blended]
    final = [t for res, _b, t in shown if t > t_release and res == "final"]
    spin_until(lambda: not w.queue.is_busy())
    rw.RemoveObserver(tag)
    drag_s = t_release - t0
    renders = sum(1 for t in rendered if t0 <= t <= t_release)
    return {
        "fast_drag_s": round(drag_s, 3),
        "fast_drag_frames": len(during),  # previews passed on to the view (most replaced before a render)
        "fast_drag_fps": round(renders / drag_s, 1),  # frames drawn a second: what the eye sees
        "fast_drag_renders": renders,
        "fast_drag_swaps": sum(1 for t in presented if t0 <= t <= t_release) if presented is not None else None,
        "release_to_exact_ms": 0.0 if exact_at_release else round((exact[0] - t_release) * 1000.0, 1),
        "exact_at_release": exact_at_release,
        "release_to_final_ms": round((final[0] - t_release) * 1000.0, 1),
    }


def _candidates_and_auto(w, spin_until) -> dict:
    from core.shapes import toggle
    from core.sketch import render_sketch

    out = {}
    shown: list = []
    w.candidatesShown.connect(shown.append)
    t0 = time.perf_counter()
    w.request_candidates(8)
    spin_until(lambda: bool(shown))
    out["candidates8_s"] = round(time.perf_counter() - t0, 3)
    w.modes.live_box.setChecked(False)
    w.modes.tabs.setCurrentIndex(2)
    w.canvas.set_edited(render_sketch(toggle(w.browser.shapes()[SESSION_DEMO], "armrests"), category="chair"))
    t0 = time.perf_counter()
    w.request_auto_alpha()
    spin_until(lambda: len(shown) > 1)
    out["auto_alpha8_s"] = round(time.perf_counter() - t0, 3)
    spin_until(lambda: not w.queue.is_busy())
    return out


# --- the benchmark (parent) ------------------------------------------------------------------


def _run_child(mode: str, steps: int, env: dict, scrub: bool = True) -> dict:
    t0 = time.time()
    command = [sys.executable, str(Path(__file__).resolve()), "--child", mode, "--t0", repr(t0), "--steps", str(steps)]
    proc = subprocess.run(
        [*command, "--scrub", "on" if scrub else "off"],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        check=False,
        timeout=900,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"the app process failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")][-1]
    return json.loads(line)


def _median_session(runs: list[dict]) -> dict:
    """Per number, the median over the runs (the other fields of the first run)."""
    out = dict(runs[0])
    for k, v in runs[0].items():
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            known = [r[k] for r in runs if r.get(k) is not None]
            out[k] = round(statistics.median(known), 3) if known else None
    return out


def _median(values: list) -> float | None:
    known = [v for v in values if v is not None]
    return round(statistics.median(known), 1) if known else None


def _loadavg() -> list[float] | None:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return None


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cold-runs", type=int, default=3)
    parser.add_argument("--steps", type=int, default=30, help="alpha steps of the slider run")
    parser.add_argument("--torch-threads", type=int, default=None, help="OMP_NUM_THREADS of the app processes")
    parser.add_argument("--json", type=Path, default=None, help="also write the results here")
    parser.add_argument("--only", choices=("cold", "session"), default=None, help="run only the cold starts or only the session")
    parser.add_argument("--child", choices=("cold", "session"), help=argparse.SUPPRESS)
    parser.add_argument("--scrub", choices=("on", "off"), default="on", help=argparse.SUPPRESS)
    parser.add_argument("--sessions", type=int, default=1, help="slider sessions each way (blended and exact previews)")
    parser.add_argument("--t0", type=float, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()

    if args.child:
        result = _child(args.child, args.t0 if args.t0 is not None else time.time(), args.steps, args.scrub == "on")
        print(json.dumps(result), flush=True)
        return 0

    if not (REPO / "resources" / "bundles" / "chair" / "manifest.json").is_file():
        print("bench_app: resources/bundles/chair is not built", file=sys.stderr)
        return 2
    if not os.environ.get("DISPLAY"):
        print('bench_app: no DISPLAY; run it under xvfb-run -a -s "-screen 0 1600x1200x24"', file=sys.stderr)
        return 2
    env = dict(os.environ)
    if args.torch_threads is not None:
        env["OMP_NUM_THREADS"] = str(args.torch_threads)
    load_before = _loadavg()
    colds = [_run_child("cold", args.steps, env) for _ in range(args.cold_runs)] if args.only != "session" else []
    sessions, exact = [], []
    if args.only != "cold":  # blended and exact (the baseline) sessions in turn, so both see the same machine
        for _ in range(args.sessions):
            sessions.append(_run_child("session", args.steps, env, scrub=True))
            exact.append(_run_child("session", args.steps, env, scrub=False))
    session = _median_session(sessions) if sessions else {}
    if not colds or not session:  # a partial run: the figures it has
        partial = {
            "cold_start_runs_s": [round(c["started_shown_s"], 3) for c in colds],
            "colds": colds,
            "session": session,
            "loadavg_before": load_before,
            "loadavg_after": _loadavg(),
        }
        print(json.dumps(partial, indent=2))
        if args.json:
            args.json.write_text(json.dumps(partial, indent=2) + "\n")
        return 0

    def med(key: str) -> float:
        return round(statistics.median(c[key] for c in colds), 3)

    result = {
        "cold_start_s": med("started_shown_s"),
        "cold_start_runs_s": [round(c["started_shown_s"], 3) for c in colds],
        "cold_phases_s": {
            k: med(k)
            for k in (
                "imports_s",
                "window_shown_s",
                "window_exposed_s",
                "engine_load_began_s",
                "engine_loaded_s",
                "demos_shown_s",
                "sketch_previewed_s",
                "input_shown_s",
                "start_arrived_s",
                "started_shown_s",
                "start_fitted_s",
                "thumbnails_shown_s",
            )
            if all(c.get(k) is not None for c in colds)
        },
        "thumbnails_at_start_shown": [c["thumbnails_at_start_shown"] for c in colds],
        "start_engine_s": med("start_engine_s"),
        "start_iterations": colds[0]["start_iterations"],
        "start_phases_s": colds[0]["start_phases_s"],
        "window_shown_s": med("window_shown_s"),
        "frame_ms": session["frame_ms"],
        "frame_ms_p90": session["frame_ms_p90"],
        "frame_ms_p99": session["frame_ms_p99"],
        "frame_on_screen_ms": session.get("frame_on_screen_ms"),
        "frame_on_screen_ms_p90": session.get("frame_on_screen_ms_p90"),
        "decode_ahead_s": session["decode_ahead_s"],
        "fast_drag": {k: session[k] for k in session if k.startswith("fast_drag") or k.startswith("release_to")},
        "release_to_exact_ms": session["release_to_exact_ms"],
        "exact_previews": {k: _median_session(exact)[k] for k in EXACT_KEYS},
        "sessions": {"blended": sessions, "exact": exact},
        "frame_engine_mesh_at_ms": session["frame_engine_mesh_at_ms"],
        "frame_gui_show_and_render_ms": session["frame_gui_show_and_render_ms"],
        "frame_steps": session["frame_steps"],
        "start_show_longest_turn_ms": _median([c.get("start_show_longest_turn_ms") for c in colds]),
        "start_show_longest_turn_runs_ms": [c.get("start_show_longest_turn_ms") for c in colds],
        "slider_longest_turn_ms": session.get("slider_longest_turn_ms"),
        "slider_turns_over_50ms": session.get("slider_turns_over_50ms"),
        "preview_faces": session["preview_faces"],
        "candidates8_s": session["candidates8_s"],
        "auto_alpha8_s": session["auto_alpha8_s"],
        "peak_rss_mb": round(max([session["peak_rss_mb"]] + [c["peak_rss_mb"] for c in colds]), 1),
        "torch_threads": session["torch_threads"],
        "cpu_count": os.cpu_count(),
        "loadavg_before": load_before,
        "loadavg_after": _loadavg(),
        "targets": TARGETS,
    }
    result["frame_over_exact"] = round(result["frame_ms"] / result["exact_previews"]["frame_ms"], 3)
    result["meets"] = {k: result[k] is not None and result[k] <= v for k, v in TARGETS.items()}
    text = json.dumps(result, indent=2)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
