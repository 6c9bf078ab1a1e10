"""The engine contract: the modes, the records the engine returns, and the Explorer protocol.

The app, the command line, sessions and the bench code against these names; the concrete
engine is :class:`core.explore.explorer.Explorer`, and tests may stand in any object that
satisfies :class:`ExplorerProtocol`.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal, Protocol, get_args

import numpy as np

from core.errors import ExploreError
from core.explore.confidence import Calibration, Confidence

if TYPE_CHECKING:  # trimesh (and scipy with it) is imported where used: the window opens sooner
    import trimesh

Mode = Literal["attribute", "text", "sketch"]
MODES: tuple[Mode, ...] = get_args(Mode)
Resolution = str | int  # "preview", "final" or a grid size

Progress = Callable[[int, int, float], None]


def check_mode(mode: str) -> Mode:
    """``mode`` if it is one of :data:`MODES`, else an :class:`ExploreError` that lists them."""
    if mode not in MODES:
        raise ExploreError(f"unknown mode {mode!r}: choose one of {', '.join(MODES)}")
    return mode  # narrowed to Mode by the test above


@dataclass
class StartResult:
    """Everything ``start`` found about the input; the app keeps it for the session."""

    source: object  # the Shape or trimesh.Trimesh given
    sketch: np.ndarray  # I, (S, S) uint8
    clip_code: np.ndarray  # c = E_I(I)
    clip_code_opt: np.ndarray  # c̃
    shape_code: np.ndarray  # z̄ = E_S(S)
    loss_curve: list[float]
    iterations: int
    seconds: float
    input_mesh: trimesh.Trimesh
    reconstruction: trimesh.Trimesh  # D_S(F(c̃)), preview resolution
    description: str  # T proposed for the text mode
    present: dict[str, bool]  # attributes: generator labels for Shapes, zero-shot guesses for meshes
    timings: dict[str, float] = field(default_factory=dict)
    turns: int = 0  # quarter turns about the up axis given to a mesh to face the shape space's front
    fit: dict[str, Any] = field(default_factory=dict)  # reconstruction and encoder IoU with the input, code distances
    confidence: Confidence | None = None  # how far to trust this start (core.explore.confidence)
    # the input's grids and the fitted start results are composed on (core.explore.input_field.InputField)
    input_field: Any = field(default=None, repr=False, compare=False)
    shipped_codes: bool = False  # c̃ came from the bundle's demo starts (core.explore.demo_starts), not co-optimized here


@dataclass(frozen=True)
class Direction:
    """A direction Δ in the VL space, with the mode that made it."""

    vector: np.ndarray
    mode: Mode
    label: str
    # a local sketch edit's weights m over D_S's feature volume (V³, 1 where the edit applies); None: everywhere
    region: np.ndarray | None = field(default=None, compare=False, repr=False)
    # the attributes whose part regions (core.explore.part_prior) a composed result may change, each with
    # the sign of its step (+1 adds the part, -1 removes it); (): anywhere
    parts: tuple[tuple[str, float], ...] = field(default=(), compare=False)

    @property
    def norm(self) -> float:
        return float(np.linalg.norm(self.vector))

    @property
    def region_fraction(self) -> float:
        """Share of the shape space's cube the direction may change (1 without a region)."""
        return 1.0 if self.region is None else float(np.mean(self.region))


@dataclass(frozen=True)
class DirectionSpec:
    """What the user asked for in one mode, as plain data (compared to skip repeats)."""

    mode: Mode
    weights: Mapping[str, float] = field(default_factory=dict)  # attribute mode
    target: str = ""  # text mode
    source: str = ""  # text mode; empty: the category's neutral phrase ("a chair")
    sketch: np.ndarray | None = field(default=None, repr=False, compare=False)  # sketch mode: I'


@dataclass
class Candidate:
    """One shape along the trajectory."""

    alpha: float
    mesh: trimesh.Trimesh
    code: np.ndarray  # c(α)


AUTO_ALPHA_MEASURES = ("edit", "drawing", "vl")


@dataclass
class AutoAlpha:
    """The automatic α of a sketch edit: the candidates and which one is closest to I'."""

    alpha: float
    index: int
    candidates: list[Candidate]
    similarities: list[float]  # cos(E_I(sketch of the candidate), E_I(I')); -1 for an empty candidate
    distances: list[float] = field(default_factory=list)  # drawing_distance(sketch of the candidate, I') in px
    measure: str = "drawing"  # which measure picked ``index`` (AUTO_ALPHA_MEASURES)
    edit_distances: list[float] = field(default_factory=list)  # edit_distance(sketch of the candidate, I', I) in px


class ExplorerProtocol(Protocol):
    """What every caller of the engine relies on (the app's fake engine satisfies it too)."""

    category: str
    attributes: tuple[str, ...]

    def alpha_range(self, mode: str) -> tuple[float, float]: ...

    def default_alpha(self, mode: str) -> float: ...

    def demo_shapes(self, n: int = 24) -> list[Any]: ...

    def guess_category(self, sketch: np.ndarray) -> dict[str, float]: ...
    def guess_mesh_category(self, mesh: trimesh.Trimesh) -> dict[str, float]: ...

    def render_sketch(self, mesh: Any) -> np.ndarray: ...

    def start(
        self, obj: Any, progress: Progress | None = None, cancel: threading.Event | None = None, fit_later: bool = False
    ) -> StartResult: ...
    def finish_start(self, start: StartResult) -> StartResult: ...

    def direction(self, spec: DirectionSpec, start: StartResult | None = None) -> Direction: ...

    def mesh_at(
        self, start: StartResult, direction: Direction, alpha: float, resolution: Resolution = "preview"
    ) -> trimesh.Trimesh: ...

    def candidates(
        self, start: StartResult, direction: Direction, n: int = 8, resolution: Resolution = "preview"
    ) -> list[Candidate]: ...

    def auto_alpha(self, start: StartResult, direction: Direction, edited_sketch: np.ndarray, n: int = 16) -> AutoAlpha: ...

    def confidence_calibration(self) -> Calibration: ...
