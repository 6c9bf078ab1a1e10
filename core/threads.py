"""Torch thread count for small, latency-bound work.

A matrix-vector product on one 256-d code gains nothing from a second thread, and with two
threads it slows by orders of magnitude whenever another process holds a core (measured:
a co-optimization step 0.7 ms alone, 200 ms beside a training job). Such work runs on one
thread; the previous setting comes back afterwards.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch


@contextmanager
def torch_threads(n: int = 1) -> Iterator[None]:
    previous = torch.get_num_threads()
    torch.set_num_threads(max(1, int(n)))
    try:
        yield
    finally:
        torch.set_num_threads(previous)
