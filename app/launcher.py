"""The ``clipxplore`` console command: no arguments opens the app, sub-commands run headless.

Qt is imported only when the window is asked for, so ``clipxplore dataset ...`` and the
other sub-commands work on machines without a display.
"""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv:
        return open_app()
    from core.cli import main as cli_main

    return cli_main(argv)


def open_app() -> int:
    """Open the desktop window, or say what is missing and return non-zero."""
    try:
        from app.main_window import run  # noqa: F401  (lands with the desktop-app issue)
    except ImportError:
        print(
            "clipxplore: the desktop window is not built yet (it lands with the issue "
            "'The desktop app: sketch canvas, 3D viewport, ...').\n"
            "What works today, headless:\n"
            "  clipxplore dataset --category chair --n 200 --out DIR\n"
            "Run 'clipxplore --help' for every sub-command.",
            file=sys.stderr,
        )
        return 2
    return run()


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
