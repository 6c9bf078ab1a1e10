"""The trials' shared command line: ``NAME CATEGORY ... OUT.json`` to collect, ``--report OUT.json`` to read."""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any


def run_trial(doc: str | None, collect: Callable[..., Any], report: Callable[[str], Any], casts: tuple[type, ...]) -> None:
    """Parse ``sys.argv``: ``--report FILE`` calls ``report``; otherwise one argument per cast for ``collect``."""
    args = sys.argv[1:]
    if args[:1] in (["-h"], ["--help"]):
        print(doc)
        raise SystemExit(0)
    if args[:1] == ["--report"] and len(args) >= 2:
        report(args[1])
    elif len(args) >= len(casts) and args[:1] != ["--report"]:
        collect(*(cast(a) for cast, a in zip(casts, args, strict=False)))
    else:
        print(doc)
        raise SystemExit(2)
