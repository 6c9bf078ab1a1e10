"""The window's controller: it submits the jobs (:mod:`app.jobs`) to the worker queues and
routes their results and failures back to the GUI thread.

Every engine call is a job on :class:`app.workers.EngineQueue` (one serial worker, the
latest request per channel); file writes go to a second queue. An exploration job captures
the :class:`app.state.ExplorationState` version of the moment it is submitted, and its
result (or failure) is passed on only if that version is still current: a start for an
input the user has left, a direction or a shape along a direction since replaced, a mesh
finishing after a candidate was picked are all dropped here, in one place. The browser's
jobs (demo lists, thumbnails, a mesh file loading) and the file writes do not depend on
the exploration and are always passed on; the browser's are matched to the category it
shows.

Results leave as signals, carrying the :mod:`app.jobs` records; the window shows them. The
controller touches no widget.
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from PySide6.QtCore import QObject, QTimer, Signal

from app import jobs
from app.browser import BrowserConfig
from app.jobs import ExplorerCache, ExplorerFactory
from app.scrubbing import Scrubbing
from app.state import ExplorationState
from app.workers import EngineQueue, Failure, ProgressRelay, next_ticket
from core.explore.contract import Direction, DirectionSpec
from core.explore.scrub import FrameLattice, TrajectoryGrids
from core.shapes import Shape

BACKGROUND_CHANNELS = frozenset({"decode-ahead", "fit"})  # engine jobs nobody waits for: the window does not say "working…"


@dataclass
class _Pending:
    """What to do with a job's result when it comes back."""

    channel: str
    on_done: Callable[[Any], None]
    doing: str  # names the action in an error message
    version: int | None  # the exploration's version when submitted (None: not an exploration job)
    dialog: bool = True
    on_error: Callable[[Failure], bool] | None = None  # True when handled (no report)
    waited_for: bool = True  # an engine job the user waits for (the window says "working…")
    # a shape for the view: passed on only if no newer shape request's was (the exact and the blended
    # shapes come from two workers, so they may come back out of order); None results never are
    newest_shape: bool = False


class Controller(QObject):
    """Jobs out, current results back (as signals); the exploration's state and its version."""

    failed = Signal(object, str, str, bool)  # error, what was being done, details, dialog
    busyChanged = Signal(bool)  # the engine works on something the user asked for (not the decode ahead)
    settled = Signal(str)  # a job of this channel is over: shown, failed, out of date or replaced
    # browsing
    demosReady = Signal(object)  # jobs.Demos of the category asked for last
    demosFailed = Signal(str)  # the category whose model could not be loaded
    engineLoaded = Signal(str)  # the category's explorer is loaded (a start no longer waits on it)
    thumbnailsReady = Signal(object)  # jobs.Thumbnails of the listed demos
    thumbnailsDone = Signal(str)  # every listed demo has its picture
    meshLoaded = Signal(object, object)  # jobs.LoadedMesh, the session to restore (or None)
    # exploring: only results of the current version
    progressed = Signal(int, int, float)  # the start's step, steps, loss
    sketchPreviewed = Signal(object)  # a first demo's sketch, drawn while the engine loads
    inputPreviewed = Signal(object)  # a first demo's mesh, made while the engine loads
    started = Signal(object)  # jobs.Started (shown before its fit)
    startFitted = Signal(object)  # jobs.Started: the same start with its fit run and its figures complete
    startFailed = Signal(object)  # Failure, or None when cancelled
    explored = Signal(object)  # jobs.Explored
    directionLost = Signal()  # the direction asked for could not be found
    meshReady = Signal(object)  # jobs.MeshAt
    exactFrameReady = Signal(float)  # the exact frame at this α was decoded ahead (app.scrubbing)
    candidatesReady = Signal(object)  # jobs.Candidates (auto α: with its direction)
    compared = Signal(object)  # jobs.Compared: a result's difference colours
    written = Signal(object)  # the Path of a file written

    def __init__(self, explorer_factory: ExplorerFactory, browser: BrowserConfig, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.browser_config = browser
        self._factory = explorer_factory
        self.cache = ExplorerCache(explorer_factory)
        self.queue = EngineQueue(self)  # engine calls, one at a time
        self.io = EngineQueue(self)  # file writes, so a slow disk never waits on the engine
        self.compare = EngineQueue(self)  # difference colours: geometry only, never waits on the engine
        self.frames = EngineQueue(self)  # blended frames while α is scrubbed: numpy only, never waits on the engine
        self.pictures = EngineQueue(self)  # demo thumbnails: geometry only, drawn while the engine loads
        self.state = ExplorationState()
        self._pending: dict[int, _Pending] = {}
        self._relays: dict[int, ProgressRelay] = {}
        self._cancel: threading.Event | None = None
        self._category: str | None = None  # the demo list asked for last
        self._listing: jobs.Demos | None = None  # the demos listed: their thumbnails are drawn
        self._thumbs_waiting: tuple[jobs.Demos, int] | None = None  # the group to draw once the start is shown
        self._closed = False
        self.whole_shape = False  # the paper's whole-shape decode instead of the input edited (View menu)
        self.scrub = Scrubbing(self)  # the trajectory's grids and frames decoded ahead of the hand
        self._shown_ticket = 0  # the newest shape request (exact or blended) whose result was passed on
        self._busy = False
        for q in (self.queue, self.io, self.compare, self.frames, self.pictures):
            q.finished.connect(self._job_finished)
            q.failed.connect(self._job_failed)
            q.dropped.connect(self._job_dropped)

    # --- jobs --------------------------------------------------------------------------

    def submit(
        self,
        channel: str,
        fn: Callable[[], Any],
        on_done: Callable[[Any], None],
        doing: str,
        *,
        versioned: bool = True,
        dialog: bool = True,
        on_error: Callable[[Failure], bool] | None = None,
        queue: EngineQueue | None = None,
        newest_shape: bool = False,
    ) -> int:
        """Post ``fn`` on ``channel``; ``on_done(result)`` runs on the GUI thread if, for a
        ``versioned`` job, the exploration is still at the version of now (and, for a
        ``newest_shape``, no newer shape was passed on). The ticket (<= 0: refused)."""
        version = self.state.version if versioned else None
        ticket = (queue or self.queue).submit(channel, fn)
        if ticket > 0:
            waited_for = (queue is None or queue is self.queue) and channel not in BACKGROUND_CHANNELS
            self._pending[ticket] = _Pending(channel, on_done, doing, version, dialog, on_error, waited_for, newest_shape)
            self._update_busy()
        return ticket

    def busy(self) -> bool:
        """Whether an engine job the user waits for is waiting or running (the decode ahead, frames,
        difference colours and file writes are not)."""
        return any(p.waited_for for p in self._pending.values())

    def _update_busy(self) -> None:
        busy = self.busy()
        if busy != self._busy:
            self._busy = busy
            self.busyChanged.emit(busy)

    def in_flight(self, channel: str) -> bool:
        """Whether a job of ``channel`` is waiting or running."""
        return any(p.channel == channel for p in self._pending.values())

    def outstanding(self) -> int:
        """How many submitted jobs have not come back yet (waiting or running)."""
        return len(self._pending)

    def wait_idle(self, msecs: int = 10_000) -> bool:
        """Block until the queues are empty (tests and shutdown; never in a slot)."""
        return all(q.wait(msecs) for q in (self.queue, self.io, self.compare, self.frames, self.pictures))

    def shutdown(self) -> None:
        """Stop the running start, drop what waits, wait for the running job; nothing is passed on after."""
        self._closed = True
        if self._cancel is not None:
            self._cancel.set()
        self.drop_scrub()
        for q in (self.queue, self.io, self.compare, self.frames, self.pictures):
            q.shutdown()

    def _forget(self, ticket: int) -> _Pending | None:
        relay = self._relays.pop(ticket, None)
        if relay is not None:
            relay.deleteLater()  # its job is over: nothing calls it any more
        pending = self._pending.pop(ticket, None)
        self._update_busy()
        return pending

    def _current(self, pending: _Pending | None) -> bool:
        return pending is not None and not self._closed and self.state.is_current(pending.version)

    def _job_dropped(self, channel: str, ticket: int) -> None:
        self._forget(ticket)
        self.settled.emit(channel)

    def _job_finished(self, channel: str, ticket: int, result: Any) -> None:
        pending = self._forget(ticket)
        if pending is not None and self._current(pending) and self._in_order(pending, ticket, result):
            pending.on_done(result)
        self.settled.emit(channel)

    def _in_order(self, pending: _Pending, ticket: int, result: Any) -> bool:
        """Whether a ``newest_shape`` result may be passed on: not None, and asked for after the shape passed on last."""
        if not pending.newest_shape:
            return True
        if result is None or ticket < self._shown_ticket:
            return False
        self._shown_ticket = ticket
        return True

    def _job_failed(self, channel: str, ticket: int, failure: Failure) -> None:
        pending = self._forget(ticket)
        handled = pending is None or not self._current(pending) or (pending.on_error is not None and pending.on_error(failure))
        if pending is not None and not handled:
            self.failed.emit(failure.error, pending.doing, failure.details, pending.dialog)
        self.settled.emit(channel)

    # --- browsing ------------------------------------------------------------------------

    def load_demos(self, category: str, n: int) -> int:
        """The category's demo shapes and their first thumbnails; the rest follow in groups."""
        self._category, self._listing, self._thumbs_waiting = category, None, None
        cache, cfg = self.cache, self.browser_config
        listing = getattr(self._factory, "demo_shapes", None)  # demos without loading the engine, if it can
        first = 0 if listing is not None else cfg.thumbs_per_job  # listed alone: thumbnails drawn beside the load
        return self.submit(
            "demos",
            lambda: jobs.demos_job(cache, category, n, cfg.thumb_size, first, listing),
            self._on_demos,
            f"Could not load the {category} model",
            versioned=False,
            on_error=self._model_unavailable(category),
        )

    def _model_unavailable(self, category: str) -> Callable[[Failure], bool]:
        def failed(_failure: Failure) -> bool:
            self.demosFailed.emit(category)
            return False  # still reported

        return failed

    def _on_demos(self, demos: jobs.Demos) -> None:
        if demos.category != self._category:
            return  # another category was asked for since
        self._listing = demos
        self.demosReady.emit(demos)
        if demos.engine_loaded:
            self.engineLoaded.emit(demos.category)
        else:  # listed from the manifest: the engine loads now, the thumbnails are drawn beside it
            category, cache = demos.category, self.cache
            self.submit(
                "engine-load",
                lambda: jobs.load_engine_job(cache, category),
                self.engineLoaded.emit,
                f"Could not load the {category} model",
                versioned=False,
                on_error=self._model_unavailable(category),
            )
        drawn = len(demos.thumbnails)
        if drawn < len(demos.shapes):  # a click in the first moment goes before the rest
            delay = self.browser_config.thumbs_delay_ms if demos.engine_loaded else 0
            QTimer.singleShot(delay, self, lambda: self._draw_thumbnails(demos, drawn))
        else:
            self.thumbnailsDone.emit(demos.category)

    def _draw_thumbnails(self, demos: jobs.Demos, start: int) -> None:
        """Draw the next few demo thumbnails on their own worker (one short job a group, beside
        the engine's calls); each group shows as it arrives and asks for the next, so the list is
        usable (and clickable) before they are all drawn. While a start runs, until its result
        is on screen, the next group waits: the start is what the user waits for, and drawing
        beside the staged display would slow its steps."""
        if demos is not self._listing or self._closed:
            return
        if self.state.starting:
            self._thumbs_waiting = (demos, start)
            return
        if start >= len(demos.shapes):
            self.thumbnailsDone.emit(demos.category)
            return
        size = self.browser_config.thumb_size
        group = demos.shapes[start : start + max(1, self.browser_config.thumbs_per_job)]
        self.submit(
            "thumbnails",
            lambda: jobs.thumbnails_job(demos.category, group, start, size),
            lambda result: self._on_thumbnails(demos, result),
            f"Could not draw the {demos.category} thumbnails",
            versioned=False,
            dialog=False,
            queue=self.pictures,
        )

    def _on_thumbnails(self, demos: jobs.Demos, result: jobs.Thumbnails) -> None:
        if demos is not self._listing:
            return
        self.thumbnailsReady.emit(result)
        self._draw_thumbnails(demos, result.start + len(result.images))

    def load_mesh(self, path: Path, up: str, guess_with: str, category: str | None, restore: Any = None) -> int:
        """Load a mesh file on the worker and guess its category (unless given)."""
        cache = self.cache
        return self.submit(
            "load",
            lambda: jobs.load_mesh_job(cache, path, up, guess_with, category),
            lambda loaded: self.meshLoaded.emit(loaded, restore),
            f"Could not open {path.name}",
            versioned=False,
        )

    # --- starting ------------------------------------------------------------------------

    def begin(self, category: str, obj: Any, source: dict[str, Any], restore: Any = None) -> int:
        """A new input: the running start stops, the new one is submitted. Its ticket."""
        if self._cancel is not None:
            self._cancel.set()  # the previous start stops at its next progress check
        self.drop_scrub()
        version = self.state.begin(category, obj, source, restore)
        cancel = self._cancel = threading.Event()
        relay = ProgressRelay(self)
        relay.progressed.connect(lambda i, n, loss: self._progress(version, i, n, loss))
        cache = self.cache
        ticket = self.submit(
            "start",
            lambda: jobs.start_job(cache, category, obj, relay, cancel),
            self._on_started,
            "Could not explore this shape",
            on_error=self._start_failed,
        )
        self._relays[ticket] = relay
        if isinstance(obj, Shape) and self.state.nothing_to_go_back_to() and not cache.loaded(category):
            self._preview_input(obj)
        return ticket

    def _preview_input(self, shape: Shape) -> None:
        """The first input's mesh and sketch, drawn beside the engine's load (no torch): on screen
        seconds before its start, which shows the same input first."""

        def passed_on(signal: Any) -> Callable[[Any], None]:
            def done(value: Any) -> None:
                if self.state.starting and self.state.started is None:
                    signal.emit(value)

            return done

        made: tuple[tuple[str, Callable[[], Any], Any], ...] = (
            ("preview-sketch", functools.partial(jobs.preview_sketch_job, shape), self.sketchPreviewed),  # the quicker first
            ("preview-mesh", functools.partial(jobs.preview_mesh_job, shape), self.inputPreviewed),
        )
        for channel, job, signal in made:
            self.submit(
                channel,
                job,
                passed_on(signal),
                "Could not draw the shape",
                dialog=False,
                queue=self.pictures,
                on_error=lambda _failure: True,  # the start shows it anyway
            )

    def _progress(self, version: int, i: int, total: int, loss: float) -> None:
        if self.state.is_current(version) and self.state.started is None:
            self.progressed.emit(i, total, loss)

    def cancel_start(self) -> bool:
        """Stop the running start (the Cancel button); False when none runs."""
        if self._cancel is None or self.state.started is not None or not self.state.starting:
            return False
        self._cancel.set()
        return True

    def _on_started(self, started: jobs.Started) -> None:
        self.state.start_done(started)
        self.started.emit(started)
        cancel = self._cancel or threading.Event()  # set when another input is asked for
        self.submit(  # the fit, next on the engine's worker: any direction asked for goes after it
            "fit",
            lambda: jobs.finish_start_job(started, cancel),
            self._on_fitted,
            "Could not fit this shape",
            on_error=lambda _failure: self._fit_failed(started),
        )

    def _on_fitted(self, fitted: jobs.Started) -> None:
        if self.state.start_fitted(fitted):
            self.startFitted.emit(fitted)

    def _fit_failed(self, started: jobs.Started) -> bool:
        self._on_fitted(started)  # its figures as they are, without the fit
        return False  # still reported

    def fitted(self, started: jobs.Started) -> bool:
        """Whether ``started`` (or the start it became) has come back from its fit."""
        return self.state.fitted and self.state.is_explored(started)

    def set_whole_shape(self, on: bool) -> None:
        """Results decoded whole (the paper's D_S(F(c̃ + αΔ))) or the input edited, for the jobs from now on."""
        if bool(on) != self.whole_shape:
            self.drop_scrub()  # its grids are of the other kind of result
        self.whole_shape = bool(on)

    def _start_failed(self, failure: Failure) -> bool:
        self.state.start_failed()
        self.start_over()
        cancelled = isinstance(failure.error, jobs.Cancelled)
        self.startFailed.emit(None if cancelled else failure)
        return cancelled  # a cancel is no error to report

    def start_over(self) -> None:
        """The start has failed, or its result is on screen: waiting thumbnails go on."""
        self.state.starting = False
        waiting, self._thumbs_waiting = self._thumbs_waiting, None
        if waiting is not None:
            self._draw_thumbnails(*waiting)

    # --- directions, meshes, candidates ----------------------------------------------------

    def warm_text(self) -> None:
        """Load the text encoder while the user types (text mode opened)."""
        if self.state.started is not None:
            explorer = self.state.started.explorer
            self.submit(
                "warm-text",
                lambda: jobs.warm_text_job(explorer),
                lambda _r: None,
                "Could not load the text encoder",
                dialog=False,
            )

    def find_direction(self, spec: DirectionSpec, alpha: float, explicit: bool) -> int | None:
        """The direction of ``spec`` (already asked of the state) and the preview mesh at ``alpha``."""
        started = self.state.started
        if started is None:
            return None
        self.drop_scrub()  # another direction: the grids ahead are of the old one
        whole = self.whole_shape

        def run() -> jobs.Explored:
            jobs.apply_whole_shape(started.explorer, whole)
            return jobs.direction_job(started.explorer, started.start, spec, alpha, "preview")

        return self.submit(
            "direction",
            run,
            self._on_explored,
            "Could not find that direction",
            dialog=explicit,
            on_error=self._direction_failed,
        )

    def _on_explored(self, result: jobs.Explored) -> None:
        self.state.found(result.direction)
        self.explored.emit(result)

    def _direction_failed(self, _failure: Failure) -> bool:
        # no direction: the view goes back to the reconstruction, never showing a direction the panel no longer asks for
        self.drop_scrub()
        self.state.lose_direction()
        self.directionLost.emit()
        return False  # still reported

    def _along(
        self,
        job: Callable[[jobs.Started, Direction], Callable[[], Any]],
        channel: str,
        on_done: Callable[[Any], None],
        doing: str,
        **kw: Any,
    ) -> int | None:
        """Submit ``job(started, direction)`` along the current direction (None: no direction yet)."""
        started, direction = self.state.started, self.state.direction
        if started is None or direction is None:
            return None
        fn, whole = job(started, direction), self.whole_shape

        def run() -> Any:  # on the engine's thread: the setting travels with the job
            jobs.apply_whole_shape(started.explorer, whole)
            return fn()

        return self.submit(channel, run, on_done, doing, **kw)

    def request_mesh(self, alpha: float, resolution: str, channel: str = "mesh") -> int | None:
        """The exact shape at ``alpha`` along the current direction (None: no direction yet); a
        request waiting on ``channel`` is replaced."""

        def job(s: jobs.Started, d: Direction) -> Callable[[], jobs.MeshAt]:
            return lambda: jobs.mesh_job(s.explorer, s.start, d, alpha, resolution)

        self.scrub.focus = float(alpha)
        return self._along(
            job, channel, self.meshReady.emit, "Could not make the shape at this α", dialog=False, newest_shape=True
        )

    # --- scrubbing α (app.scrubbing) -----------------------------------------------------

    @property
    def closed(self) -> bool:
        """Whether the controller has shut down (its jobs' results are dropped)."""
        return self._closed

    def scrub_ahead(self, alpha: float) -> None:
        """Decode the trajectory on screen ahead of the hand, nearest ``alpha`` first."""
        self.scrub.ahead(alpha)

    def drop_scrub(self) -> None:
        self.scrub.drop()

    def scrub_grids(self) -> TrajectoryGrids | None:
        return self.scrub.grids()

    def frames_ahead(self) -> FrameLattice | None:
        return self.scrub.frames()

    def request_frame(self, alpha: float) -> int | None:
        """A drag's frame at ``alpha`` (:meth:`app.scrubbing.Scrubbing.request_frame`); None: ask for the exact shape."""
        return self.scrub.request_frame(alpha)

    def pass_on_shape(self, shape: jobs.MeshAt) -> int:
        """Pass ``shape`` on now, as the newest shape (a shape asked for before it comes too late); its ticket."""
        self._shown_ticket = ticket = next_ticket()
        self.meshReady.emit(shape)
        return ticket

    def request_candidates(self, n: int, thumb_size: int) -> int | None:
        """``n`` shapes along the current direction, with thumbnails (None: no direction yet)."""

        def job(s: jobs.Started, d: Direction) -> Callable[[], jobs.Candidates]:
            return lambda: jobs.candidates_job(s.explorer, s.start, d, n, thumb_size)

        return self._along(
            job, "candidates", self._on_candidates, "Could not make the candidates", on_error=self._candidates_failed
        )

    def request_auto_alpha(self, spec: DirectionSpec, n: int, thumb_size: int) -> int | None:
        """Sketch mode: the direction of ``spec`` and, of ``n`` candidates, the one closest to it."""
        started = self.state.started
        if started is None or not self.state.ask(spec, force=True):
            return None
        self.drop_scrub()
        return self.submit(
            "candidates",
            lambda: jobs.auto_alpha_job(started.explorer, started.start, spec, n, thumb_size),
            self._on_candidates,
            "Could not pick α automatically",
            on_error=self._auto_alpha_failed,
        )

    def _on_candidates(self, result: jobs.Candidates) -> None:
        if result.spec is not None:  # auto α made its own direction
            self.state.found(result.direction)
        self.state.set_candidates(result.items)
        self.candidatesReady.emit(result)

    def _candidates_failed(self, _failure: Failure) -> bool:
        self.state.restore_pick = None
        return False

    def _auto_alpha_failed(self, failure: Failure) -> bool:
        self.state.restore_pick = None
        return self._direction_failed(failure)  # its direction failed too

    # --- files ---------------------------------------------------------------------------

    def request_difference(self, input_mesh: Any, result_mesh: Any) -> int:
        """Where ``result_mesh`` gained and lost surface against the input (the difference colours)."""
        return self.submit(
            "difference",
            lambda: jobs.difference_job(input_mesh, result_mesh),
            self.compared.emit,
            "Could not colour the difference",
            dialog=False,
            queue=self.compare,
        )

    def write_exact(self, alpha: float, write: Callable[[Any], Path], doing: str) -> int | None:
        """The exact shape at ``alpha`` along the current direction (decoded at the final
        resolution, never a blended frame), then ``write(mesh)`` on the file queue. None: no direction."""

        def job(s: jobs.Started, d: Direction) -> Callable[[], Any]:
            return lambda: s.explorer.mesh_at(s.start, d, float(alpha), "final")

        def written(mesh: Any) -> None:
            self.write("export", lambda: write(mesh), doing)

        return self._along(job, "export-shape", written, doing, versioned=False)

    def write(self, channel: str, fn: Callable[[], Path], doing: str) -> int:
        """Write a file on the file queue; ``written(path)`` when it is on disk."""
        return self.submit(channel, fn, self.written.emit, doing, versioned=False, queue=self.io)
