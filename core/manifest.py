"""A model bundle's JSON manifest, read and checked without torch (the window lists demos from it).

:mod:`core.bundle` writes manifests and loads the weights they describe.
"""

from __future__ import annotations

import json
from pathlib import Path

from core.errors import ClipXploreError

MANIFEST = "manifest.json"
BUNDLE_FORMAT = 1


class BundleError(ClipXploreError):
    """A model bundle that is missing, damaged, tampered with or for another version."""


def read_manifest(folder: str | Path, kind: str | None = None) -> dict:
    folder = Path(folder)
    path = folder / MANIFEST
    if not path.is_file():
        raise BundleError(f"no model bundle at {folder}: {MANIFEST} is missing (reinstall the app or rebuild the model)")
    try:
        manifest = json.loads(path.read_text())
    except (OSError, ValueError, RecursionError) as exc:  # not UTF-8, not JSON, numbers or nesting past limits
        raise BundleError(f"the manifest of {folder} is not valid JSON ({str(exc)[:120]}); rebuild the model") from None
    if not isinstance(manifest, dict) or manifest.get("bundle_format") != BUNDLE_FORMAT:
        raise BundleError(f"{folder} is not a bundle of format {BUNDLE_FORMAT}; rebuild the model with this version")
    if kind is not None and manifest.get("kind") != kind:
        raise BundleError(f"{folder} holds a {manifest.get('kind')!r} model, not a {kind!r} one")
    return manifest
