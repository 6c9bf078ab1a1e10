"""The demo shapes a category's shipped bundle lists, read from its manifest alone.

No torch and no weights: the window lists the demos (and draws their thumbnails) while the
engine loads behind it. The engine's own list (:meth:`core.explore.explorer.Explorer.demo_shapes`)
comes from the same manifest once the bundle is verified; its load refuses a demo whose seed
does not rebuild it.
"""

from __future__ import annotations

from pathlib import Path

from core.errors import ShapeError
from core.manifest import BundleError, read_manifest
from core.resources import BUNDLES_DIR
from core.shapes import Shape

KIND = "explorer"  # the manifest kind of an explorer bundle (core.explore.bundle)


def demo_shapes(category: str, n: int = 24, root: Path | None = None) -> list[Shape]:
    """The first ``n`` demo shapes of the shipped ``category`` bundle, or a :class:`BundleError`."""
    folder = (root or BUNDLES_DIR) / category
    records = read_manifest(folder, kind=KIND).get("demo_shapes", [])
    if not isinstance(records, list):
        raise BundleError(f"the manifest of {folder} lists no demo shapes; rebuild the model")
    try:
        return [Shape.from_json(r) for r in records[:n]]
    except (ShapeError, KeyError, TypeError, ValueError) as exc:
        raise BundleError(f"the manifest of {folder} has a damaged demo shape ({str(exc)[:120]}); rebuild the model") from None
