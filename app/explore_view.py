"""The exploration on screen: what the panels ask for goes to the controller, what comes back
goes to the 3D view, the slider and the candidates strip.

The mode panel (ticks, a target sentence, the sketch canvas) becomes a direction request,
the slider a mesh request at an alpha, the strip a candidates request or a pick. Each one
changes :class:`app.state.ExplorationState` first (a new direction, none, or a picked
candidate is a new version), then :class:`app.controller.Controller` submits the job; it
passes back only results of the current version, and :meth:`ExploreView.show_result` puts
them on screen, so the view settles on the last request.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from app import jobs
from app.errors import UserError
from app.state import RECONSTRUCTION_CAPTION
from core.explore.contract import DirectionSpec
from core.explore.text_checks import prompt_warnings

if TYPE_CHECKING:  # trimesh (and scipy with it) is imported where used: the window opens sooner
    import trimesh

    from app.main_window import MainWindow


class ExploreView:
    """The direction, mesh and candidate requests of :class:`app.main_window.MainWindow`, and their results."""

    def __init__(self, window: MainWindow) -> None:
        self.w = window
        self.state = window.state

    # --- directions ----------------------------------------------------------------------

    def apply_mode_range(self, mode: str, reset_alpha: bool) -> None:
        if self.state.started is None:
            return
        info = self.state.started.info
        self.w.slider.set_range(*info.alpha_ranges[mode])
        if reset_alpha:
            self.w.slider.set_alpha(info.default_alphas[mode])

    def mode_changed(self, mode: str) -> None:
        self.apply_mode_range(mode, reset_alpha=True)
        if mode == "text":
            self.w.controller.warm_text()  # the text encoder loads while the user types
        self.inputs_changed(explicit=False)

    def inputs_changed(self, explicit: bool) -> None:
        mode = self.w.modes.mode()
        if mode == "sketch":
            self.request_sketch(explicit=False)
        else:  # attribute or text: None while nothing is ticked or typed
            self.request_direction(self.w.modes.spec(), explicit)

    def request_text(self) -> None:
        target, _source = self.w.modes.text_pair()
        if not target:
            self.w.reporter.report(
                UserError("type what the shape should become, e.g. 'a chair with armrests'"), "Nothing to explore", dialog=False
            )
            return
        started = self.state.started
        notes = prompt_warnings(started.category, target, started.start.present) if started is not None else []
        self.request_direction(self.w.modes.spec(), explicit=True)
        if notes:  # it still explores: the notes say why the result may disappoint
            self.w.statusBar().showMessage("  ".join(notes), 2 * self.w.config.status_ms)

    def stroke_drawn(self) -> None:
        """A stroke drawn in another mode is a sketch edit: switch to the sketch mode (which explores
        it when live) and say so, rather than seem to ignore it. The other modes' choices are kept."""
        if self.state.started is not None and self.w.modes.mode() != "sketch":
            self.w.modes.set_mode("sketch", notify=True)
            self.w.statusBar().showMessage("Switched to the Sketch mode: your strokes are the edit now.", self.w.config.status_ms)

    def live_sketch(self, _sketch: np.ndarray) -> None:
        if self.w.modes.mode() == "sketch" and self.w.modes.live():
            self.request_sketch(explicit=False)

    def sketch_spec(self, explicit: bool) -> DirectionSpec | None:
        """The edited sketch as a request; None (and why, if ``explicit``) when blank or unedited."""
        if self.w.canvas.is_blank():
            self.w.reporter.report(
                UserError("the sketch is empty: draw the shape, or press Reset sketch (Ctrl+R) to start from the rendered one"),
                "Cannot use the sketch",
                dialog=explicit,
            )
            return None
        if not self.w.canvas.is_edited():
            if explicit:
                self.w.statusBar().showMessage(
                    "Edit the sketch first: draw what you want, erase what should go.", self.w.config.status_ms
                )
            return None
        return DirectionSpec("sketch", sketch=self.w.canvas.sketch())

    def request_sketch(self, explicit: bool) -> None:
        spec = self.sketch_spec(explicit)
        if spec is not None or not self.w.canvas.is_edited():
            self.request_direction(spec, explicit)

    def request_direction(self, spec: DirectionSpec | None, explicit: bool = True) -> int | None:
        """Ask for the direction of ``spec`` and the shape at the slider's alpha along it."""
        if not self.state.ask(spec):
            return None  # no start yet, or that direction again
        self.w.strip.clear()
        if spec is None:
            self.show_reconstruction()
            return None
        return self.w.controller.find_direction(spec, self.w.slider.alpha(), explicit)

    def show_reconstruction(self) -> None:
        if self.state.started is not None:
            self.w.strip.clear()
            self.show_result(self.state.started.start.reconstruction, 0.0, "final", RECONSTRUCTION_CAPTION)

    def set_whole_shape(self, on: bool) -> None:
        """The View menu's "Regenerate the whole shape": redo the shape on screen the other way."""
        self.w.controller.set_whole_shape(on)
        self.w.strip.clear()
        if self.state.started is None:
            return
        if self.state.direction is None:
            self.show_reconstruction()
        else:
            self.w.controller.request_mesh(self.w.slider.alpha(), "final")

    def explored(self, result: jobs.Explored) -> None:
        self.show_result(result.mesh, result.alpha, result.resolution)
        self.w.directionShown.emit(result.direction)
        self.w.controller.request_mesh(self.w.slider.alpha(), "final")
        self.w.controller.scrub_ahead(self.w.slider.alpha())  # after the final shape: it is what the user waits for
        if self.state.restore_pick is not None:
            self.request_candidates(self.w.strip.count())

    # --- alpha and meshes ----------------------------------------------------------------

    def slider_moved(self, alpha: float, resolution: str) -> None:
        """A preview is blended from the grids decoded ahead where they are there (core.explore.scrub),
        else decoded; the shape the hand settles on is always decoded exactly."""
        if resolution == "preview" and self.state.unpick():
            self.w.strip.mark_picked(None)
        controller = self.w.controller
        if resolution == "preview" and controller.request_frame(alpha) is not None:
            return
        # a blend on screen, or one still on its way (it would land after the release)
        mesh = self.state.mesh
        settling = resolution == "final" and (
            (mesh is not None and bool(mesh.metadata.get("blended"))) or controller.in_flight("frame")
        )
        # the exact shape at once (decoded ahead, else now), the fine one next
        if settling and controller.scrub.exact_frame(alpha) is None:
            controller.request_mesh(alpha, "preview", channel="settle")
        controller.request_mesh(alpha, resolution)
        controller.scrub_ahead(alpha)  # nearest this α first

    def exact_frame_ready(self, alpha: float) -> None:
        """An exact frame was decoded ahead at ``alpha``: if the hand holds the handle there over
        its blend, the blend gives way to it (nothing else is waiting while the handle is held)."""
        mesh = self.state.mesh
        if (
            self.w.slider.is_dragging()
            and alpha == self.w.slider.alpha() == self.state.alpha
            and self.state.resolution == "preview"
            and mesh is not None
            and mesh.metadata.get("blended")
        ):
            self.w.controller.scrub.exact_frame(alpha)

    def show_result(self, mesh: trimesh.Trimesh, alpha: float, resolution: str, label: str | None = None) -> None:
        """Put ``mesh`` on screen (the controller passes on only results still current)."""
        self.state.show(mesh, alpha, resolution)
        if label is None:
            label = self.state.caption(alpha, resolution)
        self.w.viewport.show_mesh("result", mesh, label=label, outline=resolution != "preview")
        left_out = int(mesh.metadata.get("pieces_dropped") or 0)
        if left_out:
            pieces = "a piece" if left_out == 1 else f"{left_out} pieces"
            self.w.statusBar().showMessage(
                f"Left out {pieces} of the edit that did not join your shape.", self.w.config.status_ms
            )
        self.w.meshShown.emit(resolution, float(alpha))

    def compared(self, result: jobs.Compared) -> None:
        """A settled result's difference colours: shown if it is still on screen, in numbers in the status bar."""
        if self.w.viewport.set_changed(result.mesh, result.added, result.removed):
            self.w.statusBar().showMessage(
                f"Green: surface the result gained ({100 * result.added_fraction:.0f} % of it); "
                f"red: surface of your shape it lost ({100 * result.removed_fraction:.0f} %).",
                self.w.config.status_ms,
            )

    # --- candidates ----------------------------------------------------------------------

    def request_candidates(self, n: int) -> int | None:
        """N shapes along the current trajectory, as thumbnails in the strip."""
        ticket = self.w.controller.request_candidates(int(n), self.w.config.strip.thumb_size)
        if ticket is None:
            self.w.statusBar().showMessage(
                "Choose a direction first (an attribute, a target text or a sketch edit).", self.w.config.status_ms
            )
        else:
            self.w.strip.set_busy(True)
        return ticket

    def request_auto_alpha(self) -> int | None:
        """Sketch mode: let the engine pick the candidate closest to the edited sketch."""
        if self.state.started is None:
            return None
        if self.w.modes.mode() != "sketch":
            self.w.modes.set_mode("sketch", notify=True)
        spec = self.sketch_spec(explicit=True)
        if spec is None:
            return None
        ticket = self.w.controller.request_auto_alpha(spec, self.w.strip.count(), self.w.config.strip.thumb_size)
        if ticket is None:
            return None
        self.w.strip.clear()  # the candidates of the old direction are gone
        self.w.strip.set_busy(True)
        self.w.statusBar().showMessage("Looking for the α whose sketch is closest to yours…")
        return ticket

    def candidates_ready(self, result: jobs.Candidates) -> None:
        if result.spec is not None:  # auto α made its own direction
            self.w.directionShown.emit(result.direction)
        self.w.strip.set_candidates([c.alpha for c in result.items], result.thumbnails, result.auto_index)
        restore_pick, self.state.restore_pick = self.state.restore_pick, None
        if result.auto_index is not None:
            self.pick_candidate(result.auto_index)
            self.w.statusBar().showMessage(
                f"Auto α = {result.auto_alpha:.2f}: the candidate closest to your sketch (★).", self.w.config.status_ms
            )
        elif restore_pick is not None and 0 <= restore_pick < len(result.items):
            self.state.picked = restore_pick
            self.w.strip.mark_picked(restore_pick)
        self.w.candidatesShown.emit(len(result.items))

    def pick_candidate(self, index: int) -> None:
        """Show candidate ``index`` and move the slider to its alpha; the full-resolution shape follows."""
        cand = self.state.pick(index)  # a new version: meshes asked for before are out of date
        if cand is None:
            return
        self.w.strip.mark_picked(index)
        self.w.slider.set_alpha(cand.alpha)
        self.show_result(cand.mesh, cand.alpha, "preview")
        self.w.controller.request_mesh(self.w.slider.alpha(), "final")
        self.w.controller.scrub_ahead(self.w.slider.alpha())

    def settled(self, channel: str) -> None:
        if channel == "candidates":
            self.w.strip.set_busy(self.w.controller.in_flight("candidates"))
