"""How the window shows a start: its progress (bar, Cancel, status line) while it runs,
then its result in steps, each in its own event-loop turn.

Rebuilding the panels, drawing each new mesh (its upload and silhouette) and framing the
camera cost tens of ms each; done in one slot they stalled the GUI for 55-105 ms. So each
step runs a few ms after the previous one (a ``singleShot(0)`` chain can run back to back
with the repaints it causes) and draws at most one new mesh; the steps stop as soon as the
exploration moves on (a new :class:`app.state.ExplorationState` version).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING

from PySide6.QtCore import QTimer

from app import jobs
from app.memory import freeze_long_lived
from app.state import RECONSTRUCTION_CAPTION
from app.workers import Failure
from core.explore.text_checks import default_source
from core.shapes import Shape

if TYPE_CHECKING:
    import numpy as np
    import trimesh

    from app.main_window import MainWindow

# between the steps that show a finished start: long enough that the event loop runs
# everything else that is waiting (input, repaints, timers) before the next step starts
START_STEP_GAP_MS = 5
INPUT_CAPTION = "Input"
StartStep = Callable[[jobs.Started], None]


def fitting_message(done: int, total: int, elapsed_s: float) -> str:
    """The start's progress in plain words, with the time left at the pace so far."""
    share = min(max(done / total, 0.0), 1.0) if total > 0 else 0.0
    text = f"Fitting the model to your shape… {100 * share:.0f} %"
    if 0.0 < share < 1.0 and elapsed_s > 0.0:
        left = elapsed_s * (1.0 - share) / share
        text += " (about a second left)" if left < 1.5 else f" (about {left:.0f} s left)"
    return text


class StartDisplay:
    """The start's progress and its staged display, for :class:`app.main_window.MainWindow`."""

    def __init__(self, window: MainWindow) -> None:
        self.w = window
        self._since = time.monotonic()  # when the running start began, for the time left
        self._previewed: trimesh.Trimesh | None = None  # the input's mesh shown before its start

    # --- before it runs: the input while the engine loads ---------------------------------
    # (the controller sends these for a first demo only, while its engine loads: what the start
    # shows first, so nothing moves when it lands)

    def preview_sketch(self, sketch: np.ndarray) -> None:
        self.w.canvas.set_sketch(sketch)

    def preview_mesh(self, mesh: trimesh.Trimesh) -> None:
        self._previewed = mesh
        self.view_built()

    def view_built(self) -> None:
        """The 3D view exists: the input previewed before it did goes in (until its start is on screen)."""
        mesh, w = self._previewed, self.w
        if mesh is None or not w.viewport.is_built or w.state.started is not None or not w.state.starting:
            return
        w.viewport.show_mesh("input", mesh, label=INPUT_CAPTION, closed=True)
        w.viewport.reset_camera(coming={"result": mesh})  # framed as the start will be

    # --- while it runs ---------------------------------------------------------------------

    def running(self) -> None:
        w = self.w
        w.progress.setRange(0, 0)
        w.progress.setVisible(True)
        w.cancel_button.setVisible(True)
        self._since = time.monotonic()
        w.statusBar().showMessage("Fitting the model to your shape…")

    def progressed(self, i: int, total: int, _loss: float) -> None:
        self.w.progress.setRange(0, max(total, 1))
        self.w.progress.setValue(min(i, total))
        self.w.statusBar().showMessage(fitting_message(i, total, time.monotonic() - self._since))

    def _end_progress(self) -> None:
        self.w.progress.setVisible(False)
        self.w.cancel_button.setVisible(False)

    def failed(self, failure: Failure | None) -> None:
        """The start failed (the controller reports why), or was cancelled (None). When a shape
        was explored before it, the window is back on that shape, controls and all."""
        w = self.w
        self._end_progress()
        started = w.state.started
        if started is not None:  # the state went back to the last good one
            if w.browser.category() != started.category:
                w.browser.set_category(started.category)
                w.load_demos(started.category)
            w.set_explore_enabled(True)
        else:
            w.show_welcome(True)  # nothing explored yet: what to do first, again
            if self._previewed is not None:
                w.viewport.clear()  # the input shown while the engine loaded goes with it
        self._previewed = None
        if failure is None:
            back = " Back to the shape you had." if started is not None else ""
            w.statusBar().showMessage(f"Cancelled.{back}", w.config.status_ms)
        w.startFailed.emit(failure)

    # --- once it is done -------------------------------------------------------------------

    def show(self, started: jobs.Started) -> None:
        """Show a finished start over several event-loop turns, so none blocks the GUI for long."""
        self._previewed = None
        self._end_progress()
        self.w.viewport.hold_render(True)
        steps: list[StartStep] = [self._panels, self._input, self._result, self._finish]
        self._run(started, self.w.state.version, steps)

    def _run(self, started: jobs.Started, version: int, steps: list[StartStep]) -> None:
        w = self.w
        if w.viewport.closed:
            return
        if not w.state.is_current(version):
            if w.state.started is None:  # another input is starting: the view is free again
                w.viewport.hold_render(False)
            return  # (a newer start that already finished holds the view itself)
        steps[0](started)
        if len(steps) > 1:
            QTimer.singleShot(START_STEP_GAP_MS, w, lambda: self._run(started, version, steps[1:]))

    def _panels(self, started: jobs.Started) -> None:
        start, w = started.start, self.w
        w.canvas.set_sketch(start.sketch)
        w.modes.set_attributes(started.category, started.info.attributes, dict(start.present))
        w.modes.set_description(default_source(started.category), start.description)
        w.explore.apply_mode_range(w.modes.mode(), reset_alpha=True)

    def _input(self, started: jobs.Started) -> None:
        start, viewport = started.start, self.w.viewport
        # a procedural shape's mesh is marching cubes of its SDF (closed, wound outward); a file's may not be
        viewport.show_mesh("input", start.input_mesh, label=INPUT_CAPTION, closed=isinstance(started.obj, Shape))
        # framed for both shapes now, so the view does not jump when the result joins it
        viewport.reset_camera(coming={"result": start.reconstruction})
        viewport.render_now()

    def fitted(self, fitted: jobs.Started) -> None:
        """The start explored now came back fitted: its confidence (which reads the fit) is shown."""
        if self.w.state.started is fitted:
            self.w.confidence_label.set_confidence(fitted.start.confidence, fitted.start.input_mesh)

    def _result(self, started: jobs.Started) -> None:
        self.w.state.show(started.start.reconstruction, 0.0, "final")
        self.w.viewport.show_mesh("result", started.start.reconstruction, label=RECONSTRUCTION_CAPTION)
        self.w.viewport.render_now()

    def _finish(self, started: jobs.Started) -> None:
        w = self.w
        freeze_long_lived()
        w.viewport.hold_render(False)
        w.controller.start_over()
        w.set_explore_enabled(True)
        shown = w.state.started if w.state.started is not None else started  # fitted meanwhile, maybe
        if shown is started and not w.controller.fitted(started):
            w.confidence_label.set_fitting()  # its figure reads the fit: shown when it lands (fitted)
        else:
            w.confidence_label.set_confidence(shown.start.confidence, shown.start.input_mesh)
        w.offer_other_facing(started)
        doubt = started.start.fit.get("turn_doubt")
        facing = f" It may face another way ({90 * int(doubt)}°): View ▸ Try the other facing." if doubt is not None else ""
        w.statusBar().showMessage(
            f"Ready: {started.category} started in {started.start.seconds:.1f} s. "
            f"Pick an attribute, type a target or edit the sketch.{facing}",
            w.config.status_ms,
        )
        restore, w.state.restore = w.state.restore, None
        if restore is not None:
            w.files.apply_restore(restore)
        w.startFinished.emit(started)
