"""The ``clipxplore`` console command: no arguments opens the app, sub-commands run headless.

Qt is imported only when the window is asked for, so ``clipxplore dataset ...`` and the
other sub-commands work on machines without a display.
"""

from __future__ import annotations

import importlib.util
import os
import sys


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv:
        return open_app()
    from core.cli import main as cli_main

    return cli_main(argv)


def open_app() -> int:
    """Open the desktop window, or say what is missing and return non-zero."""
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") or os.environ.get("QT_QPA_PLATFORM")
    ):
        print(
            "clipxplore: no display to open the window on (DISPLAY is not set).\n"
            "Run it in a desktop session, or headless under a virtual screen: xvfb-run .venv/bin/clipxplore\n"
            "Headless commands work without one: clipxplore explore --help, clipxplore build --help.",
            file=sys.stderr,
        )
        return 2
    try:
        import app.main_window  # noqa: F401  (Qt: what the window needs)

        for name in ("pyvista", "pyvistaqt", "vtkmodules"):  # the 3D view's, imported once the window shows
            if importlib.util.find_spec(name) is None:
                raise ImportError(f"No module named {name!r}")
    except ImportError as exc:
        print(
            f"clipxplore: the desktop window cannot start ({exc}).\n"
            "Run scripts/setup.sh to install what it needs; headless commands: clipxplore --help.",
            file=sys.stderr,
        )
        return 2
    return run_window()


def run_window(argv: list[str] | None = None) -> int:
    """Open the window on the real engine and run the Qt event loop; the exit code."""
    from PySide6.QtWidgets import QApplication

    from app.engine import engine_factory
    from app.main_window import APP_NAME, MainWindow
    from app.settings import AppSettings

    app = QApplication.instance() or QApplication(list(sys.argv if argv is None else argv))
    app.setOrganizationName(APP_NAME)
    app.setApplicationName(APP_NAME)
    settings = AppSettings()
    window = MainWindow(engine_factory(settings), settings.store)
    app.aboutToQuit.connect(window.close)  # however the loop ends, the plotter is closed and the exit marked clean
    window.show()
    return int(app.exec())


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
