"""The 3D viewport: the input and the explored shape side by side in a pyvistaqt QtInteractor.

Side by side, the two shapes are in two linked views by default (two renderers of one window,
one camera: :mod:`app.twin_view`); unlinked,
they stand apart in one scene. Alone, the result can carry a ghost of the input. With the
difference colours on, a settled result shows where it gained surface and the input where it lost some
(:mod:`core.explore.difference`, computed on a worker).

Only the GUI thread touches VTK. Workers hand over trimesh meshes; :meth:`Viewport.show`
copies them into long-lived ``PolyData`` objects (no actor is rebuilt per slider step)
and asks for one render. Anti-aliasing is off: with it, a mesh update costs about four
times as much (docs/ARCHITECTURE.md), too slow for a live slider.

The VTK side (pyvista, pyvistaqt: about half of the window's import time) is built after the
window is first shown: its modules are imported on a background thread meanwhile, and a
placeholder stands where the 3D view goes (:attr:`Viewport.built`). Anything that needs the
view before then (a shape to show, a picture, :attr:`Viewport.plotter`) builds it at once.

Call :meth:`Viewport.close` before the window goes away: a QtInteractor left open makes
the next one crash.
"""

from __future__ import annotations

import contextlib
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np
from PySide6.QtCore import Qt, QTimer, Signal
from PySide6.QtWidgets import QHBoxLayout, QLabel, QVBoxLayout, QWidget

from app.twin_view import TwinView

SLOTS = ("input", "result")
# standard views: (eye offset from the focus, view up); None: the config's three-quarter view
STANDARD_VIEWS: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]] | None] = {
    "three-quarter": None,
    "front": ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
    "side": ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    "top": ((0.0, 1.0, 0.0), (0.0, 0.0, -1.0)),
}
SHADINGS = ("smooth", "flat", "wireframe")


@dataclass(frozen=True)
class ViewportConfig:
    """Look of the 3D view: a light background, soft matte shapes with a dark outline."""

    background: tuple[int, int, int] = (246, 246, 243)
    input_colour: tuple[int, int, int] = (214, 204, 186)
    result_colour: tuple[int, int, int] = (160, 184, 222)
    outline_colour: tuple[int, int, int] = (48, 48, 56)
    outline_width: float = 1.5
    text_colour: tuple[int, int, int] = (70, 70, 78)
    specular: float = 0.15
    gap: float = 0.1  # the least space between the two shapes on screen (unit-cube units)
    camera_direction: tuple[float, float, float] = (0.55, 0.45, 1.0)  # eye offset from the focus, y up
    multi_samples: int = 0
    smooth_result: bool = True  # decoded shapes are iso-surfaces: shade them with vertex normals
    # closed meshes wound outward (marching cubes: every decoded shape) are drawn with their
    # back faces culled: nothing visible changes, and software GL draws a frame in about half
    # the time (a chair beside its input: 14.6 -> 8.0 ms)
    cull_closed: bool = True
    parallel_projection: bool = True  # side by side, perspective would draw the nearer shape larger
    ghost_opacity: float = 0.25  # the input's, drawn under the result (View ▸ Ghost of the input)
    linked_views: bool = True  # side by side in two views with one camera (View ▸ Linked twin views)
    added_colour: tuple[int, int, int] = (86, 176, 112)  # difference colours: surface the result gained
    removed_colour: tuple[int, int, int] = (214, 92, 80)  # ... and surface of the input it lost


def _import_vtk() -> None:
    """Import what the 3D view is made of (pyvista, pyvistaqt, VTK; about a second on a busy core)."""
    import pyvista  # noqa: F401
    import pyvistaqt  # noqa: F401
    import vtkmodules.vtkFiltersHybrid
    import vtkmodules.vtkRenderingCore  # noqa: F401


class _Slot:
    """One shape on stage: a PolyData updated in place, its surface and outline actors."""

    def __init__(self) -> None:
        self.data: Any = None  # a pv.PolyData, made when the view is built
        self.surface: Any = None  # VTK actors, made on first use
        self.outline: Any = None
        self.mesh: Any = None  # the trimesh last shown
        self.bounds: np.ndarray | None = None  # (2, 3) of the mesh, before the slot's offset
        self.visible = False
        self.changed: np.ndarray | None = None  # difference colours: the vertices that changed, shown


class Viewport(QWidget):
    """Input on the left, explored shape on the right (or the explored shape alone).

    Signals
    -------
    differenceWanted(input_mesh, result_mesh)
        With the difference colours on, a settled result (drawn with its outline: not a slider
        preview) is on screen: the window has the difference computed and hands it to :meth:`set_changed`.
    """

    differenceWanted = Signal(object, object)
    built = Signal()  # the 3D view exists (it is built after the window is first shown)
    _imported = Signal()  # the background import of VTK is done (emitted from that thread)

    def __init__(self, config: ViewportConfig | None = None, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.config = config or ViewportConfig()
        layout = self._column = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.setSpacing(0)
        # the captions are Qt labels above the 3D view, not VTK text: changing a VTK text
        # costs a font rasterisation (15-20 ms in software GL) in every slider frame
        self.caption_bar = QWidget()
        self.caption_bar.setObjectName("viewportCaptions")
        self.caption_bar.setAutoFillBackground(True)
        bar = QHBoxLayout(self.caption_bar)
        bar.setContentsMargins(8, 4, 8, 2)
        self.caption_labels = (QLabel(""), QLabel(""))
        for label in self.caption_labels:
            label.setAlignment(Qt.AlignmentFlag.AlignCenter)
            bar.addWidget(label, 1)
        bg, fg = self.config.background, self.config.text_colour
        self.caption_bar.setStyleSheet(
            f"#viewportCaptions {{ background: rgb{bg}; }} #viewportCaptions QLabel {{ color: rgb{fg}; font-weight: 600; }}"
        )
        layout.addWidget(self.caption_bar)
        self.placeholder = QLabel("Preparing the 3D view…")
        self.placeholder.setObjectName("viewportPlaceholder")
        self.placeholder.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.placeholder.setStyleSheet(f"background: rgb{bg}; color: rgb{fg};")
        layout.addWidget(self.placeholder, 1)
        self._plotter: Any = None  # the pyvistaqt QtInteractor, made by _build
        self._importing: threading.Thread | None = None
        self._imported.connect(self._build_and_warm, Qt.ConnectionType.QueuedConnection)
        self._slots = {name: _Slot() for name in SLOTS}
        self._side_by_side = True
        self._labels = {"input": "", "result": ""}
        self._shown_labels: tuple[str, str] | None = None
        self._reserved: set[str] = set()  # slots framed for a mesh that is about to be shown
        self._outline_result = True  # whether the result is drawn with its outline (not for previews)
        self.view = "three-quarter"  # the standard view the camera frames from (STANDARD_VIEWS)
        self.ghost = False  # the input drawn faintly under the result when they are not side by side
        self.shading = "smooth"  # SHADINGS
        self.linked = self.config.linked_views  # side by side in two linked views (else apart in one)
        self.difference = False  # the difference colours on settled results
        self.twin = TwinView(self.config.background)  # the input's half in linked views
        self._warmed = False
        self._render_queued = False
        self._render_held = False
        self._render_dirty = False
        self._closed = False
        self.revision = 0  # bumps at every shown mesh (tests wait on it)

    # --- the VTK side, built after the window shows -----------------------------------------

    @property
    def plotter(self) -> Any:
        """The pyvistaqt QtInteractor (built now if it is not yet)."""
        if self._plotter is None:
            self._build()
        return self._plotter

    @property
    def is_built(self) -> bool:
        """Whether the 3D view exists (else a placeholder stands in its place)."""
        return self._plotter is not None

    def _build(self) -> None:
        """Make the QtInteractor in the placeholder's place (GUI thread; imports VTK if not yet)."""
        if self._plotter is not None or self._closed:
            return
        import pyvista as pv
        from pyvistaqt import QtInteractor

        plotter = QtInteractor(self, auto_update=False, multi_samples=self.config.multi_samples)
        plotter.clear_events_for_key("q")  # pyvista's "q" closes the plotter inside the window
        plotter.set_background(self.config.background)
        plotter.setAcceptDrops(False)  # drops go to the window, not pyvistaqt's loader
        if self.config.parallel_projection:
            plotter.renderer.GetActiveCamera().ParallelProjectionOn()
        for s in self._slots.values():
            s.data = pv.PolyData()
        self._column.replaceWidget(self.placeholder, plotter.interactor)
        self.placeholder.hide()
        self._plotter = plotter
        self.reset_camera()
        self.built.emit()

    def showEvent(self, event) -> None:
        super().showEvent(event)
        if self._importing is None and self._plotter is None:
            # the window is painted first; the view's modules load behind it
            self._importing = threading.Thread(target=self._import_then_signal, name="viewport-import", daemon=True)
            QTimer.singleShot(0, self, self._importing.start)
        elif not self._warmed:
            QTimer.singleShot(0, self, self._build_and_warm)

    def _import_then_signal(self) -> None:
        try:
            _import_vtk()
        finally:
            with contextlib.suppress(RuntimeError):  # the widget is gone already
                self._imported.emit()  # the build reports a failed import (on the GUI thread)

    def _build_and_warm(self) -> None:
        if self._closed or self._warmed:
            return
        self._build()
        self._warmed = True
        self._warm_up()

    def _warm_up(self) -> None:
        """Make the actors and compile their shaders while the window is idle, just shown.

        The first frame with a surface and an outline compiles VTK's shaders (20-30 ms in
        software GL); done here, it does not add to the turn that shows the first shape.
        A speck (a tiny tetrahedron) is drawn once, then the slots are emptied again.
        """
        if self._closed:
            return
        import pyvista as pv

        # a closed speck (a tetrahedron), so that its silhouette has lines and their shader is compiled too
        points = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], np.float32) * 1e-3
        speck = pv.PolyData(points, np.array([3, 0, 2, 1, 3, 0, 1, 3, 3, 0, 3, 2, 3, 1, 2, 3], dtype=np.int64))
        warmed = []
        for name, s in self._slots.items():
            if s.surface is None:
                s.data.copy_from(speck)
                if name == "result" and self.config.smooth_result:  # the shader variant with normals
                    s.data.point_data["Normals"] = np.tile(np.array([0, 0, 1], np.float32), (4, 1))
                    s.data.GetPointData().SetActiveNormals("Normals")
                self._make_actors(name, s)
                warmed.append(s)
        if not warmed:
            return
        self.plotter.render()
        for s in warmed:
            if s.mesh is None:
                s.data.copy_from(_empty_polydata())
                s.visible = False
        self._place()
        self.request_render()  # else the speck's frame stays on screen: a stray dot in the empty view

    # --- content -------------------------------------------------------------------------

    def show_mesh(self, slot: str, mesh, label: str | None = None, outline: bool = True, closed: bool | None = None) -> None:
        """Show a trimesh in ``slot`` ("input" or "result"); an empty mesh hides the slot.

        ``closed``: the mesh is closed and wound outward (a marching-cubes surface), so its
        back faces can be culled; by default True for the result slot (decoded shapes),
        False for the input (a file's mesh may be open or wound either way).
        """
        if self._closed:
            return
        self._build()
        s = self._slots[slot]
        s.mesh = mesh
        s.changed = None  # a new mesh: its difference colours come later, if at all
        if slot == "result":
            self._slots["input"].changed = None  # what the input lost was against the result shown before
        empty = mesh is None or len(mesh.faces) == 0
        if empty:
            s.data.copy_from(_empty_polydata())
            s.bounds = None
        else:
            from app.frames import to_polydata

            s.data.copy_from(to_polydata(mesh, normals=slot == "result" and self.config.smooth_result))
            s.bounds = _bounds(mesh)
        if s.surface is None and not empty:
            self._make_actors(slot, s)
        if s.surface is not None:
            cull = self.config.cull_closed and (slot == "result" if closed is None else bool(closed))
            s.surface.GetProperty().SetBackfaceCulling(cull)
        s.visible = not empty
        self._colour()
        self._reserved.discard(slot)
        if label is not None:
            self._labels[slot] = label
        if slot == "result":
            self._outline_result = outline
        self._place()
        self.revision += 1
        self.request_render()
        if slot == "result":
            self._want_difference()

    def _want_difference(self) -> None:
        result, source = self._slots["result"], self._slots["input"]
        if self.difference and self._outline_result and result.visible and source.mesh is not None and len(source.mesh.faces):
            self.differenceWanted.emit(source.mesh, result.mesh)

    def _make_actors(self, slot: str, s: _Slot) -> None:
        """The slot's surface and silhouette actors, added without a render (pyvista's
        ``add_silhouette`` renders at once: 40-70 ms for a 30k-face mesh in software GL)."""
        import pyvista as pv
        from vtkmodules.vtkFiltersHybrid import vtkPolyDataSilhouette

        colour = self.config.input_colour if slot == "input" else self.config.result_colour
        s.surface = self.plotter.add_mesh(
            s.data, color=colour, specular=self.config.specular, reset_camera=False, name=f"{slot}-surface", render=False
        )
        # Gouraud: smooth where the data has normals (results); VTK falls back to facet normals where not
        self._shade(s)
        silhouette = vtkPolyDataSilhouette()
        silhouette.SetInputData(s.data)
        silhouette.SetCamera(self.plotter.renderer.camera)
        silhouette.SetEnableFeatureAngle(False)
        mapper = pv.DataSetMapper()
        mapper.SetInputConnection(silhouette.GetOutputPort())
        s.outline, _prop = self.plotter.add_actor(mapper, reset_camera=False, name=f"{slot}-outline", render=False)
        prop = s.outline.GetProperty()
        prop.SetColor(*(c / 255.0 for c in self.config.outline_colour))
        prop.SetLineWidth(self.config.outline_width)

    def request_render(self) -> None:
        """Render once when the event loop is next free, however many changes come before."""
        if self._render_held:
            self._render_dirty = True
        elif not self._render_queued and not self._closed and self._plotter is not None:
            self._render_queued = True
            QTimer.singleShot(0, self._render)

    def hold_render(self, held: bool) -> None:
        """While held, changes are not drawn by themselves (a staged update draws with
        :meth:`render_now` when it wants); releasing draws what is still undrawn."""
        self._render_held = bool(held)
        if not held and self._render_dirty:
            self.request_render()

    def _render(self) -> None:
        self._render_queued = False
        if not self._closed and not self._render_held and self._plotter is not None:
            self._render_dirty = False
            self._draw()

    def _draw(self) -> None:
        """Render; in linked views the input's half only when something it shows changed (app.twin_view)."""
        self.twin.draw(self._plotter, self._input_parts())

    def _input_parts(self) -> list[Any]:
        """The input's data, actors, their properties and mappers: what its half shows."""
        s = self._slots["input"]
        parts: list[Any] = [s.data]
        for actor in (s.surface, s.outline):
            if actor is not None:
                parts += [actor, actor.GetProperty(), actor.GetMapper()]
        return parts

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

    def _view_axes(self) -> tuple[np.ndarray, np.ndarray]:
        """The chosen standard view's eye offset from the focus and its view-up."""
        preset = STANDARD_VIEWS[self.view]
        eye, up = (self.config.camera_direction, (0.0, 1.0, 0.0)) if preset is None else preset
        return np.asarray(eye, float), np.asarray(up, float)

    def _offsets(self, both: bool) -> dict[str, np.ndarray]:
        """Where the two shapes sit side by side: apart along the screen's horizontal axis for the
        view chosen, by as much as two unit cubes take there, so no shape of the cube overlaps
        the other on screen, however long or wide (a car seen three-quarter used to)."""
        if not both or self.linked:  # linked views: each shape in its own view, in place
            return {name: np.zeros(3) for name in SLOTS}
        eye, up = self._view_axes()
        right = np.cross(up, eye)
        right /= np.linalg.norm(right)
        gap = float(np.abs(right).sum()) + self.config.gap  # the cube's width across the screen, and a margin
        return {"input": -gap / 2 * right, "result": gap / 2 * right}

    def set_ghost(self, on: bool) -> None:
        """With the shapes not side by side: the input drawn faintly where the result is (True)."""
        self.ghost = bool(on)
        self._place()
        self.request_render()

    def _place(self) -> None:
        outline_result = self._outline_result  # previews go without their outline (cheaper)
        on_stage = {name for name, s in self._slots.items() if s.visible} | self._reserved
        both = self._side_by_side and on_stage >= {"input", "result"}
        result_shown = self._slots["result"].visible
        ghosted = not self._side_by_side and self.ghost and result_shown
        offsets = self._offsets(both)
        self._split(both and self.linked)
        for name, s in self._slots.items():
            if s.surface is None:
                continue
            shown = s.visible and (name == "result" or self._side_by_side or ghosted or not result_shown)
            s.surface.SetVisibility(shown)
            s.outline.SetVisibility(shown and (outline_result or name == "input") and not (ghosted and name == "input"))
            if name == "input":
                s.surface.GetProperty().SetOpacity(self.config.ghost_opacity if ghosted else 1.0)
            for actor in (s.surface, s.outline):
                actor.SetPosition(*offsets[name])
        self._update_labels(both)

    def set_linked(self, on: bool) -> None:
        """Side by side in two linked views, one camera (True), or apart in one scene (False)."""
        self.linked = bool(on)
        self._place()
        self.reset_camera()

    @property
    def twin_shown(self) -> bool:
        """Whether the view is split in two linked halves now."""
        return self._plotter is not None and self.twin.shown(self._plotter.ren_win)

    def _split(self, twin: bool) -> None:
        """Put the input in the left half's renderer (twin) or back into the one scene."""
        s = self._slots["input"]
        if s.surface is not None:
            self.twin.split(self.plotter, (s.surface, s.outline), twin)

    def set_difference(self, on: bool) -> None:
        """Colour what changed (on the next settled result's difference, :meth:`set_changed`)."""
        self.difference = bool(on)
        self._colour()
        self.request_render()
        if self.difference and self._slots["result"].changed is None:
            self._want_difference()

    def set_changed(self, result_mesh: Any, added: np.ndarray, removed: np.ndarray) -> bool:
        """The difference of ``result_mesh`` (if it is still the one shown): ``added`` marks its vertices
        far from the input's surface, ``removed`` the input's vertices far from its surface."""
        result, source = self._slots["result"], self._slots["input"]
        if result.mesh is not result_mesh or source.mesh is None:
            return False
        if len(added) != len(result.mesh.vertices) or len(removed) != len(source.mesh.vertices):
            return False
        result.changed, source.changed = np.asarray(added, bool), np.asarray(removed, bool)
        self._colour()
        self.request_render()
        return True

    def _colour(self) -> None:
        """Per-vertex difference colours on the slots that have them (when on), else plain colours."""
        for name, s in self._slots.items():
            if s.surface is None:
                continue
            mapper = s.surface.GetMapper()
            if not (self.difference and s.changed is not None and s.visible):
                mapper.SetScalarVisibility(False)
                continue
            base = self.config.input_colour if name == "input" else self.config.result_colour
            mark = self.config.removed_colour if name == "input" else self.config.added_colour
            colours = np.tile(np.array(base, np.uint8), (len(s.changed), 1))
            colours[s.changed] = mark
            s.data.point_data["difference"] = colours
            mapper.SetScalarVisibility(True)
            mapper.SetColorModeToDirectScalars()
            mapper.SetScalarModeToUsePointFieldData()
            mapper.SelectColorArray("difference")

    def changed(self, slot: str) -> np.ndarray | None:
        """The vertices of ``slot``'s mesh coloured as changed (None: no difference shown there)."""
        s = self._slots[slot]
        return s.changed if self.difference else None

    def _update_labels(self, both: bool) -> None:
        left = self._labels["input"] if (both or not self._slots["result"].visible) else ""
        labels = (left, self._labels["result"])
        if labels != self._shown_labels:
            self._shown_labels = labels
            left_label, right_label = self.caption_labels
            left_label.setText(labels[0])
            left_label.setVisible(bool(labels[0]))
            right_label.setText(labels[1])

    def labels(self) -> tuple[str, str]:
        """The (left, right) captions on the view."""
        return self._shown_labels or ("", "")

    # --- camera and pictures ---------------------------------------------------------------

    def shown_bounds(self, coming: dict | None = None) -> np.ndarray | None:
        """(2, 3) bounds of what is on stage, placed; ``coming`` (slot -> mesh) counts meshes about to be shown."""
        placed: dict[str, np.ndarray | None] = {name: s.bounds for name, s in self._slots.items() if s.bounds is not None}
        for name, mesh in (coming or {}).items():
            placed[name] = _bounds(mesh) if mesh is not None and len(mesh.faces) else None
        slots = {name: box for name, box in placed.items() if box is not None}
        both = self._side_by_side and "input" in slots and "result" in slots
        boxes = []
        for name, box in slots.items():
            if name == "input" and not (self._side_by_side or "result" not in slots):
                continue
            boxes.append(np.asarray(box, float) + self._offsets(both)[name])
        if not boxes:
            return None
        return np.stack([np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)])

    def reset_camera(self, coming: dict | None = None) -> None:
        """Frame both shapes from the canonical three-quarter view (y up).

        The framing comes from the meshes' own bounds (``coming``: slot -> mesh about to be
        shown, framed already), not from VTK's visible-prop bounds: those update the
        camera-dependent silhouettes first, which costs as much as a render.
        """
        if self._closed or self._plotter is None:  # the build frames the view when it comes
            return
        bounds = self.shown_bounds(coming)
        self._reserved |= {name for name, mesh in (coming or {}).items() if mesh is not None and len(mesh.faces)}
        self._place()
        direction, up = self._view_axes()
        renderer = self.plotter.renderer
        if bounds is None:
            self.plotter.camera_position = [tuple(direction * 3.0), (0.0, 0.0, 0.0), tuple(up)]
            self.plotter.reset_camera(render=False)
        else:
            centre = bounds.mean(axis=0)
            camera = renderer.GetActiveCamera()
            camera.SetFocalPoint(*centre)
            camera.SetPosition(*(centre + direction * 3.0))
            camera.SetViewUp(*up)
            vtk_bounds = [float(v) for pair in zip(bounds[0], bounds[1], strict=True) for v in pair]
            renderer.ResetCamera(vtk_bounds)
            renderer.ResetCameraClippingRange(vtk_bounds)
            renderer.camera_set = True
        self.request_render()

    def set_view(self, name: str) -> None:
        """Frame both shapes from a standard view: front, side, top or three-quarter."""
        if name not in STANDARD_VIEWS:
            raise ValueError(f"unknown view {name!r}: choose one of {', '.join(STANDARD_VIEWS)}")
        self.view = name
        self.reset_camera()

    def set_shading(self, mode: str) -> None:
        """Smooth (vertex normals where the mesh has them), flat (one normal a face) or wireframe."""
        if mode not in SHADINGS:
            raise ValueError(f"unknown shading {mode!r}: choose one of {', '.join(SHADINGS)}")
        self.shading = mode
        for s in self._slots.values():
            if s.surface is not None:
                self._shade(s)
        self.request_render()

    def _shade(self, s: _Slot) -> None:
        prop = s.surface.GetProperty()
        if self.shading == "wireframe":
            prop.SetRepresentationToWireframe()
        else:
            prop.SetRepresentationToSurface()
        if self.shading == "flat":
            prop.SetInterpolationToFlat()
        else:
            prop.SetInterpolationToGouraud()

    def render_now(self) -> None:
        """Draw at once (a step of a staged update that wants its own event-loop turn)."""
        if not self._closed and self._plotter is not None:
            self._render_dirty = False
            self._draw()

    def screenshot(self) -> np.ndarray:
        """The 3D view as an (H, W, 3) uint8 picture (rendered now)."""
        return np.asarray(self.plotter.screenshot(return_img=True))

    def close(self) -> bool:
        """Release VTK, then close the widget; safe to call more than once."""
        if not self._closed:
            self._closed = True
            if self._plotter is not None:
                self._plotter.close()
        return super().close()

    @property
    def warmed_up(self) -> bool:
        """Whether both slots' actors exist (made by the idle warm-up or the first shapes)."""
        return all(s.surface is not None for s in self._slots.values())

    @property
    def closed(self) -> bool:
        return self._closed


def _bounds(mesh) -> np.ndarray:
    vertices = np.asarray(mesh.vertices)
    return np.stack([vertices.min(axis=0), vertices.max(axis=0)])


def _empty_polydata() -> Any:
    import pyvista as pv

    return pv.PolyData()
