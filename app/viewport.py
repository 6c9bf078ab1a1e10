"""The 3D viewport: the input and the explored shape side by side in a pyvistaqt QtInteractor.

Only the GUI thread touches VTK. Workers hand over trimesh meshes; :meth:`Viewport.show`
copies them into long-lived ``PolyData`` objects (no actor is rebuilt per slider step)
and asks for one render. Anti-aliasing is off: with it, a mesh update costs about four
times as much (docs/ARCHITECTURE.md), too slow for a live slider.

Call :meth:`Viewport.close` before the window goes away: a QtInteractor left open makes
the next one crash.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyvista as pv
from PySide6.QtCore import QTimer
from PySide6.QtWidgets import QVBoxLayout, QWidget
from pyvistaqt import QtInteractor

SLOTS = ("input", "result")


@dataclass(frozen=True)
class ViewportConfig:
    """Look of the 3D view: a light background, soft matte shapes with a dark outline."""

    background: tuple[int, int, int] = (246, 246, 243)
    input_colour: tuple[int, int, int] = (214, 204, 186)
    result_colour: tuple[int, int, int] = (150, 172, 205)
    outline_colour: tuple[int, int, int] = (48, 48, 56)
    outline_width: float = 1.5
    text_colour: tuple[int, int, int] = (70, 70, 78)
    specular: float = 0.15
    gap: float = 1.1  # distance between the two shapes' centres (unit-cube units)
    camera_direction: tuple[float, float, float] = (0.55, 0.45, 1.0)  # eye offset from the focus, y up
    multi_samples: int = 0


class _Slot:
    """One shape on stage: a PolyData updated in place, its surface and outline actors."""

    def __init__(self) -> None:
        self.data = pv.PolyData()
        self.surface = None
        self.outline = None
        self.mesh = None  # the trimesh last shown
        self.visible = True


class Viewport(QWidget):
    """Input on the left, explored shape on the right (or the explored shape alone)."""

    def __init__(self, config: ViewportConfig | None = None, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.config = config or ViewportConfig()
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        self.plotter = QtInteractor(self, auto_update=False, multi_samples=self.config.multi_samples)
        self.plotter.clear_events_for_key("q")  # pyvista's "q" closes the plotter inside the window
        self.plotter.set_background(self.config.background)
        layout.addWidget(self.plotter.interactor)
        self._slots = {name: _Slot() for name in SLOTS}
        self._side_by_side = True
        self._labels = {"input": "", "result": ""}
        self._shown_labels: tuple[str, str] | None = None
        # one text actor for both corner labels, updated in place: a new text actor per
        # update costs a font rasterisation and an extra render
        self._label_actor = self.plotter.add_text(
            " ", position="upper_left", font_size=10, color=self.config.text_colour, name="labels", render=False
        )
        self._render_queued = False
        self._closed = False
        self.revision = 0  # bumps at every shown mesh (tests wait on it)

    # --- content -------------------------------------------------------------------------

    def show_mesh(self, slot: str, mesh, label: str | None = None, outline: bool = True) -> None:
        """Show a trimesh in ``slot`` ("input" or "result"); an empty mesh hides the slot."""
        if self._closed:
            return
        s = self._slots[slot]
        s.mesh = mesh
        empty = mesh is None or len(mesh.faces) == 0
        if empty:
            s.data.copy_from(pv.PolyData())
        else:
            s.data.copy_from(_to_polydata(mesh))
        if s.surface is None and not empty:
            colour = self.config.input_colour if slot == "input" else self.config.result_colour
            s.surface = self.plotter.add_mesh(
                s.data, color=colour, specular=self.config.specular, reset_camera=False, name=f"{slot}-surface", render=False
            )
            s.outline = self.plotter.add_silhouette(s.data, color=self.config.outline_colour, line_width=self.config.outline_width)
        s.visible = not empty
        if label is not None:
            self._labels[slot] = label
        self._place(outline_result=outline)
        self.revision += 1
        self.request_render()

    def request_render(self) -> None:
        """Render once when the event loop is next free, however many changes come before."""
        if not self._render_queued and not self._closed:
            self._render_queued = True
            QTimer.singleShot(0, self._render)

    def _render(self) -> None:
        self._render_queued = False
        if not self._closed:
            self.plotter.render()

    def clear(self) -> None:
        for slot in SLOTS:
            self.show_mesh(slot, None, label="")

    def mesh(self, slot: str = "result"):
        """The trimesh shown in ``slot`` (None if nothing)."""
        return self._slots[slot].mesh

    @property
    def side_by_side(self) -> bool:
        return self._side_by_side

    def set_side_by_side(self, on: bool) -> None:
        """Both shapes (True) or the explored one alone (False)."""
        self._side_by_side = bool(on)
        self._place()
        self.reset_camera()

    def _place(self, outline_result: bool = True) -> None:
        both = self._side_by_side and self._slots["input"].visible and self._slots["result"].visible
        offsets = {"input": -self.config.gap / 2 if both else 0.0, "result": self.config.gap / 2 if both else 0.0}
        for name, s in self._slots.items():
            if s.surface is None:
                continue
            shown = s.visible and (name == "result" or self._side_by_side or not self._slots["result"].visible)
            s.surface.SetVisibility(shown)
            s.outline.SetVisibility(shown and (outline_result or name == "input"))
            for actor in (s.surface, s.outline):
                actor.SetPosition(offsets[name], 0.0, 0.0)
        self._update_labels(both)

    def _update_labels(self, both: bool) -> None:
        left = self._labels["input"] if (both or not self._slots["result"].visible) else ""
        labels = (left, self._labels["result"])
        if labels != self._shown_labels:
            self._shown_labels = labels
            self._label_actor.set_text("upper_left", labels[0])
            self._label_actor.set_text("upper_right", labels[1])

    def labels(self) -> tuple[str, str]:
        """The (left, right) captions on the view."""
        return self._shown_labels or ("", "")

    # --- camera and pictures ---------------------------------------------------------------

    def reset_camera(self) -> None:
        """Frame both shapes from the canonical three-quarter view (y up)."""
        if self._closed:
            return
        direction = np.asarray(self.config.camera_direction, float)
        self.plotter.camera_position = [tuple(direction * 3.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0)]
        self.plotter.reset_camera(render=False)
        self.request_render()

    def screenshot(self) -> np.ndarray:
        """The 3D view as an (H, W, 3) uint8 picture (rendered now)."""
        return self.plotter.screenshot(return_img=True)

    def close(self) -> bool:
        """Release VTK, then close the widget; safe to call more than once."""
        if not self._closed:
            self._closed = True
            self.plotter.close()
        return super().close()

    @property
    def closed(self) -> bool:
        return self._closed


def _to_polydata(mesh) -> pv.PolyData:
    faces = np.asarray(mesh.faces, dtype=np.int64)
    cells = np.hstack([np.full((len(faces), 1), 3, dtype=np.int64), faces]).ravel()
    return pv.PolyData(np.asarray(mesh.vertices, dtype=np.float32), cells)
