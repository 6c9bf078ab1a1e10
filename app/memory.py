"""The window's long-lived objects, kept out of the garbage collector's scans (``gc.freeze``)."""

from __future__ import annotations

import gc


def freeze_long_lived() -> None:
    """Move every object alive now out of the garbage collector's reach (``gc.freeze``).

    What is alive once the engine is loaded or a start is shown (torch, the engines'
    weights, the window, the start) lives as long as the session. Python's full collections
    scanned all of it, 100-180 ms pauses on whichever thread triggered them, in the middle
    of a slider drag. Frozen, it is still freed by reference counting, and a full
    collection scans only what was made since (a bare engine: 54 ms -> 0.001 ms). Instant;
    the window's close gives it all back to the collector (:func:`release_frozen`).
    """
    gc.freeze()


def release_frozen() -> None:
    """Give what :func:`freeze_long_lived` froze back to the collector (the window closes)."""
    gc.unfreeze()
