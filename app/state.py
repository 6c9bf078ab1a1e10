"""The exploration the window shows, as plain data: no Qt, no VTK, no engine calls.

:class:`ExplorationState` holds what the user is exploring (the input and its category,
the start, the direction asked for and the one found, the shape on screen with its alpha
and resolution, the candidates and the one picked) and ONE version number. Every change
that makes what is on screen out of date (another input, another direction or none, a
picked candidate) increments the version; every job the window submits captures the
version of its moment, and its result is shown only if that version is still current.

Within one version the results that change the view arrive in the order they were asked
for (one serial worker, one waiting request per channel), so the last request's result is
the one that stays on screen. A slider move is not a new version: the shape along the same
direction at a newer alpha replaces the older one as it arrives, so a drag shows progress.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from core.explore.contract import Candidate, Direction, DirectionSpec

if TYPE_CHECKING:
    import trimesh

    from app.jobs import Started

# the result before any direction: the input itself. No α in it: the slider already shows the
# mode's default α, which means nothing until a direction is chosen (issue 26)
RECONSTRUCTION_CAPTION = "Your shape (no edit yet)"


def same_spec(a: DirectionSpec | None, b: DirectionSpec | None) -> bool:
    """Whether two requests ask for the same direction (a sketch's pixels compared too)."""
    if a is None or b is None:
        return a is b
    if a != b:
        return False
    if a.mode != "sketch":
        return True
    return a.sketch is not None and b.sketch is not None and np.array_equal(a.sketch, b.sketch)


@dataclass(frozen=True)
class Input:
    """What is explored: its category, the Shape or mesh, and the session's record of it."""

    category: str
    obj: Any  # a core.shapes.Shape or a trimesh.Trimesh
    source: dict[str, Any]


class ExplorationState:
    """The window's exploration, one version number for every result that comes back."""

    def __init__(self) -> None:
        self.version = 0
        self.input: Input | None = None
        self.started: Started | None = None
        self.fitted = False  # whether the explored start's fit has come back
        self.starting = False  # from a new input until its start is on screen (or failed)
        self.spec: DirectionSpec | None = None  # the direction asked for (being found, or found)
        self.direction: Direction | None = None  # the direction of ``spec``, once found
        self.mesh: trimesh.Trimesh | None = None  # the shape on screen
        self.alpha = 0.0  # ... its alpha
        self.resolution = "final"  # ... and resolution
        self.candidates: list[Candidate] = []
        self.picked: int | None = None
        self.restore: Any = None  # an app.session.SessionState to apply once the start is shown
        self.restore_pick: int | None = None  # the restored session's candidate, once they come
        # what was on screen when a new input began: a cancelled or failed start goes back to it
        self._last_good: tuple[Any, ...] | None = None

    # --- versions -------------------------------------------------------------------------

    def is_current(self, version: int | None) -> bool:
        """Whether a job that captured ``version`` may still show its result (None: any time)."""
        return version is None or version == self.version

    def _bump(self) -> int:
        self.version += 1
        return self.version

    # --- reads ----------------------------------------------------------------------------

    @property
    def category(self) -> str | None:
        """The category the input is explored as."""
        return self.input.category if self.input is not None else None

    def can_move(self) -> bool:
        """A direction is there to move along (a start and a found direction)."""
        return self.started is not None and self.direction is not None

    def caption(self, alpha: float, resolution: str) -> str:
        """What the 3D view's right caption says: the direction in short, alpha, preview or not."""
        spec, what = self.spec, ""
        if spec is not None and spec.mode == "text":
            what = f"“{spec.target}”"
        elif spec is not None and spec.mode == "sketch":
            what = "your sketch"
        elif self.direction is not None:
            what = self.direction.label.replace("_", " ")
        text = f"{what} · α = {alpha:.2f}" if what else f"α = {alpha:.2f}"
        return text + (" · preview" if resolution == "preview" else "")

    # --- changes ----------------------------------------------------------------------------

    def begin(self, category: str, obj: Any, source: dict[str, Any], restore: Any = None) -> int:
        """A new input: everything about the old one is out of date (kept aside, for a start that
        is cancelled or fails). The new version."""
        if self.started is not None:
            self._last_good = (self.input, self.started, self.spec, self.direction, self.mesh, self.alpha, self.resolution)
        self.input = Input(category, obj, dict(source))
        self.started = None
        self.starting = True
        self.spec = self.direction = None
        self.mesh = None
        self.candidates, self.picked = [], None
        self.restore, self.restore_pick = restore, None
        return self._bump()

    def start_done(self, started: Any) -> None:
        """The new input's start came back: it is what is explored; the one before is let go."""
        self.started = started
        self.fitted = False  # its fit runs next (start_fitted)
        self._last_good = None

    def start_fitted(self, fitted: Any) -> bool:
        """The explored start, fitted (the same input and version): it replaces the one shown. False
        when it is not the start explored now."""
        if not self.is_explored(fitted):
            return False
        self.started = fitted
        self.fitted = True
        return True

    def is_explored(self, started: Any) -> bool:
        """Whether ``started`` (or the start it became once fitted) is the one explored now."""
        now = self.started
        return now is not None and started.obj is now.obj and started.start.source is now.start.source

    def nothing_to_go_back_to(self) -> bool:
        """Whether no shape was explored before the input starting now (a failed start leaves
        the window empty, not on an earlier shape)."""
        return self.started is None and self._last_good is None

    def start_failed(self) -> bool:
        """The new input's start was cancelled or failed: back to what was on screen before it,
        if anything was (True; a new version), else nothing started (False)."""
        self.starting = False
        self.restore = None
        good, self._last_good = self._last_good, None
        if good is None:
            return False
        self.input, self.started, self.spec, self.direction, self.mesh, self.alpha, self.resolution = good
        self.candidates, self.picked = [], None  # the strip was cleared when the new input began
        self._bump()
        return True

    def ask(self, spec: DirectionSpec | None, force: bool = False) -> bool:
        """The user asks for ``spec`` (None: no direction). False when there is nothing to do:
        no start yet, or the same direction again (unless ``force``)."""
        if self.started is None:
            return False
        if spec is not None and not force and same_spec(spec, self.spec):
            return False  # found already, or being found
        self.spec, self.direction = spec, None
        self.candidates, self.picked = [], None
        self._bump()
        return True

    def found(self, direction: Direction) -> None:
        """The direction of the current request came back."""
        self.direction = direction

    def lose_direction(self) -> None:
        """The direction asked for cannot be found: back to none (a new version)."""
        self.spec = self.direction = None
        self.candidates, self.picked = [], None
        self._bump()

    def show(self, mesh: trimesh.Trimesh, alpha: float, resolution: str) -> None:
        """``mesh`` is on screen now."""
        self.mesh, self.alpha, self.resolution = mesh, float(alpha), resolution

    def set_candidates(self, items: list[Candidate]) -> None:
        self.candidates = list(items)

    def pick(self, index: int) -> Candidate | None:
        """Candidate ``index`` replaces what is on screen (a new version); None when there is none."""
        if not 0 <= index < len(self.candidates):
            return None
        self.picked = index
        self._bump()
        return self.candidates[index]

    def unpick(self) -> bool:
        """The slider left the picked candidate; True when one was picked."""
        was, self.picked = self.picked, None
        return was is not None
