"""Where the shipped models live: the ``resources`` package, in a checkout or an installed wheel."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path


def resources_dir() -> Path:
    """The folder of the ``resources`` package (bundles/, shape_space/, vl/)."""
    folder = Path(str(files("resources")))
    if not folder.is_dir():  # pragma: no cover - only a zipped install could do this
        raise RuntimeError(f"the shipped models are not in a folder ({folder}): install clipxplore unzipped")
    return folder


RESOURCES = resources_dir()
BUNDLES_DIR = RESOURCES / "bundles"  # the explorer bundles, one folder a category
