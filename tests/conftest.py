"""Test-suite set-up: a virtual X server when there is no display, shared fixtures.

Qt's 3D viewport (pyvistaqt's QtInteractor) needs a real X server; ``offscreen`` does not
give a working one. So when DISPLAY is unset we start Xvfb before any Qt import and stop
it when the session ends.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
REALSHAPES = REPO.parent / "shared" / "realshapes"

_xvfb: subprocess.Popen | None = None


def _start_xvfb() -> subprocess.Popen | None:
    exe = shutil.which("Xvfb")
    if exe is None:
        return None
    read_fd, write_fd = os.pipe()
    proc = subprocess.Popen(
        [exe, "-displayfd", str(write_fd), "-screen", "0", "1280x1024x24", "-nolisten", "tcp"],
        pass_fds=(write_fd,),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    os.close(write_fd)
    with os.fdopen(read_fd) as pipe:
        number = pipe.readline().strip()
    if not number:
        proc.kill()
        return None
    os.environ["DISPLAY"] = f":{number}"
    return proc


def pytest_configure(config: pytest.Config) -> None:
    global _xvfb
    if not os.environ.get("DISPLAY"):
        _xvfb = _start_xvfb()
    os.environ.setdefault("QT_QPA_PLATFORM", "xcb" if os.environ.get("DISPLAY") else "offscreen")


def pytest_unconfigure(config: pytest.Config) -> None:
    global _xvfb
    if _xvfb is not None:
        _xvfb.terminate()
        try:
            _xvfb.wait(timeout=5)
        except subprocess.TimeoutExpired:
            _xvfb.kill()
        _xvfb = None


@pytest.fixture
def realshapes() -> Path:
    """The shared folder of real meshes; skips the test where it is absent."""
    if not REALSHAPES.is_dir():
        pytest.skip("../shared/realshapes is not present on this machine")
    return REALSHAPES


def pytest_collection_modifyitems(config, items):
    """The slow and soak tests first (in their collection order): the workers (pytest-xdist) then
    share out the short ones at the end, rather than one worker finishing a long test alone."""
    items.sort(key=lambda item: 0 if item.get_closest_marker("slow") or item.get_closest_marker("soak") else 1)
