"""The exploration engine (the paper's sections 4.1-4.3): one Explorer per category bundle.

``load_explorer(category)`` opens ``resources/bundles/<category>``; ``Explorer.start``
renders the input's sketch, encodes it (c = E_I(I)), encodes the shape (z̄ = E_S(S)) and
co-optimizes c -> c̃; directions come from attributes (SVM normals), texts
(E_T(T') - E_T(T)) or sketch edits (E_I(I') - E_I(I)); the trajectory c̃ + αΔ is mapped
by F and decoded by D_S into meshes. ``api.md`` beside this file is the app's contract.
"""

from core.errors import ExploreCancelled, ExploreError
from core.explore.bundle import BUNDLES_DIR, bundle_dir, load_explorer_bundle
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
from core.explore.explorer import Explorer, load_explorer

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
