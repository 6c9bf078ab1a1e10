"""Keep freed scratch memory in the process: on VMs, page faults cost more than the drawing.

A sketch allocates and frees some 10 MB of numpy temporaries. By default glibc hands
freed memory at the top of the heap back to the kernel after almost every free, and
the next sketch faults the same pages back in, one by one. On the virtual machines this
project runs on a page fault costs microseconds: 9,000 faults made 12 ms of a 50 ms
sketch of a 50k-triangle mesh. Raising glibc's trim and mmap thresholds once lets the
allocator reuse the memory instead (the process keeps up to ``TRIM_BYTES`` of free heap).

It is process-wide, so it is done once, on the first sketch; set the environment
variable ``CLIPXPLORE_KEEP_MALLOC=1`` to leave the allocator alone. Elsewhere than
glibc (macOS, Windows, musl) it does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys

M_TRIM_THRESHOLD = -1  # glibc mallopt parameter numbers (malloc.h)
M_MMAP_THRESHOLD = -3
TRIM_BYTES = 256 << 20  # free heap kept before returning memory to the OS
MMAP_BYTES = 32 << 20  # allocations below this come from the heap (glibc's maximum)
OPT_OUT = "CLIPXPLORE_KEEP_MALLOC"

_done = False


def keep_freed_memory() -> bool:
    """Raise glibc's trim/mmap thresholds once; True if they were changed (now or before)."""
    global _done
    if _done:
        return True
    _done = True
    if os.environ.get(OPT_OUT) or not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    return bool(mallopt(M_MMAP_THRESHOLD, MMAP_BYTES)) and bool(mallopt(M_TRIM_THRESHOLD, TRIM_BYTES))
