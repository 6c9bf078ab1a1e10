"""An output folder that appears whole or not at all, one run at a time.

``clipxplore explore --out DIR`` writes into ``.DIR.partial-PID`` beside ``DIR`` and, once every
file is written and flushed, moves it into place with one rename. A lock file beside ``DIR``
(``.DIR.lock``, held with ``flock`` for the run) refuses a second run into the same folder while
the first is running. A run that fails or is refused removes its partial folder; one killed
outright (SIGKILL, power loss) leaves only the hidden partial folder, which the next run into
``DIR`` removes (its process is gone). ``DIR`` itself is never half written: it is either absent,
an earlier run's complete folder, or this run's. An earlier run's folder (it holds
``summary.json``) is replaced: it is moved aside to ``.DIR.old-PID`` first, then deleted.

Every write goes through :func:`write_file`, which checks that all bytes reached the disk and
raises ``OSError`` otherwise (a full disk, a quota, an I/O error).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import re
import shutil
from pathlib import Path
from types import TracebackType

from core.errors import ExploreError
from core.processes import process_alive

SUMMARY = "summary.json"


def write_file(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` whole (create or truncate), flushed to the disk; ``OSError`` if not."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)  # less the umask, as an ordinary open
    try:
        view = memoryview(data)
        while view:
            n = os.write(fd, view)
            if n <= 0:  # pragma: no cover - os.write raises rather than writing nothing
                raise OSError(errno.EIO, "nothing was written", str(path))
            view = view[n:]
        os.fsync(fd)
    finally:
        os.close(fd)


def check_out(out: Path) -> None:
    """Refuse an ``--out`` that cannot become this run's folder, before any work."""
    if out.name in ("", ".", ".."):
        raise ExploreError(f"--out {out}: name a folder to create, e.g. --out results/chair1")
    if out.is_symlink() or out.exists():
        if not out.is_dir():
            raise ExploreError(f"--out {out} is a file, not a folder: choose a folder name (it is created)")
        try:
            names = [p.name for p in out.iterdir()]
        except OSError as exc:
            raise ExploreError(f"--out {out} cannot be read ({exc.strerror or exc}): choose another folder") from None
        if names and SUMMARY not in names:
            raise ExploreError(
                f"--out {out} holds other files ({len(names)}) and is not an earlier run's folder: "
                "choose a new or empty folder (an earlier run's folder is replaced whole)"
            )
    parent = out.absolute().parent
    if not parent.is_dir():
        if parent.exists():
            raise ExploreError(f"--out {out}: {parent} is a file, not a folder")
        raise ExploreError(f"--out {out}: the folder {parent} does not exist; create it first")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ExploreError(f"--out {out}: the folder {parent} is not writable; choose a folder you can write to")


class OutputFolder:
    """``with OutputFolder(out) as tmp: ...write into tmp...; folder.commit()``: see the module."""

    def __init__(self, out: Path) -> None:
        self.out = Path(out)
        self.parent = self.out.absolute().parent
        self.tmp = self.parent / f".{self.out.name}.partial-{os.getpid()}"
        self._lock_fd: int | None = None
        self.committed = False

    def __enter__(self) -> Path:
        check_out(self.out)
        lock = self.parent / f".{self.out.name}.lock"
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            holder = ""
            with contextlib.suppress(OSError):
                holder = lock.read_text().strip()
            raise ExploreError(
                f"another clipxplore explore is writing to {self.out}{f' (process {holder})' if holder else ''}: "
                "wait for it to finish or choose another --out"
            ) from None
        self._lock_fd = fd
        try:
            os.ftruncate(fd, 0)
            os.write(fd, str(os.getpid()).encode())
            self._remove_dead_partials()
            self.tmp.mkdir()
        except BaseException:
            self._release()
            raise
        return self.tmp

    def _remove_dead_partials(self) -> None:
        pattern = re.compile(rf"\.{re.escape(self.out.name)}\.(partial|old)-(\d+)")
        for p in self.parent.iterdir():
            m = pattern.fullmatch(p.name)
            if m and (int(m.group(2)) == os.getpid() or not process_alive(int(m.group(2)))):
                shutil.rmtree(p, ignore_errors=True)

    def commit(self) -> None:
        """Move the complete folder into place (one rename; an earlier run's folder is moved aside first)."""
        fd = os.open(self.tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        old: Path | None = None
        if self.out.is_dir() and any(self.out.iterdir()):
            check_out(self.out)  # still an earlier run's folder
            old = self.parent / f".{self.out.name}.old-{os.getpid()}"
            os.rename(self.out, old)
        try:
            os.replace(self.tmp, self.out)  # onto a missing or empty folder
        except BaseException:
            if old is not None:
                os.rename(old, self.out)
            raise
        self.committed = True
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)

    def _release(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)  # the lock file stays (removing it would race a waiting run)
            self._lock_fd = None

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        try:
            if not self.committed:
                shutil.rmtree(self.tmp, ignore_errors=True)
        finally:
            self._release()
