"""What the window writes and reads: sessions (save, open, autosave, the crash marker and the
offer to restore after a crash) and exports (the shape, the sketch, a picture of the 3D view).

:class:`WindowFiles` works for :class:`app.main_window.MainWindow`, which keeps the public
methods (``save_session``, ``export_shape``, ...) and passes them here. Every write runs on
the controller's file queue (or, for the autosave, its own thread), so a slow disk never
stalls the window or waits behind the engine.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from PySide6.QtCore import Qt
from PySide6.QtGui import QGuiApplication, QImage
from PySide6.QtWidgets import QFileDialog, QMenu, QMessageBox

from app.errors import UserError
from app.export import (
    MESH_EXPORT_FILTER,
    SKETCH_EXPORT_FILTER,
    SKETCH_EXPORT_PX,
    check_sketch_path,
    export_shape,
    export_sketch,
    suggested_name,
    with_suffix_from_filter,
)
from app.jobs import print_sketch
from app.session import (
    SESSION_SUFFIX,
    Autosaver,
    RunMarker,
    SessionState,
    keep_last_session,
    load_session,
    save_session,
)
from core.explore.contract import DirectionSpec
from core.shapes import CATEGORIES, Shape
from core.shapes.mesh import file_transform

if TYPE_CHECKING:
    import trimesh

    from app.main_window import MainWindow

SESSION_FILTER = f"CLIPXPlore session (*{SESSION_SUFFIX})"


class WindowFiles:
    """The window's sessions and exports; starts the crash marker and the autosave."""

    def __init__(self, window: MainWindow) -> None:
        self.w = window
        self.session_path: Path | None = None
        self._clean: dict | None = None  # the session as last saved or restored (JSON)
        self._saving: dict[Path, dict] = {}  # session files being written: what each will hold
        self.restore_prompt: QMessageBox | None = None
        self.marker = RunMarker(window.data_dir)
        self.marker.mark_running()
        try:  # before this run's first autosave replaces it
            self.last_session = keep_last_session(window.data_dir)
        except OSError:
            self.last_session = None
        self.autosaver = Autosaver(window.data_dir, self.session_state, window.config.autosave_ms, window)
        self.autosaver.failed.connect(lambda exc: window.reporter.report(exc, "Could not autosave", dialog=False))
        self.autosaver.start()

    def stop_autosave(self) -> None:
        """Write the last autosave (the window closes) and stop."""
        self.autosaver.save_now(wait=True)
        self.autosaver.stop()

    def mark_clean_exit(self) -> None:
        self.marker.mark_clean_exit()
        if self.restore_prompt is not None:
            self.restore_prompt.close()

    # --- sessions ------------------------------------------------------------------------

    def session_state(self) -> SessionState | None:
        """The current exploration as a session record (None before anything is explored)."""
        w, state = self.w, self.w.state
        if state.input is None:
            return None
        target, text_source = w.modes.text_pair()
        return SessionState(
            category=state.input.category,
            source=dict(state.input.source),
            mode=w.modes.mode(),
            attributes=w.modes.weights(),
            text_target=target,
            text_source=text_source,
            alpha=round(w.slider.alpha(), 6),
            picked_candidate=state.picked,
            n_candidates=w.strip.count(),
            sketch=w.canvas.sketch() if state.started is not None and w.canvas.is_edited() else None,
        )

    def has_unsaved_work(self) -> bool:
        """An edited sketch or a picked candidate that no session file holds yet."""
        w = self.w
        if w.state.started is None or not (w.canvas.is_edited() or w.state.picked is not None):
            return False
        state = self.session_state()
        return state is not None and state.to_json() != self._clean

    def save_session(self, path: str | Path | None = None) -> int | None:
        state = self.session_state()
        if state is None:
            self.w.reporter.report(
                UserError("there is nothing to save yet: explore a shape first"), "Nothing to save", dialog=False
            )
            return None
        if path is None:
            path = self.session_path
        if path is None:
            return self.save_session_as()
        target = Path(path)
        if target.suffix.lower() != SESSION_SUFFIX:
            target = target.with_suffix(SESSION_SUFFIX)
        self.session_path = target
        self.w.settings.set_folder("session", target)
        self._saving[target] = state.to_json()  # clean, and recent, once it is on disk (written)
        return self.w.controller.write("save-session", lambda: save_session(target, state), "Could not save the session")

    def save_session_as(self) -> int | None:
        path, _f = QFileDialog.getSaveFileName(self.w, "Save session", self.w.settings.folder("session"), SESSION_FILTER)
        return self.save_session(path) if path else None

    def open_session_dialog(self) -> None:
        path, _f = QFileDialog.getOpenFileName(
            self.w, "Open session", self.w.settings.folder("session"), f"{SESSION_FILTER};;All files (*)"
        )
        if path:
            self.open_session(path)

    def restore_last_session(self) -> bool:
        """File ▸ Restore Last Session: what the previous run was exploring when it closed."""
        if self.last_session is None or not self.last_session.is_file():
            self.w.reporter.report(UserError("there is no earlier session to restore"), "Nothing to restore", dialog=False)
            return False
        try:
            state = load_session(self.last_session)
        except UserError as exc:
            self.w.reporter.report(exc, "Could not restore the last session")
            return False
        self.restore_session(state)
        return True

    def open_session(self, path: str | Path) -> bool:
        path = Path(path)
        try:
            state = load_session(path)
        except UserError as exc:
            self.w.reporter.report(exc, "Could not open the session")
            return False
        self.session_path = path
        self.w.settings.set_folder("session", path)
        self.w.settings.add_recent_session(path)
        self.restore_session(state)
        return True

    def fill_recent_menu(self, menu: QMenu) -> None:
        """File ▸ Recent sessions: the files saved or opened lately, newest first."""
        menu.clear()
        recent = self.w.settings.recent_sessions()
        for path in recent:
            action = menu.addAction(path.name)
            action.setToolTip(str(path))
            action.triggered.connect(lambda _checked=False, p=path: self.open_session(p))
        if not recent:
            menu.addAction("(none yet)").setEnabled(False)

    # --- restore -------------------------------------------------------------------------

    def restore_session(self, state: SessionState) -> None:
        """The input is re-fitted; prompts, sketch and α follow once its start is shown (:meth:`apply_restore`)."""
        w, source = self.w, state.source
        try:
            if state.category in CATEGORIES:
                w.browser.set_category(state.category)
                w.load_demos(state.category)
            if source["kind"] == "shape":
                w.explore_shape(Shape.from_json(source["shape"]), restore=state)
            else:
                w.open_mesh(source["path"], up=source.get("up", "y"), category=state.category, restore=state)
        except Exception as exc:  # a damaged record: say so, keep the window as it is
            w.reporter.report(exc, "Could not restore the session")

    def apply_restore(self, state: SessionState) -> None:
        """A restored session's prompts, sketch, mode and α, on the start just shown."""
        w = self.w
        w.modes.set_weights({k: v for k, v in state.attributes.items() if k in w.modes.attribute_names()})
        w.modes.set_text(state.text_target, state.text_source or w.modes.source_edit.text())
        w.strip.set_count(state.n_candidates)
        if state.sketch is not None and not np.array_equal(state.sketch, w.canvas.original()):
            w.canvas.set_edited(state.sketch)
        w.modes.set_mode(state.mode)
        w.explore.apply_mode_range(state.mode, reset_alpha=False)
        w.slider.set_alpha(state.alpha)
        spec: DirectionSpec | None
        if state.mode == "sketch":
            spec = DirectionSpec("sketch", sketch=w.canvas.sketch()) if w.canvas.is_edited() else None
        else:
            spec = w.modes.spec()
        w.state.restore_pick = state.picked_candidate if spec is not None else None
        w.explore.request_direction(spec, explicit=False)
        self._clean = state.to_json()  # what a session file already holds is no unsaved work

    def offer_restore(self) -> None:
        """The last run crashed: offer its autosave back (a non-modal question)."""
        w = self.w
        try:
            state = self.autosaver.load()
        except UserError as exc:
            w.reporter.report(exc, "The last autosave cannot be restored", dialog=False)
            return
        if state is None:
            return
        box = QMessageBox(
            QMessageBox.Icon.Question,
            "Restore the last session?",
            "CLIPXPlore did not close properly last time. Restore what you were exploring?",
            QMessageBox.StandardButton.Yes | QMessageBox.StandardButton.No,
            w,
        )
        box.setObjectName("restorePrompt")
        box.setWindowModality(Qt.WindowModality.NonModal)
        box.setAttribute(Qt.WidgetAttribute.WA_DeleteOnClose, True)

        def answered(_result: int) -> None:
            self.restore_prompt = None
            if box.standardButton(box.clickedButton()) == QMessageBox.StandardButton.Yes:
                self.restore_session(state)

        box.finished.connect(answered)
        self.restore_prompt = box
        box.show()
        w.restoreOffered.emit()

    # --- exports -------------------------------------------------------------------------

    def suggested_export(self, suffix: str) -> str:
        """The export dialog's proposal: the export folder and a name from the shape and the edit."""
        state = self.w.state
        if state.input is None:
            return self.w.settings.folder("export")
        name = suggested_name(state.input.category, state.input.source, state.spec, self.w.slider.alpha(), suffix)
        return str(Path(self.w.settings.folder("export")) / name)

    def export_shape_dialog(self) -> None:
        path, selected = QFileDialog.getSaveFileName(self.w, "Export shape", self.suggested_export("obj"), MESH_EXPORT_FILTER)
        if path:
            self.export_shape(with_suffix_from_filter(path, selected, "obj"))

    def export_shape(self, path: str | Path) -> int | None:
        mesh, target = self.w.state.mesh, Path(path)
        if mesh is None:
            self.w.reporter.report(UserError("there is no shape to export yet: explore a shape first"), "Nothing to export")
            return None
        started = self.w.state.started
        units = started is not None and self.w.file_units_action.isChecked()  # the input file's axes and units
        to_file = file_transform(started.start.input_mesh) if started is not None and units else None
        self.w.settings.set_folder("export", target)
        doing = f"Could not export {target.name}"

        def write(shape: trimesh.Trimesh) -> Path:
            if to_file is not None:
                shape = shape.copy()
                shape.apply_transform(to_file)
            return export_shape(shape, target)

        if self.w.state.direction is not None:  # the exact shape at the α on screen, never a blended frame
            return self.w.controller.write_exact(self.w.state.alpha, write, doing)
        return self.w.controller.write("export", lambda: write(mesh), doing)

    def export_sketch_dialog(self) -> None:
        proposal = self.suggested_export("png")
        path, selected = QFileDialog.getSaveFileName(self.w, "Export sketch", proposal, SKETCH_EXPORT_FILTER)
        if path:
            self.export_sketch(with_suffix_from_filter(path, selected, "png"))

    def export_sketch(self, path: str | Path) -> int | None:
        """Write the edited sketch at :data:`SKETCH_EXPORT_PX` px, as PNG or SVG (from the extension)."""
        try:
            target = check_sketch_path(path)
        except UserError as exc:
            self.w.reporter.report(exc, "Could not save the sketch")
            return None
        canvas, started = self.w.canvas, self.w.state.started
        sketch, edits = canvas.sketch(), canvas.edits()
        self.w.settings.set_folder("export", target)

        def job() -> Path:
            return export_sketch(print_sketch(started, edits, sketch, SKETCH_EXPORT_PX), target)

        return self.w.controller.write("export-sketch", job, f"Could not save {target.name}")

    def written(self, path: Path) -> None:
        saved = self._saving.pop(Path(path), None)
        if saved is not None:  # a session file: what it holds is no unsaved work any more
            self._clean = saved
            self.w.settings.add_recent_session(path)
        self.w.statusBar().showMessage(f"Saved {path}", self.w.config.status_ms)
        self.w.fileWritten.emit(str(path))

    def copy_view_to_clipboard(self) -> None:
        """Put a picture of the 3D view on the clipboard."""
        image = np.ascontiguousarray(self.w.viewport.screenshot(), dtype=np.uint8)
        h, width = image.shape[:2]
        qimage = QImage(image.data, width, h, 3 * width, QImage.Format.Format_RGB888).copy()
        QGuiApplication.clipboard().setImage(qimage)
        self.w.statusBar().showMessage("3D view copied to the clipboard.", self.w.config.status_ms)
