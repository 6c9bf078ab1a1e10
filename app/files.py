"""Atomic file writes: write beside the target, then ``os.replace``, so a crash never leaves half a file.

The temporary file is ``.<stem>.<pid>.<random>.part<suffix>`` beside the target. A process
killed mid-write cannot remove its own; the next write to the same target removes the
ones whose process is gone. The file gets the mode an ordinary ``open`` would give it (0666
less the user's umask), not the owner-only mode of a temporary file.
"""

from __future__ import annotations

import contextlib
import glob
import os
import re
import tempfile
from collections.abc import Iterator
from pathlib import Path

from core.processes import process_alive


def remove_stale_parts(path: str | os.PathLike) -> list[Path]:
    """Remove the temporary files that writers of ``path`` killed mid-write left beside it."""
    path = Path(path)
    own = re.compile(rf"{re.escape(f'.{path.stem}.')}(\d+)\.[A-Za-z0-9_]+{re.escape(f'.part{path.suffix}')}")
    removed = []
    for name in glob.glob(glob.escape(str(path.parent / f".{path.stem}.")) + f"*.part{glob.escape(path.suffix)}"):
        part = Path(name)
        match = own.fullmatch(part.name)
        if match and not process_alive(int(match.group(1))):
            with contextlib.suppress(OSError):
                part.unlink()
                removed.append(part)
    return removed


def _umask() -> int:
    """The process's umask, read without changing it (``os.umask`` sets it, racing other threads)."""
    with contextlib.suppress(OSError, ValueError):
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    return 0o022


@contextlib.contextmanager
def atomic_target(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (same suffix, so writers that pick the format
    from the extension still work); on success it replaces ``path``, on failure it is removed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_parts(path)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.stem}.{os.getpid()}.", suffix=f".part{path.suffix}", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:  # make the bytes durable before the rename
            os.fsync(fh.fileno())
            os.fchmod(fh.fileno(), 0o666 & ~_umask())  # mkstemp made it owner-only
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically."""
    with atomic_target(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)
