"""Bad-input tests: print how many cases each target ran, and how they ended."""

from __future__ import annotations

from fuzz_support import CASES, OUTCOMES


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    if not CASES:
        return
    tr = terminalreporter
    tr.section("bad-input cases run")
    for target in sorted(CASES):
        ends = ", ".join(f"{k} {v}" for k, v in sorted(OUTCOMES.get(target, {}).items()))
        tr.write_line(f"{target:42s} {CASES[target]:6d}  ({ends})")
    tr.write_line(f"{'total':42s} {sum(CASES.values()):6d}")
