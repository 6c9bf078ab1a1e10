"""Shared pieces of the bad-input tests: fixed hypothesis settings, a time and memory cap
for one call, the check that a failed call ended in the project's own error, and the case
counter the session summary prints.

Every property test here runs derandomized (the same cases on every machine and every run)
with no example database, so CI is deterministic; ``max_examples`` is chosen per target
so that the whole folder runs in well under a minute on two cores.
"""

from __future__ import annotations

import faulthandler
import time
import tracemalloc
from collections import Counter
from collections.abc import Callable
from contextlib import contextmanager
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

CASES: Counter[str] = Counter()  # target -> number of cases run (printed at the end of the session)
OUTCOMES: dict[str, Counter[str]] = {}  # target -> {"refused": n, "accepted": n}


class _CaseSummary:
    """Prints, at the end of the session, how many cases each target ran and how they ended."""

    def pytest_terminal_summary(self, terminalreporter, exitstatus, config):
        if not CASES:
            return
        tr = terminalreporter
        tr.section("bad-input cases run")
        for target in sorted(CASES):
            ends = ", ".join(f"{k} {v}" for k, v in sorted(OUTCOMES.get(target, {}).items()))
            tr.write_line(f"{target:52s} {CASES[target]:6d}  ({ends})")
        tr.write_line(f"{'total':52s} {sum(CASES.values()):6d}")


@pytest.fixture(scope="session", autouse=True)
def fuzz_case_summary(pytestconfig):
    """Imported by each test module here (no conftest: ``from conftest import ...`` in
    tests/ must keep finding the top-level one)."""
    if not pytestconfig.pluginmanager.has_plugin("fuzz-case-summary"):
        pytestconfig.pluginmanager.register(_CaseSummary(), "fuzz-case-summary")
    return CASES


def fuzz(max_examples: int) -> settings:
    return settings(
        max_examples=max_examples,
        derandomize=True,
        database=None,
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.function_scoped_fixture],
    )


def record(target: str, outcome: str) -> None:
    CASES[target] += 1
    OUTCOMES.setdefault(target, Counter())[outcome] += 1


class Hung(AssertionError):
    """A call ran past its time cap."""


HARD_STOP_FACTOR = 6  # a call still running after this many caps (and 60 s) ends the test process


@contextmanager
def time_cap(seconds: float, what: str = "the call"):
    """Fail the case when the body runs longer than ``seconds``.

    The body is never interrupted (an exception raised into a lazy import would leave
    half-initialised modules behind for the rest of the session). A body that hangs for
    good is stopped by faulthandler: after ``HARD_STOP_FACTOR`` caps (at least 60 s) it
    prints every thread's stack and ends the process, so a hang fails CI with the place
    it hung instead of stalling it.
    """
    faulthandler.dump_traceback_later(max(60.0, HARD_STOP_FACTOR * seconds), exit=True)
    start = time.perf_counter()
    try:
        yield
    finally:
        faulthandler.cancel_dump_traceback_later()
    elapsed = time.perf_counter() - start
    if elapsed > seconds:
        raise Hung(f"{what} took {elapsed:.2f} s, more than its {seconds:g} s cap")


def bounded(fn: Callable[[], Any], seconds: float, max_bytes: int, what: str) -> tuple[Any, BaseException | None, int]:
    """Run ``fn`` under a time cap, tracing Python and numpy allocations.

    Returns (result, exception raised or None, peak traced bytes). Fails the test when the
    call hangs or its peak allocation exceeds ``max_bytes``.
    """
    result, error = None, None
    tracemalloc.start()
    try:
        with time_cap(seconds, what):
            try:
                result = fn()
            except Exception as exc:  # the caller judges the type
                error = exc
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak <= max_bytes, f"{what} allocated {peak / 2**20:.1f} MiB, more than the {max_bytes / 2**20:.0f} MiB cap"
    return result, error, peak


def check_refused(
    fn: Callable[[], Any],
    seconds: float,
    max_bytes: int,
    what: str,
    errors: type | tuple[type, ...],
    target: str,
    check: Callable[[Exception], Any] | None = None,
) -> tuple[Any, Exception | None]:
    """One bounded call (see :func:`bounded`) of the code under test on bad input.

    When it raised, the exception must be one of ``errors`` (the project's own), pass
    ``check`` (the caller's further assertions on it: its message, whether this input
    should have been refused) and is then counted as ``target`` refused. Returns (result,
    exception or None); an accepted result is the caller's to check and record.
    """
    result, error, _ = bounded(fn, seconds, max_bytes, what)
    if error is not None:
        assert isinstance(error, errors), f"{what}: {type(error).__name__}: {error}"
        if check is not None:
            check(error)
        record(target, "refused")
    return result, error


def warm_explorer(cfg=None):
    """The chair explorer with both encoders warmed up (first calls import and allocate what they
    use), so time caps measure the call under test only."""
    from core.explore import load_explorer

    ex = load_explorer("chair") if cfg is None else load_explorer("chair", cfg=cfg)
    img = np.full((64, 64), 255, np.uint8)
    img[30:33, 5:60] = 0
    ex.vl.encode_texts(["a chair"])
    ex.vl.encode_images(img)
    return ex
