"""The CLIPXPlore window: browser, sketch canvas, 3D viewport, modes, alpha slider, candidates.

The window lays the widgets out, wires them and shows what comes back. It never calls the
engine itself: :class:`app.controller.Controller` posts every ``core.explore`` call as a job
(:mod:`app.jobs`) to one serial worker and hands back, as signals, only the results that are
still current (:class:`app.state.ExplorationState` keeps one version number for that), so
the view always settles on the latest request. Beside it: :mod:`app.actions` (actions,
menus, shortcuts), :mod:`app.explore_view` (direction, mesh and candidate requests and their
results), :mod:`app.start_display` (a start's progress and staged display) and
:mod:`app.window_files` (sessions, autosave, exports).

The engine comes in through ``explorer_factory(category) -> Explorer``; :func:`app.launcher.run_window`
passes :func:`app.engine.engine_factory` (``core.explore.load_explorer``), tests pass a stand-in.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from PySide6.QtCore import QMimeData, QSettings, Qt, QTimer, Signal
from PySide6.QtGui import QCloseEvent, QDragEnterEvent, QDropEvent, QResizeEvent
from PySide6.QtWidgets import (
    QDockWidget,
    QFileDialog,
    QLabel,
    QMainWindow,
    QMessageBox,
    QProgressBar,
    QPushButton,
    QSplitter,
    QStackedWidget,
    QToolBar,
    QVBoxLayout,
    QWidget,
)

from app import actions, jobs
from app.browser import BrowserConfig, ShapeBrowser, mesh_file_filter
from app.candidates import CandidateStrip, StripConfig
from app.canvas import CanvasConfig, SketchCanvas
from app.confidence import ConfidenceLabel
from app.controller import Controller
from app.engine import engine_factory, engine_threads
from app.errors import ErrorReporter
from app.explore_view import ExploreView
from app.jobs import ExplorerFactory
from app.memory import freeze_long_lived, release_frozen
from app.modes import ModeConfig, ModePanel
from app.session import SESSION_SUFFIX, SessionState, default_data_dir
from app.settings import DEFAULT_UP_AXIS, AppSettings
from app.slider import AlphaSlider, SliderConfig
from app.start_display import StartDisplay
from app.viewport import Viewport, ViewportConfig
from app.welcome import WelcomePanel
from app.window_files import WindowFiles
from core.explore.contract import DirectionSpec
from core.shapes import CATEGORIES, Shape
from core.shapes.facing import turned_mesh
from core.shapes.mesh import MESH_FORMATS
from core.vl.prompts import category_prompt

if TYPE_CHECKING:  # trimesh (and scipy with it) is imported where used: the window opens sooner
    import trimesh

__all__ = ["APP_NAME", "AppConfig", "MainWindow", "engine_factory", "engine_threads"]

APP_NAME = "CLIPXPlore"


@dataclass(frozen=True)
class AppConfig:
    """Sizes and timings of the window (defaults for the desktop; tests shrink some)."""

    demo_count: int = 24
    autosave_ms: int = 5000
    status_ms: int = 8000
    window_size: tuple[int, int] = (1440, 900)
    dock_widths: tuple[int, int] = (252, 290)  # shape browser, mode panel (the 3D view gets the rest)
    browser: BrowserConfig = field(default_factory=BrowserConfig)
    canvas: CanvasConfig = field(default_factory=CanvasConfig)
    viewport: ViewportConfig = field(default_factory=ViewportConfig)
    slider: SliderConfig = field(default_factory=SliderConfig)
    strip: StripConfig = field(default_factory=StripConfig)
    modes: ModeConfig = field(default_factory=ModeConfig)


class MainWindow(QMainWindow, actions.WindowActions):
    """The desktop app.

    Parameters
    ----------
    explorer_factory
        ``category -> Explorer`` (core/explore/api.md); called on the worker thread.
    settings
        Where to remember things; the user's QSettings when None.
    data_dir
        Folder for the autosave and the crash marker; QStandardPaths.AppDataLocation when None.
    config
        Sizes and timings.
    """

    startFinished = Signal(object)  # jobs.Started
    startFailed = Signal(object)  # Failure (or None when cancelled)
    demosShown = Signal(str)
    thumbnailsShown = Signal(str)  # every demo shape of the category has its picture
    directionShown = Signal(object)  # the Direction
    meshShown = Signal(str, float)  # resolution, alpha
    candidatesShown = Signal(int)
    fileWritten = Signal(str)
    restoreOffered = Signal()

    def __init__(
        self,
        explorer_factory: ExplorerFactory,
        settings: QSettings | None = None,
        data_dir: Path | str | None = None,
        config: AppConfig | None = None,
        parent: QWidget | None = None,
    ) -> None:
        super().__init__(parent)
        self.config = config or AppConfig()
        self.settings = AppSettings(settings)
        self.data_dir = Path(data_dir) if data_dir is not None else default_data_dir()
        self.data_dir.mkdir(parents=True, exist_ok=True)
        self.controller = Controller(explorer_factory, self.config.browser, self)
        self.state = self.controller.state  # what is explored (GUI thread only)
        self.cache, self.queue, self.io = self.controller.cache, self.controller.queue, self.controller.io
        self.help_dialog: QMessageBox | None = None
        self._other_facing: tuple[trimesh.Trimesh, int] | None = None  # the loaded mesh and the turn to offer
        self._pending_up: str | None = None  # an up axis picked with no mesh open: the next file's
        self.start_display = StartDisplay(self)
        self.explore = ExploreView(self)
        self._closed = False

        self.setWindowTitle(APP_NAME)
        self.setAcceptDrops(True)
        self._build_widgets()
        self._build_status_bar()
        self.reporter = ErrorReporter(self, self.statusBar())
        self.files = WindowFiles(self)  # the crash marker, the autosave, sessions and exports
        actions.build_actions(self)
        actions.build_menus(self)
        self._connect()
        self.set_explore_enabled(False)
        self._restore_window()

        last = self.settings.last_category
        self.browser.set_category(last if last in CATEGORIES else "chair")
        self.load_demos(self.browser.category())
        if self.files.marker.previous_run_crashed:
            QTimer.singleShot(0, self.files.offer_restore)
        elif self.files.last_session is not None:
            self.statusBar().showMessage("Your last session is kept: File ▸ Restore last session brings it back.")
        self.welcome.set_restore_enabled(self.files.last_session is not None)

    # --- layout --------------------------------------------------------------------------

    def _dock(self, title: str, name: str, widget: QWidget, area: Qt.DockWidgetArea) -> QDockWidget:
        dock = QDockWidget(title, self)
        dock.setObjectName(name)
        dock.setWidget(widget)
        dock.setFeatures(QDockWidget.DockWidgetFeature.DockWidgetMovable | QDockWidget.DockWidgetFeature.DockWidgetFloatable)
        self.addDockWidget(area, dock)
        return dock

    def _build_widgets(self) -> None:
        cfg = self.config
        self.browser = ShapeBrowser(cfg.browser)
        browser_dock = self._dock("Shapes", "browserDock", self.browser, Qt.DockWidgetArea.LeftDockWidgetArea)
        self.modes = ModePanel(cfg.modes)
        modes_dock = self._dock("Explore by", "modesDock", self.modes, Qt.DockWidgetArea.RightDockWidgetArea)

        self.canvas = SketchCanvas(cfg.canvas)
        self.canvas.setObjectName("sketchCanvas")
        self.canvas_tools = QToolBar("Sketch tools")
        sketch_box = QWidget()
        sketch_layout = QVBoxLayout(sketch_box)
        sketch_layout.setContentsMargins(0, 0, 0, 0)
        sketch_layout.addWidget(self.canvas_tools)
        sketch_layout.addWidget(self.canvas, 1)

        self.viewport = Viewport(cfg.viewport)  # its 3D view is built just after the window shows
        self.welcome = WelcomePanel()
        self.sketch_side = QStackedWidget()  # the welcome until a shape is explored, then the sketch
        self.sketch_side.addWidget(self.welcome)
        self.sketch_side.addWidget(sketch_box)
        self.splitter = QSplitter(Qt.Orientation.Horizontal)
        self.splitter.addWidget(self.sketch_side)
        self.splitter.addWidget(self.viewport)
        self.splitter.setStretchFactor(0, 2)
        self.splitter.setStretchFactor(1, 3)

        self.slider = AlphaSlider(cfg.slider)
        self.strip = CandidateStrip(cfg.strip)
        central = QWidget()
        layout = QVBoxLayout(central)
        layout.setContentsMargins(4, 4, 4, 4)
        layout.addWidget(self.splitter, 1)
        layout.addWidget(self.slider)
        layout.addWidget(self.strip)
        self.setCentralWidget(central)
        self.resize(*cfg.window_size)
        self._docks = [browser_dock, modes_dock]
        self.resizeDocks(self._docks, list(cfg.dock_widths), Qt.Orientation.Horizontal)

    def _build_status_bar(self) -> None:
        bar = self.statusBar()
        self.busy_label = QLabel("")
        self.progress = QProgressBar()
        self.progress.setMaximumWidth(220)
        self.progress.setVisible(False)
        self.cancel_button = QPushButton("Cancel")
        self.cancel_button.setObjectName("cancelStart")
        self.cancel_button.setVisible(False)
        self.cancel_button.clicked.connect(self.cancel_start)
        self.confidence_label = ConfidenceLabel()
        for w in (self.confidence_label, self.busy_label, self.progress, self.cancel_button):
            bar.addPermanentWidget(w)

    def _connect(self) -> None:
        self.browser.categoryChanged.connect(self._category_changed)
        self.welcome.demoRequested.connect(self.explore_first_demo)
        self.welcome.openRequested.connect(self.open_mesh_dialog)
        self.welcome.restoreRequested.connect(self.files.restore_last_session)
        self.browser.shapeChosen.connect(self.explore_shape)
        self.browser.openMeshRequested.connect(self.open_mesh_dialog)
        self.browser.up_box.currentIndexChanged.connect(lambda _i: self._up_axis_chosen(self.browser.up_axis()))
        x = self.explore
        self.modes.modeChanged.connect(x.mode_changed)
        self.modes.attributesChanged.connect(lambda _w: x.inputs_changed(explicit=True))
        self.modes.textRequested.connect(lambda _t, _s: x.request_text())
        self.modes.sketchRequested.connect(lambda: x.request_sketch(explicit=True))
        self.modes.autoAlphaRequested.connect(x.request_auto_alpha)
        self.canvas.liveSketch.connect(x.live_sketch)
        self.canvas.strokeDrawn.connect(x.stroke_drawn)
        self.slider.previewRequested.connect(lambda a: x.slider_moved(a, "preview"))
        self.slider.finalRequested.connect(lambda a: x.slider_moved(a, "final"))
        self.strip.requested.connect(x.request_candidates)
        self.strip.candidatePicked.connect(x.pick_candidate)
        c = self.controller
        self.viewport.differenceWanted.connect(c.request_difference)
        c.compared.connect(x.compared)
        c.failed.connect(lambda error, doing, details, dialog: self.reporter.report(error, doing, details, dialog=dialog))
        c.settled.connect(x.settled)
        c.busyChanged.connect(lambda busy: self.busy_label.setText("working…" if busy else ""))
        c.demosReady.connect(self._on_demos)
        c.engineLoaded.connect(self._on_engine_loaded)
        c.demosFailed.connect(lambda category: self.browser.set_message(f"The {category} model is not available."))
        c.thumbnailsReady.connect(lambda t: self.browser.set_thumbnails(t.start, t.images))
        c.thumbnailsDone.connect(self.thumbnailsShown.emit)
        c.meshLoaded.connect(self._on_mesh_loaded)
        c.progressed.connect(self.start_display.progressed)
        c.sketchPreviewed.connect(self.start_display.preview_sketch)
        c.inputPreviewed.connect(self.start_display.preview_mesh)
        self.viewport.built.connect(self.start_display.view_built)
        c.started.connect(self.start_display.show)
        c.startFitted.connect(self.start_display.fitted)
        c.startFailed.connect(self.start_display.failed)
        c.explored.connect(x.explored)
        c.directionLost.connect(x.show_reconstruction)
        c.meshReady.connect(lambda m: x.show_result(m.mesh, m.alpha, m.resolution))
        c.exactFrameReady.connect(x.exact_frame_ready)
        c.candidatesReady.connect(x.candidates_ready)
        c.written.connect(self.files.written)

    def set_explore_enabled(self, on: bool) -> None:
        for w in (self.modes, self.slider, self.strip, self.canvas, self.canvas_tools):
            w.setEnabled(on)
        for a in (
            self.export_action,
            self.export_sketch_action,
            self.save_session_action,
            self.save_session_as_action,
            self.candidates_action,
        ):
            a.setEnabled(on)

    def set_tool(self, tool: str) -> None:
        """The sketch's pen or eraser."""
        self.canvas.set_tool(tool)
        self.pen_action.setChecked(tool == "pen")
        self.eraser_action.setChecked(tool == "eraser")

    def wait_idle(self, msecs: int = 10_000) -> bool:
        """Block until both queues are empty (tests and shutdown; never in a slot)."""
        return self.controller.wait_idle(msecs)

    # --- browsing ------------------------------------------------------------------------

    def load_demos(self, category: str) -> None:
        """List the category's demo shapes (their thumbnails follow in groups)."""
        self.browser.set_loading(category)
        self.controller.load_demos(category, self.config.demo_count)

    def _on_demos(self, demos: jobs.Demos) -> None:
        if not demos.engine_loaded and not self.statusBar().currentMessage():  # the engine loads next
            self.statusBar().showMessage(self._loading_message(demos.category))
        self.browser.set_shapes(demos.shapes, demos.thumbnails)
        self.welcome.set_demo_category(demos.category)
        self.settings.last_category = demos.category
        self.demosShown.emit(demos.category)

    @staticmethod
    def _loading_message(category: str) -> str:
        return f"Loading the {category} model…"

    def _on_engine_loaded(self, category: str) -> None:
        freeze_long_lived()  # the engine's objects live as long as the window: out of the collector's scans
        if self.statusBar().currentMessage() == self._loading_message(category):
            self.statusBar().clearMessage()

    def _category_changed(self, category: str) -> None:
        current = self.state.input
        refit = current is not None and current.source.get("kind") == "mesh" and current.category != category
        if refit and current is not None:
            name = Path(str(current.source.get("path", "the mesh"))).name
            question = f"Explore {name} as {category_prompt(category)}? Its fit starts again and this exploration is replaced."
            if not self.confirm("Change the category", question):
                self.browser.set_category(current.category)  # as it was, asking nothing more
                return
        self.load_demos(category)
        if refit and current is not None:
            self._begin_input(category, current.obj, current.source)  # a mesh can be explored as any category

    # --- inputs --------------------------------------------------------------------------

    def explore_shape(self, shape: Shape, restore: SessionState | None = None) -> None:
        """Explore a procedural shape (a demo, or a restored session's)."""
        if restore is None and not self.may_replace_work():
            return
        self._begin_input(shape.category, shape, {"kind": "shape", "shape": shape.to_json()}, restore)

    def show_welcome(self, on: bool) -> None:
        """The welcome's three buttons where the sketch goes (before any shape), or the sketch."""
        self.sketch_side.setCurrentIndex(0 if on else 1)

    def explore_first_demo(self) -> None:
        """The welcome's "Explore a demo": the browser's first shape, once the demos are listed."""
        shapes = self.browser.shapes()
        if not shapes:
            self.statusBar().showMessage("The demo shapes are still loading: a moment.", self.config.status_ms)
            return
        self.explore_shape(shapes[0])

    def may_replace_work(self) -> bool:
        """Whether a new input may replace what is explored now: yes when nothing unsaved would
        be lost (an edited sketch or a picked candidate since the last save), else the user says."""
        if not self.files.has_unsaved_work():
            return True
        return self.confirm(
            "Replace your work?",
            "Your edited sketch or picked candidate is not saved in a session. Replace it? (File ▸ Save session keeps it.)",
        )

    def open_mesh_dialog(self) -> None:
        path, _filter = QFileDialog.getOpenFileName(self, "Open mesh", self.settings.folder("mesh"), mesh_file_filter())
        if path:
            self.open_mesh(path)

    def open_mesh(
        self, path: str | Path, up: str | None = None, category: str | None = None, restore: SessionState | None = None
    ) -> int:
        """Load a mesh file on the worker, preset the category to the engine's guess, explore it.

        ``category`` skips the guess (a restored session knows it); ``restore`` is the session
        to apply once the mesh is fitted.
        """
        path = Path(path)
        if restore is None and not self.may_replace_work():
            return 0
        # per file: the axis asked for, else the one chosen for this file before, else one picked
        # in the box with no mesh open, else the guess; never the last file's
        pending, self._pending_up = self._pending_up, None
        chosen = self.settings.up_axis_for(path)
        if up is None and chosen is None and pending is not None:
            self.settings.set_up_axis_for(path, pending)  # the user's choice for this file
        up = up or chosen or pending or DEFAULT_UP_AXIS
        self.browser.set_up_axis(up, notify=False)
        self.settings.set_folder("mesh", path)
        self.statusBar().showMessage(f"Opening {path.name}…")
        return self.controller.load_mesh(path, up, self.browser.category(), category, restore)

    def _up_axis_chosen(self, axis: str) -> None:
        """The up box changed: for the open mesh, remember it for that file and open it again so;
        with none open, it is the next file's."""
        current = self.state.input
        if current is None or current.source.get("kind") != "mesh":
            self._pending_up = axis
            return
        path = Path(str(current.source["path"]))
        self.settings.set_up_axis_for(path, axis)
        if axis != DEFAULT_UP_AXIS and axis == current.source.get("up"):
            return  # already loaded that way
        self.open_mesh(path, up=axis, category=current.category)

    def _on_mesh_loaded(self, loaded: jobs.LoadedMesh, restore: SessionState | None) -> None:
        if loaded.category != self.browser.category():
            self.browser.set_category(loaded.category)
            self.load_demos(loaded.category)
        if len(loaded.guesses) > 1:
            p = loaded.guesses.get(loaded.category, 0.0)
            self.statusBar().showMessage(
                f"{loaded.path.name} looks like a {loaded.category} ({p:.0%}); pick another category if it is not.",
                self.config.status_ms,
            )
        source: dict[str, Any] = {"kind": "mesh", "path": str(loaded.path.resolve()), "up": loaded.up}
        mesh = loaded.mesh
        turns = restore.source.get("turns") if restore is not None else None
        if isinstance(turns, int) and 0 <= turns < 4:  # a facing the user chose (Try the other facing), kept
            mesh = turned_mesh(mesh, turns)
            mesh.metadata["facing_fixed"] = True
            source["turns"] = turns
        self._begin_input(loaded.category, mesh, source, restore)

    def _begin_input(
        self, category: str, obj: Shape | trimesh.Trimesh, source: dict[str, Any], restore: SessionState | None = None
    ) -> None:
        self.sketch_side.setCurrentIndex(1)  # the welcome gives way to the sketch
        self.strip.clear()
        self.set_explore_enabled(False)
        self.reporter.clear()
        self.confidence_label.set_confidence(None)
        self.start_display.running()
        self.controller.begin(category, obj, source, restore)

    def try_other_facing(self) -> None:
        """Start the loaded mesh again, turned the other way its layout allows (the engine's doubt)."""
        started, other = self.controller.state.started, self._other_facing
        inp = self.controller.state.input
        if started is None or other is None or inp is None:
            return
        original, k = other
        obj = turned_mesh(original, k)
        obj.metadata["facing_fixed"] = True
        self._other_facing = (original, int(started.start.turns))  # and back again
        self.statusBar().showMessage(f"Starting again turned {90 * k}°…")
        self._begin_input(started.category, obj, {**inp.source, "turns": k})

    def offer_other_facing(self, started: jobs.Started) -> None:
        """After a start: a mesh that could face another way gets View ▸ Try the other facing."""
        import trimesh

        doubt = started.start.fit.get("turn_doubt")
        obj = started.obj
        if isinstance(obj, trimesh.Trimesh) and not obj.metadata.get("facing_fixed"):
            self._other_facing = (obj, int(doubt)) if doubt is not None else None
        self.other_facing_action.setEnabled(self._other_facing is not None and isinstance(obj, trimesh.Trimesh))

    def confirm(self, title: str, question: str) -> bool:
        """Ask a yes-or-no question (tests replace this with an answer)."""
        answer = QMessageBox.question(self, title, question, QMessageBox.StandardButton.Yes | QMessageBox.StandardButton.Cancel)
        return answer == QMessageBox.StandardButton.Yes

    def cancel_start(self) -> None:
        """Stop the running start (the Cancel button)."""
        if self.controller.cancel_start():
            self.statusBar().showMessage("Cancelling…")

    # --- exploring (app.explore_view) -------------------------------------------------------

    def request_direction(self, spec: DirectionSpec | None, explicit: bool = True) -> int | None:
        """Ask for the direction of ``spec`` and the shape at the slider's alpha along it."""
        return self.explore.request_direction(spec, explicit)

    def request_candidates(self, n: int) -> int | None:
        """N shapes along the current trajectory, as thumbnails in the strip."""
        return self.explore.request_candidates(n)

    def request_auto_alpha(self) -> int | None:
        """Sketch mode: let the engine pick the candidate closest to the edited sketch."""
        return self.explore.request_auto_alpha()

    def pick_candidate(self, index: int) -> None:
        """Show candidate ``index`` and move the slider to its alpha; the full-resolution shape follows."""
        self.explore.pick_candidate(index)

    # --- sessions and exports (app.window_files) --------------------------------------------

    def session_state(self) -> SessionState | None:
        """The current exploration as a session record (None before anything is explored)."""
        return self.files.session_state()

    def autosave_now(self, wait: bool = True) -> bool:
        return self.files.autosaver.save_now(wait=wait)

    def save_session(self, path: str | Path | None = None) -> int | None:
        """Save to ``path`` (or the session's file, or ask); written on the file worker."""
        return self.files.save_session(path)

    def open_session(self, path: str | Path) -> bool:
        """Read a .clipx file and restore it; a bad file gives a plain error dialog."""
        return self.files.open_session(path)

    def restore_session(self, state: SessionState) -> None:
        """Bring a saved exploration back: the input is re-fitted, then prompts, sketch and α applied."""
        self.files.restore_session(state)

    @property
    def restore_prompt(self) -> QMessageBox | None:
        """The "restore the last session?" question, while it is open."""
        return self.files.restore_prompt

    def export_shape(self, path: str | Path) -> int | None:
        """Write the shape on screen to ``path`` (OBJ, PLY, STL or GLB by extension)."""
        return self.files.export_shape(path)

    def export_sketch(self, path: str | Path) -> int | None:
        return self.files.export_sketch(path)

    # --- window ---------------------------------------------------------------------------

    def _restore_window(self) -> None:
        geometry, state = self.settings.window_geometry(), self.settings.window_state()
        if geometry is not None:
            self.restoreGeometry(geometry)
        if state is not None:
            self.restoreState(state)

    def dragEnterEvent(self, event: QDragEnterEvent) -> None:
        if _dropped_file(event.mimeData()) is not None:
            event.acceptProposedAction()
        else:
            event.ignore()

    def dropEvent(self, event: QDropEvent) -> None:
        path = _dropped_file(event.mimeData())
        if path is None:
            event.ignore()
            return
        event.acceptProposedAction()
        if path.suffix.lower() == SESSION_SUFFIX:
            self.open_session(path)
        else:
            self.open_mesh(path)

    def resizeEvent(self, event: QResizeEvent) -> None:
        """Shrinking the window narrows the side panels; growing it again widens them back to their
        usual widths (Qt would give all the new room to the middle and leave them cramped)."""
        super().resizeEvent(event)
        old = event.oldSize()
        if old.isValid() and event.size().width() > old.width():
            QTimer.singleShot(0, self, self._widen_docks)

    def _widen_docks(self) -> None:
        widths = [max(d.width(), w) for d, w in zip(self._docks, self.config.dock_widths, strict=True)]
        if widths != [d.width() for d in self._docks]:
            self.resizeDocks(self._docks, widths, Qt.Orientation.Horizontal)

    def closeEvent(self, event: QCloseEvent) -> None:
        if not self._closed:
            self._closed = True
            self.settings.save_window(self.saveGeometry(), self.saveState())
            self.settings.sync()
            self.files.stop_autosave()  # the last autosave written
            self.controller.shutdown()
            self.files.mark_clean_exit()
            self.reporter.close_dialog()
            if self.help_dialog is not None:
                self.help_dialog.close()
            self.viewport.close()
            release_frozen()  # what the session froze is the collector's again
        super().closeEvent(event)


def _dropped_file(mime: QMimeData) -> Path | None:
    if not mime.hasUrls():
        return None
    for url in mime.urls():
        if url.isLocalFile():
            path = Path(url.toLocalFile())
            if path.suffix.lower().lstrip(".") in MESH_FORMATS or path.suffix.lower() == SESSION_SUFFIX:
                return path
    return None
