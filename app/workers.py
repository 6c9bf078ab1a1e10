"""Engine calls off the GUI thread: one serial worker, latest-request-wins per channel.

The engine is "thread-safe for one caller at a time per Explorer", so every engine call
runs on one private ``QThreadPool`` with a single thread. Requests are keyed by a
*channel* ("mesh", "direction", "start", ...): a request that is still waiting when a
newer one arrives on the same channel is dropped, so a slider drag computes only the
latest alpha whenever the worker frees up.

Workers never touch Qt widgets or VTK. They return plain Python objects (trimesh meshes,
numpy arrays) which reach the GUI thread through the queued ``finished`` signal.
"""

from __future__ import annotations

import itertools
import threading
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from PySide6.QtCore import QObject, QRunnable, QThreadPool, Signal

_TICKETS = itertools.count(1)  # shared by every queue, so a ticket names one request app-wide
_TICKET_LOCK = threading.Lock()


def next_ticket() -> int:
    """A new ticket, larger than every ticket handed out before (any queue)."""
    with _TICKET_LOCK:
        return next(_TICKETS)


@dataclass(frozen=True)
class Failure:
    """What a worker hands back instead of a result: the exception and its traceback text."""

    error: BaseException
    details: str


class _Job(QRunnable):
    """Runs whatever request is waiting on its channel when the pool gets to it."""

    def __init__(self, queue: EngineQueue, channel: str) -> None:
        super().__init__()
        self._queue = queue
        self._channel = channel

    def run(self) -> None:  # worker thread
        self._queue._run_channel(self._channel)


class EngineQueue(QObject):
    """Serial, coalescing queue of engine calls.

    ``submit(channel, fn)`` returns a ticket (increasing across all channels and queues); when ``fn``
    has run, ``finished(channel, ticket, result)`` or ``failed(channel, ticket, Failure)``
    is emitted and delivered on the GUI thread. A request replaced by a newer one on the
    same channel before it started emits ``dropped(channel, ticket)`` and never runs.
    """

    finished = Signal(str, int, object)
    failed = Signal(str, int, object)
    dropped = Signal(str, int)
    busyChanged = Signal(bool)

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._pool = QThreadPool(self)
        self._pool.setMaxThreadCount(1)  # one caller at a time per Explorer
        self._lock = threading.Lock()
        self._pending: dict[str, tuple[int, Callable[[], Any]]] = {}
        self._outstanding = 0
        self._closed = False

    # --- GUI thread ------------------------------------------------------------------

    def submit(self, channel: str, fn: Callable[[], Any]) -> int:
        """Queue ``fn`` on ``channel``, replacing a request there that has not started yet."""
        with self._lock:
            if self._closed:
                return -1
            ticket = next_ticket()
            replaced = self._pending.get(channel)
            self._pending[channel] = (ticket, fn)
            if replaced is None:
                self._outstanding += 1
                first = self._outstanding == 1
            else:
                first = False
        if replaced is not None:
            self.dropped.emit(channel, replaced[0])
        else:
            if first:
                self.busyChanged.emit(True)
            self._pool.start(_Job(self, channel))
        return ticket

    def pending(self, channel: str) -> bool:
        """Whether a request waits (not yet started) on ``channel``."""
        with self._lock:
            return channel in self._pending

    def waiting(self) -> int:
        """How many requests wait (not yet started): at most one per channel, however many came."""
        with self._lock:
            return len(self._pending)

    def is_busy(self) -> bool:
        with self._lock:
            return self._outstanding > 0

    def wait(self, msecs: int = -1) -> bool:
        """Block until the queue is empty (for shutdown and tests, never in a slot)."""
        return self._pool.waitForDone(msecs)

    def shutdown(self, msecs: int = 10_000) -> None:
        """Drop waiting requests and wait for the running one (call cancel events first)."""
        with self._lock:
            self._closed = True
            self._pending.clear()
        self._pool.clear()
        self._pool.waitForDone(msecs)

    # --- worker thread ---------------------------------------------------------------

    def _run_channel(self, channel: str) -> None:
        with self._lock:
            item = self._pending.pop(channel, None)
        if item is None:  # shut down meanwhile
            self._done()
            return
        ticket, fn = item
        try:
            result = fn()
        except Exception as exc:  # reported to the user in plain words, never raised in Qt
            failure = Failure(exc, "".join(traceback.format_exception(exc)))
            if not self._is_closed():
                self.failed.emit(channel, ticket, failure)
        else:
            if not self._is_closed():
                self.finished.emit(channel, ticket, result)
        self._done()

    def _is_closed(self) -> bool:
        with self._lock:
            return self._closed

    def _done(self) -> None:
        with self._lock:
            self._outstanding -= 1
            idle = self._outstanding == 0 and not self._closed
        if idle:
            self.busyChanged.emit(False)


class ProgressRelay(QObject):
    """Carries an engine ``progress(i, total, loss)`` callback from a worker to the GUI."""

    progressed = Signal(int, int, float)

    def __call__(self, i: int, total: int, loss: float) -> None:  # worker thread
        self.progressed.emit(int(i), int(total), float(loss))
