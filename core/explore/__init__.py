"""The exploration engine (the paper's sections 4.1-4.3): one Explorer per category bundle.

``load_explorer(category)`` opens ``resources/bundles/<category>``; ``Explorer.start``
renders the input's sketch, encodes it (c = E_I(I)), encodes the shape (z̄ = E_S(S)) and
co-optimizes c -> c̃; directions come from attributes (SVM normals), texts
(E_T(T') - E_T(T)) or sketch edits (E_I(I') - E_I(I)); the trajectory c̃ + αΔ is mapped
by F and decoded by D_S into meshes. ``api.md`` beside this file is the app's contract.

The contract's names load at once (numpy and trimesh only); the engine's (``Explorer``,
``load_explorer``, the bundle helpers) on first use, so the window can import the contract
without torch and show itself before the engine loads.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from core.errors import ExploreCancelled, ExploreError
from core.explore.contract import (
    MODES,
    AutoAlpha,
    Candidate,
    Direction,
    DirectionSpec,
    ExplorerProtocol,
    Mode,
    StartResult,
)
from core.resources import BUNDLES_DIR

if TYPE_CHECKING:
    from core.explore.bundle import bundle_dir, load_explorer_bundle
    from core.explore.explorer import Explorer, load_explorer

_LAZY = {
    "bundle_dir": "core.explore.bundle",
    "load_explorer_bundle": "core.explore.bundle",
    "Explorer": "core.explore.explorer",
    "load_explorer": "core.explore.explorer",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


__all__ = [
    "BUNDLES_DIR",
    "MODES",
    "AutoAlpha",
    "Candidate",
    "Direction",
    "DirectionSpec",
    "ExploreCancelled",
    "ExploreError",
    "Explorer",
    "ExplorerProtocol",
    "Mode",
    "StartResult",
    "bundle_dir",
    "load_explorer",
    "load_explorer_bundle",
]
