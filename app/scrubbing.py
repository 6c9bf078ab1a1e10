"""Scrubbing α for the controller: the trajectory's grids decoded ahead of the hand, frames
meshed ahead from them, and a drag's frame looked up or blended (:mod:`core.explore.scrub`).

Once a direction is shown, the engine's worker decodes the exact grids on the α lattice,
nearest the slider first, one short job at a time; as each lands, the frame worker meshes the
blends between decoded grids at every ``1 / frame_steps`` of the lattice step
(:class:`core.explore.scrub.FrameLattice`), also nearest the hand first. A drag's frame is then
the one meshed nearest the hand's α, passed on in the same turn (no job), else a blend meshed on
demand, else (grids not decoded yet) the exact decode the window asks for. Once every lattice grid
is decoded, the engine's worker goes on with the exact frames between lattice points, nearest the
hand first (:meth:`core.explore.scrub.FrameLattice.next_exact`), each replacing its blend: the
slider's positions are the frames' α, so the shape the hand settles on is mostly there already.
When the trajectory changes (another start, direction, or kind of result) everything ahead is dropped.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from app import jobs
from app.workers import Failure
from core.explore.scrub import FRAME_STEPS, SPACING, FrameLattice, TrajectoryGrids

if TYPE_CHECKING:
    from app.controller import Controller

# while the grids are being decoded, frames are meshed only this many lattice steps either side of the hand
NEAR_HAND_STEPS = 4


class Scrubbing:
    """The current trajectory's grids and frames ahead, for one :class:`app.controller.Controller`."""

    def __init__(self, controller: Controller) -> None:
        self.c = controller
        self.spacing: float | None = SPACING  # None: every frame is an exact decode
        self.frame_steps: int | None = FRAME_STEPS  # frames meshed ahead per lattice step (None: blended on demand only)
        self.exact_ahead = True  # once the lattice is decoded, the exact frames between its points too
        self.focus = 0.0  # the α the decode and the meshing ahead work outward from
        self._grids: TrajectoryGrids | None = None
        self._frames: FrameLattice | None = None  # the frames meshed ahead from those grids
        self._of: tuple[Any, ...] | None = None  # (started, direction, whole shape) the grids are of

    def ahead(self, alpha: float) -> None:
        """Decode the current trajectory's grids on its α lattice in the background, nearest
        ``alpha`` first, one short engine job at a time; its frames are meshed as they land."""
        c = self.c
        started, direction = c.state.started, c.state.direction
        if (
            c.closed
            or self.spacing is None
            or started is None
            or direction is None
            or not callable(getattr(started.explorer, "grid_at", None))
        ):
            return
        if not self.current():
            self.drop()
            lo, hi = started.info.alpha_ranges[direction.mode]
            self._grids = TrajectoryGrids(lo, hi, self.spacing)
            self._frames = FrameLattice(self._grids, self.frame_steps) if self.frame_steps else None
            self._of = (started, direction, c.whole_shape)
        self.focus = float(alpha)
        self._decode_ahead()

    def drop(self) -> None:
        """The trajectory on screen changes: its decode ahead stops (a job running finds its grids closed)."""
        if self._grids is not None:
            self._grids.close()
        self._grids = self._frames = self._of = None

    def current(self) -> bool:
        """Whether the grids held are of the trajectory on screen."""
        of, c = self._of, self.c
        return (
            of is not None
            and self._grids is not None
            and not self._grids.closed
            and of[0] is c.state.started
            and of[1] is c.state.direction
            and of[2] == c.whole_shape
        )

    def grids(self) -> TrajectoryGrids | None:
        """The current trajectory's grids decoded ahead (None: none yet, or scrubbing is off)."""
        return self._grids if self.current() else None

    def frames(self) -> FrameLattice | None:
        """The current trajectory's frames meshed ahead (None: none yet, or meshing ahead is off)."""
        return self._frames if self.current() else None

    def _decode_ahead(self) -> None:
        c, grids = self.c, self._grids
        if grids is None or c.closed or not self.current() or c.in_flight("decode-ahead"):
            return
        alpha = grids.next_alpha(self.focus)
        if alpha is None:  # every lattice grid is decoded: the exact frames between them next
            self._exact_ahead()
            return
        assert self._of is not None
        started, direction, whole = self._of

        def run() -> Any:
            if grids.closed:  # the direction changed while this waited
                return None
            jobs.apply_whole_shape(started.explorer, whole)
            return jobs.exact_grid(started.explorer, started.start, direction, alpha)

        def done(decoded: Any) -> None:
            if decoded is not None and grids is self._grids:
                grids.put(alpha, *decoded)
            self._decode_ahead()
            self._mesh_ahead()

        def failed(_failure: Failure) -> bool:
            grids.close()  # this trajectory's frames are exact decodes, as without scrubbing
            return True  # not the user's business: the exact shapes still come

        c.submit("decode-ahead", run, done, "Could not decode ahead", versioned=False, dialog=False, on_error=failed)

    def _exact_ahead(self) -> None:
        """Decode the exact frame between lattice points nearest the hand on the engine's worker,
        one at a time, once every lattice grid is decoded (:meth:`FrameLattice.next_exact`)."""
        c, frames = self.c, self.frames()
        if frames is None or not self.exact_ahead or c.closed or c.in_flight("decode-ahead"):
            return
        alpha = frames.next_exact(self.focus)
        if alpha is None:
            return
        assert self._of is not None
        started, direction, whole = self._of

        def run() -> Any:
            if frames.closed:
                return None
            jobs.apply_whole_shape(started.explorer, whole)
            return jobs.exact_frame_job(started.explorer, started.start, direction, alpha, frames)

        def done(mesh: Any) -> None:
            if mesh is not None and frames.put(alpha, mesh, exact=True) and self.frames() is frames:
                c.exactFrameReady.emit(alpha)  # a hand resting on its blend gets it (app.explore_view)
            self._exact_ahead()

        c.submit(
            "decode-ahead",
            run,
            done,
            "Could not decode ahead",
            versioned=False,
            dialog=False,
            on_error=lambda _failure: True,  # not the user's business: the shape the hand settles on is decoded then
        )

    def exact_frame(self, alpha: float) -> int | None:
        """Pass on the exact frame at ``alpha`` if it was decoded ahead (its ticket); None: it was not."""
        frames, direction = self.frames(), self.c.state.direction
        if frames is None or direction is None:
            return None
        mesh = frames.exact_at(alpha)
        if mesh is None:
            return None
        return self.c.pass_on_shape(jobs.MeshAt(direction, float(alpha), "preview", mesh))

    def _mesh_ahead(self) -> None:
        """Mesh the next frame of the lattice, nearest the hand first, on the frame worker."""
        c, frames = self.c, self.frames()
        if frames is None or c.closed or c.in_flight("frame-ahead"):
            return
        # while grids are still being decoded, only the frames near the hand: the rest would slow
        # the decode down (one interpreter lock), and the grids are what the exact shapes wait on
        within = None if frames.grids.complete() else NEAR_HAND_STEPS * frames.grids.spacing
        alpha = frames.next_alpha(self.focus, within)
        if alpha is None:
            return

        def done(mesh: Any) -> None:
            if mesh is not None:
                frames.put(alpha, mesh)
            self._mesh_ahead()

        c.submit(
            "frame-ahead",
            lambda: jobs.frame_ahead_job(frames, alpha),
            done,
            "Could not mesh ahead",
            versioned=False,
            dialog=False,
            queue=c.frames,
            on_error=lambda _failure: True,  # not the user's business: frames are blended on demand still
        )

    def request_frame(self, alpha: float) -> int | None:
        """A frame at ``alpha``: the one meshed ahead nearest it, passed on at once, else blended
        from the grids decoded around it on the frame worker; None when they are not both decoded
        yet (then ask for the exact shape)."""
        c = self.c
        grids, direction = self.grids(), c.state.direction
        if grids is None or direction is None or grids.bracket(alpha) is None:
            return None
        self.focus = float(alpha)
        frames = self.frames()
        found = frames.nearest(alpha) if frames is not None else None
        if found is not None:  # passed on at once: a frame shown a loop turn later took 16 ms longer to draw
            return c.pass_on_shape(jobs.MeshAt(direction, float(alpha), "preview", found[1]))
        ticket = c.submit(
            "frame",
            lambda: jobs.frame_job(grids, direction, alpha),
            c.meshReady.emit,
            "Could not blend the shape at this α",
            dialog=False,
            queue=c.frames,
            newest_shape=True,
        )
        return ticket if ticket > 0 else None
