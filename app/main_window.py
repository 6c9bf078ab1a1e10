"""The CLIPXPlore window: browser, sketch canvas, 3D viewport, modes, alpha slider, candidates.

The window is the controller between the widgets and the engine. It never calls the
engine itself: every ``core.explore`` call is a job (:mod:`app.jobs`) posted to one
serial worker (:class:`app.workers.EngineQueue`), and results come back as queued
signals. Results that a newer request made stale (another input, another direction, a
later slider position) are dropped, so the view always settles on the latest request.

The engine comes in through ``explorer_factory(category) -> Explorer``; :func:`run`
passes ``core.explore.load_explorer``, tests pass a stand-in.
"""

from __future__ import annotations

import gc
import os
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from PySide6.QtCore import QSettings, Qt, QTimer, Signal
from PySide6.QtGui import (
    QAction,
    QCloseEvent,
    QDragEnterEvent,
    QDropEvent,
    QGuiApplication,
    QImage,
    QKeySequence,
)
from PySide6.QtWidgets import (
    QApplication,
    QDockWidget,
    QFileDialog,
    QInputDialog,
    QLabel,
    QMainWindow,
    QMessageBox,
    QProgressBar,
    QPushButton,
    QSplitter,
    QToolBar,
    QVBoxLayout,
    QWidget,
)

from app import jobs
from app.browser import BrowserConfig, ShapeBrowser, mesh_file_filter
from app.candidates import CandidateStrip, StripConfig
from app.canvas import CanvasConfig, SketchCanvas
from app.confidence import ConfidenceLabel
from app.errors import ErrorReporter, UserError
from app.export import (
    MESH_EXPORT_FILTER,
    SKETCH_EXPORT_FILTER,
    export_shape,
    export_sketch,
    with_suffix_from_filter,
)
from app.jobs import DirectionSpec, ExplorerCache
from app.modes import ModeConfig, ModePanel
from app.session import (
    SESSION_SUFFIX,
    Autosaver,
    RunMarker,
    SessionState,
    default_data_dir,
    load_session,
    save_session,
)
from app.settings import AppSettings, valid_vl_backend
from app.slider import AlphaSlider, SliderConfig
from app.viewport import Viewport, ViewportConfig
from app.workers import EngineQueue, Failure, ProgressRelay, next_ticket
from core.shapes import Shape
from core.shapes.mesh import MESH_FORMATS

APP_NAME = "CLIPXPlore"
# between the steps that show a finished start: long enough that the event loop runs
# everything else that is waiting (input, repaints, timers) before the next step starts
START_STEP_GAP_MS = 5
INPUT_CAPTION = "Input"
RECONSTRUCTION_CAPTION = "Reconstruction (α = 0)"
ExplorerFactory = Callable[[str], Any]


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


@dataclass
class _Pending:
    """What to do with a job's result when it comes back."""

    on_done: Callable[[Any, int], None]
    doing: str  # names the action in an error message
    generation: int | None  # the input it belongs to (None: any)
    dialog: bool = True
    on_error: Callable[[Failure, int], bool] | None = None  # True when handled


def _same_spec(a: DirectionSpec | None, b: DirectionSpec | None) -> bool:
    if a is None or b is None:
        return a is b
    if a != b:
        return False
    if a.mode != "sketch":
        return True
    return a.sketch is not None and b.sketch is not None and np.array_equal(a.sketch, b.sketch)


class MainWindow(QMainWindow):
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
        self.cache = ExplorerCache(explorer_factory)
        self.queue = EngineQueue(self)  # engine calls, one at a time
        self.io = EngineQueue(self)  # file writes, so a slow disk never waits on the engine
        self._pending: dict[int, _Pending] = {}
        self._demo_serial = 0  # bumps at every demo list shown: older thumbnails are dropped
        self._starting = False  # a start is running: thumbnails wait, so the start has both cores
        self._thumbs_waiting: tuple | None = None  # the thumbnail group to draw once the start is over
        for q in (self.queue, self.io):
            q.finished.connect(self._job_finished)
            q.failed.connect(self._job_failed)
            q.dropped.connect(self._job_dropped)
        self.queue.busyChanged.connect(self._busy_changed)

        # exploration state (GUI thread only)
        self._generation = 0
        self._started: jobs.Started | None = None
        self._input: tuple[str, Any, dict] | None = None  # category, Shape or mesh, session source record
        self._cancel: threading.Event | None = None
        self._relays: dict[int, ProgressRelay] = {}
        self._spec: DirectionSpec | None = None
        self._direction: Any = None
        self._direction_ticket = 0
        self._shown_ticket = 0
        self._current_mesh: Any = None
        self._current_alpha = 0.0
        self._candidates: list[Any] = []
        self._picked: int | None = None
        self._pending_restore: SessionState | None = None
        self._restore_pick: int | None = None
        self._session_path: Path | None = None
        self._closed = False
        self.restore_prompt: QMessageBox | None = None
        self.help_dialog: QMessageBox | None = None

        self.setWindowTitle(APP_NAME)
        self.setAcceptDrops(True)
        self._build_widgets()
        self._build_status_bar()
        self.reporter = ErrorReporter(self, self.statusBar())
        self._build_actions()
        self._build_menus()
        self._connect()
        self._set_explore_enabled(False)
        self._restore_window()

        self.marker = RunMarker(self.data_dir)
        self.marker.mark_running()
        self.autosaver = Autosaver(self.data_dir, self.session_state, self.config.autosave_ms, self)
        self.autosaver.failed.connect(lambda exc: self.reporter.report(exc, "Could not autosave", dialog=False))
        self.autosaver.start()

        self.browser.set_category(self.settings.last_category if self.settings.last_category in _categories() else "chair")
        self.browser.set_up_axis(self.settings.up_axis)
        self._load_demos(self.browser.category())
        if self.marker.previous_run_crashed:
            QTimer.singleShot(0, self._offer_restore)

    # --- layout --------------------------------------------------------------------------

    def _build_widgets(self) -> None:
        cfg = self.config
        self.browser = ShapeBrowser(cfg.browser)
        browser_dock = QDockWidget("Shapes", self)
        browser_dock.setObjectName("browserDock")
        browser_dock.setWidget(self.browser)
        browser_dock.setFeatures(QDockWidget.DockWidgetFeature.DockWidgetMovable | QDockWidget.DockWidgetFeature.DockWidgetFloatable)
        self.addDockWidget(Qt.DockWidgetArea.LeftDockWidgetArea, browser_dock)

        self.modes = ModePanel(cfg.modes)
        modes_dock = QDockWidget("Explore by", self)
        modes_dock.setObjectName("modesDock")
        modes_dock.setWidget(self.modes)
        modes_dock.setFeatures(browser_dock.features())
        self.addDockWidget(Qt.DockWidgetArea.RightDockWidgetArea, modes_dock)

        self.canvas = SketchCanvas(cfg.canvas)
        self.canvas.setObjectName("sketchCanvas")
        self.canvas_tools = QToolBar("Sketch tools")
        sketch_box = QWidget()
        sketch_layout = QVBoxLayout(sketch_box)
        sketch_layout.setContentsMargins(0, 0, 0, 0)
        sketch_layout.addWidget(self.canvas_tools)
        sketch_layout.addWidget(self.canvas, 1)

        self.viewport = Viewport(cfg.viewport)
        self.viewport.plotter.setAcceptDrops(False)  # drops go to the window, not pyvistaqt's loader
        self.splitter = QSplitter(Qt.Orientation.Horizontal)
        self.splitter.addWidget(sketch_box)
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
        self.resizeDocks([browser_dock, modes_dock], list(cfg.dock_widths), Qt.Orientation.Horizontal)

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
        bar.addPermanentWidget(self.confidence_label)
        bar.addPermanentWidget(self.busy_label)
        bar.addPermanentWidget(self.progress)
        bar.addPermanentWidget(self.cancel_button)

    def _action(self, text: str, slot: Callable, shortcut: QKeySequence | str | list | None = None, tip: str = "") -> QAction:
        action = QAction(text, self)
        if isinstance(shortcut, list):
            action.setShortcuts(shortcut)
        elif shortcut is not None:
            action.setShortcut(shortcut)
        action.setStatusTip(tip)
        action.triggered.connect(lambda _checked=False: slot())
        self.addAction(action)
        return action

    def _build_actions(self) -> None:
        K = QKeySequence
        self.open_mesh_action = self._action("Open mesh…", self.open_mesh_dialog, K(K.StandardKey.Open), "Open an OBJ, PLY, STL, OFF or GLB file")
        self.open_session_action = self._action("Open session…", self.open_session_dialog, K("Ctrl+Shift+O"))
        self.save_session_action = self._action("Save session", self.save_session, K(K.StandardKey.Save))
        self.save_session_as_action = self._action("Save session as…", self.save_session_as, K("Ctrl+Shift+S"))
        self.export_action = self._action("Export shape…", self.export_shape_dialog, K("Ctrl+E"), "Save the shape as OBJ, PLY, STL or GLB")
        self.export_sketch_action = self._action("Export sketch…", self.export_sketch_dialog, K("Ctrl+Shift+E"))
        self.copy_view_action = self._action("Copy 3D view", self.copy_view_to_clipboard, K("Ctrl+Shift+C"))
        self.vl_action = self._action("Vision-language model…", self.choose_vl_backend)
        self.quit_action = self._action("Quit", self.close, K(K.StandardKey.Quit))

        self.undo_action = self.canvas.undo_stack.createUndoAction(self, "Undo")
        self.undo_action.setShortcuts([K("Ctrl+Z")])
        self.redo_action = self.canvas.undo_stack.createRedoAction(self, "Redo")
        self.redo_action.setShortcuts([K("Ctrl+Shift+Z"), K("Ctrl+Y")])
        self.undo_action.setIconText("Undo")  # the toolbar stays short; the menu says what is undone
        self.redo_action.setIconText("Redo")
        self.addActions([self.undo_action, self.redo_action])
        self.reset_sketch_action = self._action("Reset sketch", self.canvas.reset, K("Ctrl+R"), "Back to the rendered sketch")
        self.reset_sketch_action.setIconText("Reset")
        self.clear_sketch_action = self._action("Clear sketch", self.canvas.clear, None, "An empty page")
        self.pen_action = self._action("Pen", lambda: self._set_tool("pen"), K("P"))
        self.eraser_action = self._action("Eraser", lambda: self._set_tool("eraser"), K("E"))
        for a in (self.pen_action, self.eraser_action):
            a.setCheckable(True)
        self.pen_action.setChecked(True)
        self.overlay_action = self._action("Show original sketch", lambda: self.canvas.set_overlay(self.overlay_action.isChecked()), K("O"))
        self.overlay_action.setCheckable(True)
        self.overlay_action.setIconText("Original")
        self.overlay_action.setToolTip("Show the rendered sketch under your edit (O)")

        self.frame_action = self._action("Frame shapes", self.viewport.reset_camera, K("F"), "Reset the 3D camera")
        self.side_action = self._action("Side by side", lambda: self.viewport.set_side_by_side(self.side_action.isChecked()), K("Ctrl+T"))
        self.side_action.setCheckable(True)
        self.side_action.setChecked(True)
        self.candidates_action = self._action("Show candidates", lambda: self.request_candidates(self.strip.count()), K("C"))
        self.about_action = self._action("About CLIPXPlore", self.show_about)
        self.shortcuts_action = self._action("Keyboard shortcuts", self.show_shortcuts, K(K.StandardKey.HelpContents))

        for a in (self.pen_action, self.eraser_action, None, self.undo_action, self.redo_action, self.reset_sketch_action, None, self.overlay_action):
            self.canvas_tools.addSeparator() if a is None else self.canvas_tools.addAction(a)

    def _build_menus(self) -> None:
        bar = self.menuBar()
        file_menu = bar.addMenu("&File")
        for a in (
            self.open_mesh_action,
            None,
            self.open_session_action,
            self.save_session_action,
            self.save_session_as_action,
            None,
            self.export_action,
            self.export_sketch_action,
            self.copy_view_action,
            None,
            self.vl_action,
            None,
            self.quit_action,
        ):
            file_menu.addSeparator() if a is None else file_menu.addAction(a)
        edit_menu = bar.addMenu("&Edit")
        for a in (self.undo_action, self.redo_action, None, self.reset_sketch_action, self.clear_sketch_action, None, self.pen_action, self.eraser_action):
            edit_menu.addSeparator() if a is None else edit_menu.addAction(a)
        view_menu = bar.addMenu("&View")
        for a in (self.frame_action, self.side_action, self.overlay_action, None, self.candidates_action):
            view_menu.addSeparator() if a is None else view_menu.addAction(a)
        help_menu = bar.addMenu("&Help")
        help_menu.addAction(self.shortcuts_action)
        help_menu.addAction(self.about_action)

    def _connect(self) -> None:
        self.browser.categoryChanged.connect(self._category_changed)
        self.browser.shapeChosen.connect(self.explore_shape)
        self.browser.openMeshRequested.connect(self.open_mesh_dialog)
        self.browser.up_box.currentIndexChanged.connect(lambda _i: setattr(self.settings, "up_axis", self.browser.up_axis()))
        self.modes.modeChanged.connect(self._mode_changed)
        self.modes.attributesChanged.connect(lambda _w: self._mode_inputs_changed(explicit=True))
        self.modes.textRequested.connect(lambda _t, _s: self._request_text())
        self.modes.sketchRequested.connect(lambda: self._request_sketch(explicit=True))
        self.modes.autoAlphaRequested.connect(self.request_auto_alpha)
        self.canvas.liveSketch.connect(self._live_sketch)
        self.slider.previewRequested.connect(lambda a: self._slider_moved(a, "preview"))
        self.slider.finalRequested.connect(lambda a: self._slider_moved(a, "final"))
        self.strip.requested.connect(self.request_candidates)
        self.strip.candidatePicked.connect(self.pick_candidate)

    def _set_explore_enabled(self, on: bool) -> None:
        for w in (self.modes, self.slider, self.strip, self.canvas, self.canvas_tools):
            w.setEnabled(on)
        for a in (self.export_action, self.export_sketch_action, self.save_session_action, self.save_session_as_action, self.candidates_action):
            a.setEnabled(on)

    def _set_tool(self, tool: str) -> None:
        self.canvas.set_tool(tool)
        self.pen_action.setChecked(tool == "pen")
        self.eraser_action.setChecked(tool == "eraser")

    # --- jobs ----------------------------------------------------------------------------

    def _submit(
        self,
        channel: str,
        fn: Callable[[], Any],
        on_done: Callable[[Any, int], None],
        doing: str,
        *,
        track_input: bool = True,
        dialog: bool = True,
        on_error: Callable[[Failure, int], bool] | None = None,
        queue: EngineQueue | None = None,
    ) -> int:
        queue = queue or self.queue
        ticket = queue.submit(channel, fn)
        if ticket > 0:
            self._pending[ticket] = _Pending(on_done, doing, self._generation if track_input else None, dialog, on_error)
        return ticket

    def _forget(self, ticket: int) -> _Pending | None:
        relay = self._relays.pop(ticket, None)
        if relay is not None:
            relay.deleteLater()  # its job is over: nothing calls it any more
        return self._pending.pop(ticket, None)

    def _job_dropped(self, _channel: str, ticket: int) -> None:
        self._forget(ticket)

    def _job_finished(self, _channel: str, ticket: int, result: Any) -> None:
        pending = self._forget(ticket)
        if pending is None or self._closed:
            return
        if pending.generation is not None and pending.generation != self._generation:
            return  # belongs to an input the user has left
        pending.on_done(result, ticket)

    def _job_failed(self, _channel: str, ticket: int, failure: Failure) -> None:
        pending = self._forget(ticket)
        if pending is None or self._closed:
            return
        if pending.generation is not None and pending.generation != self._generation:
            return
        if pending.on_error is not None and pending.on_error(failure, ticket):
            return
        self.reporter.report(failure.error, pending.doing, failure.details, dialog=pending.dialog)

    def _busy_changed(self, busy: bool) -> None:
        self.busy_label.setText("working…" if busy else "")

    def wait_idle(self, msecs: int = 10_000) -> bool:
        """Block until both queues are empty (tests and shutdown; never in a slot)."""
        return self.queue.wait(msecs) and self.io.wait(msecs)

    # --- browsing ------------------------------------------------------------------------

    def _load_demos(self, category: str) -> None:
        self.browser.set_loading(category)
        cfg = self.config
        self._submit(
            "demos",
            # the first group of thumbnails comes with the list, the rest follow (_draw_thumbnails)
            lambda: jobs.demos_job(self.cache, category, cfg.demo_count, cfg.browser.thumb_size, cfg.browser.thumbs_per_job),
            self._on_demos,
            f"Could not load the {category} model",
            track_input=False,
            on_error=lambda f, _t: self._demos_failed(category, f),
        )

    def _on_demos(self, demos: jobs.Demos, _ticket: int) -> None:
        if demos.category != self.browser.category():
            return
        freeze_long_lived()  # the engine is loaded by now
        self.browser.set_shapes(demos.shapes, demos.thumbnails)
        self._demo_serial += 1
        self.settings.last_category = demos.category
        self.demosShown.emit(demos.category)
        serial, shapes, drawn = self._demo_serial, list(demos.shapes), len(demos.thumbnails)
        if drawn < len(shapes):  # a click in the first moment goes before the rest
            QTimer.singleShot(self.config.browser.thumbs_delay_ms, self, lambda: self._draw_thumbnails(demos.category, shapes, drawn, serial))
        else:
            self.thumbnailsShown.emit(demos.category)

    def _draw_thumbnails(self, category: str, shapes: list, start: int, serial: int) -> None:
        """Draw the next few demo thumbnails on the worker (one short job a group, between
        engine calls); each group shows as it arrives and asks for the next, so the list is
        usable (and clickable) before they are all drawn. While a start runs, until its result
        is on screen, the next group waits: the start is what the user waits for, and drawing
        beside the staged display would slow its steps (the GUI never blocks 50 ms)."""
        if serial != self._demo_serial or self._closed:
            return
        if self._starting:
            self._thumbs_waiting = (category, shapes, start, serial)
            return
        if start >= len(shapes):
            self.thumbnailsShown.emit(category)
            return
        size, group = self.config.browser.thumb_size, shapes[start : start + max(1, self.config.browser.thumbs_per_job)]
        self._submit(
            "thumbnails",
            lambda: jobs.thumbnails_job(category, group, start, size),
            lambda result, _t: self._on_thumbnails(result, shapes, serial),
            f"Could not draw the {category} thumbnails",
            track_input=False,
            dialog=False,
        )

    def _on_thumbnails(self, result: jobs.Thumbnails, shapes: list, serial: int) -> None:
        if serial != self._demo_serial or result.category != self.browser.category():
            return
        self.browser.set_thumbnails(result.start, result.images)
        self._draw_thumbnails(result.category, shapes, result.start + len(result.images), serial)

    def _demos_failed(self, category: str, failure: Failure) -> bool:
        self.browser.set_message(f"The {category} model is not available.")
        return False  # still report it

    def _category_changed(self, category: str) -> None:
        self._load_demos(category)
        if self._input is not None and self._input[2].get("kind") == "mesh" and self._input[0] != category:
            _old, mesh, source = self._input
            self._begin_input(category, mesh, source)  # a mesh can be explored as any category

    # --- inputs --------------------------------------------------------------------------

    def explore_shape(self, shape: Shape, restore: SessionState | None = None) -> None:
        """Explore a procedural shape (a demo, or a restored session's)."""
        self._begin_input(shape.category, shape, {"kind": "shape", "shape": shape.to_json()}, restore)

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
        up = up or self.browser.up_axis()
        self.settings.set_folder("mesh", path)
        self.statusBar().showMessage(f"Opening {path.name}…")
        guess_with = self.browser.category()
        return self._submit(
            "load",
            lambda: jobs.load_mesh_job(self.cache, path, up, guess_with, category),
            lambda loaded, ticket: self._on_mesh_loaded(loaded, ticket, restore),
            f"Could not open {path.name}",
            track_input=False,
        )

    def _on_mesh_loaded(self, loaded: jobs.LoadedMesh, _ticket: int, restore: SessionState | None = None) -> None:
        if loaded.category != self.browser.category():
            self.browser.set_category(loaded.category)
            self._load_demos(loaded.category)
        if len(loaded.guesses) > 1:
            p = loaded.guesses.get(loaded.category, 0.0)
            self.statusBar().showMessage(
                f"{loaded.path.name} looks like a {loaded.category} ({p:.0%}); pick another category if it is not.",
                self.config.status_ms,
            )
        source = {"kind": "mesh", "path": str(loaded.path.resolve()), "up": loaded.up}
        self._begin_input(loaded.category, loaded.mesh, source, restore)

    def _begin_input(self, category: str, obj: Any, source: dict, restore: SessionState | None = None) -> None:
        if self._cancel is not None:
            self._cancel.set()  # the previous start stops at its next progress check
        self._generation += 1
        self._input = (category, obj, source)
        self._pending_restore = restore  # applied when this input's start finishes, to no other
        self._started = None
        self._spec = self._direction = None
        self._current_mesh = None
        self._candidates, self._picked = [], None
        self.strip.clear()
        self._set_explore_enabled(False)
        self.reporter.clear()
        self.confidence_label.set_confidence(None)
        cancel = threading.Event()
        self._cancel = cancel
        self._starting = True
        relay = ProgressRelay(self)
        generation = self._generation
        relay.progressed.connect(lambda i, n, loss: self._progress(generation, i, n, loss))
        self.progress.setRange(0, 0)
        self.progress.setVisible(True)
        self.cancel_button.setVisible(True)
        self.statusBar().showMessage("Fitting the sketch's CLIP code to the shape…")
        ticket = self._submit(
            "start",
            lambda: jobs.start_job(self.cache, category, obj, relay, cancel),
            self._on_started,
            "Could not explore this shape",
            on_error=self._start_failed,
        )
        self._relays[ticket] = relay

    def _progress(self, generation: int, i: int, total: int, loss: float) -> None:
        if generation != self._generation or self._started is not None:
            return
        self.progress.setRange(0, max(total, 1))
        self.progress.setValue(min(i, total))
        self.statusBar().showMessage(f"Fitting the sketch's CLIP code to the shape… step {i} of {total}, loss {loss:.4f}")

    def cancel_start(self) -> None:
        """Stop the running start (the Cancel button)."""
        if self._cancel is not None and self._started is None:
            self._cancel.set()
            self.statusBar().showMessage("Cancelling…")

    def _end_progress(self, _ticket: int) -> None:
        self.progress.setVisible(False)
        self.cancel_button.setVisible(False)

    def _start_over(self) -> None:
        """The start has failed, or its result is on screen: waiting thumbnails go on."""
        self._starting = False
        waiting, self._thumbs_waiting = self._thumbs_waiting, None
        if waiting is not None:
            self._draw_thumbnails(*waiting)

    def _start_failed(self, failure: Failure, ticket: int) -> bool:
        self._end_progress(ticket)
        self._start_over()
        self._pending_restore = None
        if isinstance(failure.error, jobs.Cancelled):
            self.statusBar().showMessage("Cancelled.", self.config.status_ms)
            self.startFailed.emit(None)
            return True
        self.startFailed.emit(failure)
        return False

    def _on_started(self, started: jobs.Started, ticket: int) -> None:
        """Show a finished start over several event-loop turns, so none blocks the GUI for long.

        Rebuilding the panels, drawing each new mesh (its upload and silhouette) and framing
        the camera cost tens of ms each; done in one slot they stalled the GUI for 55-105 ms.
        Each step runs in its own event-loop turn, a few ms after the previous one (a
        ``singleShot(0)`` chain can run back to back with the repaints it causes), and each
        draws at most once; the steps stop if another input begins meanwhile.
        """
        self._end_progress(ticket)
        self._started = started
        self._shown_ticket = ticket
        self.viewport.hold_render(True)
        steps = [self._show_start_panels, self._show_start_input, self._show_start_result, self._finish_start]
        self._run_start_steps(started, self._generation, steps)

    def _run_start_steps(self, started: jobs.Started, generation: int, steps: list[Callable[[jobs.Started], None]]) -> None:
        if self._closed:
            return
        if generation != self._generation or self._started is not started:
            if self._started is None:  # another input is starting: the view is free again
                self.viewport.hold_render(False)
            return  # (a newer start that already finished holds the view itself)
        steps[0](started)
        if len(steps) > 1:
            QTimer.singleShot(START_STEP_GAP_MS, self, lambda: self._run_start_steps(started, generation, steps[1:]))

    def _show_start_panels(self, started: jobs.Started) -> None:
        start = started.start
        self.canvas.set_sketch(start.sketch)
        present = dict(getattr(start, "present", {}) or {})
        self.modes.set_attributes(started.category, started.info.attributes, present)
        self.modes.set_description(str(getattr(start, "description", "")))
        self._apply_mode_range(self.modes.mode(), reset_alpha=True)

    def _show_start_input(self, started: jobs.Started) -> None:
        start = started.start
        # a procedural shape's mesh is marching cubes of its SDF (closed, wound outward); a file's may not be
        self.viewport.show_mesh("input", start.input_mesh, label=INPUT_CAPTION, closed=isinstance(started.obj, Shape))
        # framed for both shapes now, so the view does not jump when the result joins it
        self.viewport.reset_camera(coming={"result": start.reconstruction})
        self.viewport.render_now()

    def _show_start_result(self, started: jobs.Started) -> None:
        self._current_mesh = started.start.reconstruction
        self._current_alpha = 0.0
        self.viewport.show_mesh("result", started.start.reconstruction, label=RECONSTRUCTION_CAPTION)
        self.viewport.render_now()

    def _finish_start(self, started: jobs.Started) -> None:
        freeze_long_lived()
        self.viewport.hold_render(False)
        self._start_over()
        self._set_explore_enabled(True)
        self.confidence_label.set_confidence(getattr(started.start, "confidence", None), getattr(started.start, "input_mesh", None))
        seconds = float(getattr(started.start, "seconds", 0.0))
        self.statusBar().showMessage(
            f"Ready: {started.category} fitted in {seconds:.1f} s. Pick an attribute, type a target or edit the sketch.",
            self.config.status_ms,
        )
        restore, self._pending_restore = self._pending_restore, None
        if restore is not None:
            self._apply_restore(restore)
        self.startFinished.emit(started)

    # --- directions ----------------------------------------------------------------------

    def _apply_mode_range(self, mode: str, reset_alpha: bool) -> None:
        if self._started is None:
            return
        info = self._started.info
        self.slider.set_range(*info.alpha_ranges[mode])
        if reset_alpha:
            self.slider.set_alpha(info.default_alphas[mode])

    def _mode_changed(self, mode: str) -> None:
        self._apply_mode_range(mode, reset_alpha=True)
        if mode == "text" and self._started is not None:
            explorer = self._started.explorer  # the text encoder loads while the user types
            self._submit("warm-text", lambda: jobs.warm_text_job(explorer), lambda _r, _t: None, "Could not load the text encoder", dialog=False)
        self._mode_inputs_changed(explicit=False)

    def _mode_inputs_changed(self, explicit: bool) -> None:
        mode = self.modes.mode()
        if mode == "attribute":
            self.request_direction(self.modes.spec(), explicit)
        elif mode == "text":
            target, _source = self.modes.text_pair()
            self.request_direction(self.modes.spec() if target else None, explicit)
        else:
            self._request_sketch(explicit=False)

    def _request_text(self) -> None:
        target, _source = self.modes.text_pair()
        if not target:
            self.reporter.report(UserError("type what the shape should become, e.g. 'a chair with armrests'"), "Nothing to explore", dialog=False)
            return
        self.request_direction(self.modes.spec(), explicit=True)

    def _live_sketch(self, _sketch: np.ndarray) -> None:
        if self.modes.mode() == "sketch" and self.modes.live():
            self._request_sketch(explicit=False)

    def _sketch_spec(self, explicit: bool) -> DirectionSpec | None:
        if self.canvas.is_blank():
            self.reporter.report(
                UserError("the sketch is empty: draw the shape, or press Reset sketch (Ctrl+R) to start from the rendered one"),
                "Cannot use the sketch",
                dialog=explicit,
            )
            return None
        if not self.canvas.is_edited():
            if explicit:
                self.statusBar().showMessage("Edit the sketch first: draw what you want, erase what should go.", self.config.status_ms)
            return None
        return DirectionSpec("sketch", sketch=self.canvas.sketch())

    def _request_sketch(self, explicit: bool) -> None:
        spec = self._sketch_spec(explicit)
        if spec is not None or not self.canvas.is_edited():
            self.request_direction(spec, explicit)

    def request_direction(self, spec: DirectionSpec | None, explicit: bool = True) -> int | None:
        """Ask for the direction of ``spec`` and the shape at the slider's alpha along it."""
        if self._started is None:
            return None
        if spec is not None and _same_spec(spec, self._spec) and self._direction is not None:
            return None
        self._spec = spec
        self._candidates, self._picked = [], None
        self.strip.clear()
        if spec is None:
            self._direction = None
            self._direction_ticket = next_ticket()
            self._show_result(self._started.start.reconstruction, 0.0, "final", self._direction_ticket, RECONSTRUCTION_CAPTION)
            return None
        started, alpha = self._started, self.slider.alpha()
        ticket = self._submit(
            "direction",
            lambda: jobs.direction_job(started.explorer, started.start, spec, alpha, "preview"),
            self._on_explored,
            "Could not find that direction",
            dialog=explicit,
            on_error=self._direction_failed,
        )
        self._direction_ticket = ticket
        return ticket

    def _direction_failed(self, failure: Failure, ticket: int) -> bool:
        if ticket == self._direction_ticket and self._started is not None:
            # no direction: back to the reconstruction, so the view never shows a direction the panel no longer asks for
            self._spec = self._direction = None
            self._show_result(self._started.start.reconstruction, 0.0, "final", next_ticket(), RECONSTRUCTION_CAPTION)
        return False

    def _on_explored(self, result: jobs.Explored, ticket: int) -> None:
        if ticket != self._direction_ticket:
            return  # a newer direction was asked for meanwhile
        self._direction = result.direction
        self._show_result(result.mesh, result.alpha, result.resolution, ticket)
        self.directionShown.emit(result.direction)
        self._request_mesh(self.slider.alpha(), "final")
        if self._restore_pick is not None:
            self.request_candidates(self.strip.count())

    # --- alpha and meshes ----------------------------------------------------------------

    def _slider_moved(self, alpha: float, resolution: str) -> None:
        if resolution == "preview" and self._picked is not None:
            self._picked = None
            self.strip.mark_picked(None)
        self._request_mesh(alpha, resolution)

    def _request_mesh(self, alpha: float, resolution: str) -> int | None:
        if self._started is None or self._direction is None:
            return None
        started, direction = self._started, self._direction
        return self._submit(
            "mesh",
            lambda: jobs.mesh_job(started.explorer, started.start, direction, alpha, resolution),
            self._on_mesh,
            "Could not make the shape at this α",
            dialog=False,
        )

    def _on_mesh(self, result: jobs.MeshAt, ticket: int) -> None:
        if result.direction is not self._direction:
            return
        self._show_result(result.mesh, result.alpha, result.resolution, ticket)

    def _show_result(self, mesh: Any, alpha: float, resolution: str, ticket: int, label: str | None = None) -> None:
        if ticket < self._shown_ticket:
            return  # an older request finishing late
        self._shown_ticket = ticket
        self._current_mesh, self._current_alpha = mesh, float(alpha)
        if label is None:
            label = self._result_caption(alpha, resolution)
        self.viewport.show_mesh("result", mesh, label=label, outline=resolution != "preview")
        self.meshShown.emit(resolution, float(alpha))

    def _result_caption(self, alpha: float, resolution: str) -> str:
        """What the 3D view's right caption says: the direction in short, alpha, preview or not."""
        spec, what = self._spec, ""
        if spec is not None and spec.mode == "text":
            what = f"“{spec.target}”"
        elif spec is not None and spec.mode == "sketch":
            what = "your sketch"
        elif self._direction is not None:
            what = str(getattr(self._direction, "label", "")).replace("_", " ")
        text = f"{what} · α = {alpha:.2f}" if what else f"α = {alpha:.2f}"
        return text + (" · preview" if resolution == "preview" else "")

    # --- candidates ----------------------------------------------------------------------

    def request_candidates(self, n: int) -> int | None:
        """N shapes along the current trajectory, as thumbnails in the strip."""
        if self._started is None or self._direction is None:
            self.statusBar().showMessage("Choose a direction first (an attribute, a target text or a sketch edit).", self.config.status_ms)
            return None
        started, direction, size = self._started, self._direction, self.config.strip.thumb_size
        self.strip.set_busy(True)
        return self._submit(
            "candidates",
            lambda: jobs.candidates_job(started.explorer, started.start, direction, int(n), size),
            self._on_candidates,
            "Could not make the candidates",
            on_error=self._candidates_failed,
        )

    def request_auto_alpha(self) -> int | None:
        """Sketch mode: let the engine pick the candidate closest to the edited sketch."""
        if self._started is None:
            return None
        if self.modes.mode() != "sketch":
            self.modes.set_mode("sketch", notify=True)
        spec = self._sketch_spec(explicit=True)
        if spec is None:
            return None
        started, size, n = self._started, self.config.strip.thumb_size, self.strip.count()
        self.strip.set_busy(True)
        self.statusBar().showMessage("Looking for the α whose sketch is closest to yours…")
        ticket = self._submit(
            "candidates",
            lambda: jobs.auto_alpha_job(started.explorer, started.start, spec, n, size),
            self._on_candidates,
            "Could not pick α automatically",
            on_error=self._candidates_failed,
        )
        self._spec = spec
        self._direction_ticket = ticket
        return ticket

    def _candidates_failed(self, failure: Failure, ticket: int) -> bool:
        self.strip.set_busy(False)
        self._restore_pick = None
        if ticket == self._direction_ticket:  # an auto-alpha request: its direction failed too
            return self._direction_failed(failure, ticket)
        return False

    def _on_candidates(self, result: jobs.Candidates, ticket: int) -> None:
        self.strip.set_busy(False)
        if result.spec is not None:  # auto alpha made its own direction
            if ticket != self._direction_ticket:
                return
            self._direction = result.direction
            self.directionShown.emit(result.direction)
        elif result.direction is not self._direction:
            return
        self._candidates = result.items
        self.strip.set_candidates([c.alpha for c in result.items], result.thumbnails, result.auto_index)
        if result.auto_index is not None:
            self.pick_candidate(result.auto_index)
            self.statusBar().showMessage(f"Auto α = {result.auto_alpha:.2f}: the candidate closest to your sketch (★).", self.config.status_ms)
        elif self._restore_pick is not None and 0 <= self._restore_pick < len(result.items):
            self._picked = self._restore_pick
            self.strip.mark_picked(self._picked)
        self._restore_pick = None
        self.candidatesShown.emit(len(result.items))

    def pick_candidate(self, index: int) -> None:
        """Show candidate ``index`` and move the slider to its alpha; the full-resolution shape follows."""
        if not 0 <= index < len(self._candidates):
            return
        cand = self._candidates[index]
        self._picked = index
        self.strip.mark_picked(index)
        self.slider.set_alpha(cand.alpha)
        self._show_result(cand.mesh, cand.alpha, "preview", next_ticket())
        self._request_mesh(self.slider.alpha(), "final")

    # --- restore -------------------------------------------------------------------------

    def _apply_restore(self, state: SessionState) -> None:
        self.modes.set_weights({k: v for k, v in state.attributes.items() if k in self.modes.attribute_names()})
        self.modes.set_text(state.text_target, state.text_source or self.modes.source_edit.text())
        self.strip.set_count(state.n_candidates)
        if state.sketch is not None and not np.array_equal(state.sketch, self.canvas.original()):
            self.canvas.set_edited(state.sketch)
        self.modes.set_mode(state.mode)
        self._apply_mode_range(state.mode, reset_alpha=False)
        self.slider.set_alpha(state.alpha)
        self._restore_pick = state.picked_candidate
        mode = state.mode
        if mode == "sketch":
            spec = DirectionSpec("sketch", sketch=self.canvas.sketch()) if self.canvas.is_edited() else None
        else:
            spec = self.modes.spec()
        if spec is None:
            self._restore_pick = None
        self.request_direction(spec, explicit=False)

    def restore_session(self, state: SessionState) -> None:
        """Bring a saved exploration back: the input is re-fitted, then prompts, sketch and α applied."""
        source = state.source
        try:
            if state.category in _categories():
                self.browser.set_category(state.category)
                self._load_demos(state.category)
            if source["kind"] == "shape":
                self.explore_shape(Shape.from_json(source["shape"]), restore=state)
            else:
                self.open_mesh(source["path"], up=source.get("up", "y"), category=state.category, restore=state)
        except Exception as exc:  # noqa: BLE001  (a damaged record: say so, keep the window as it is)
            self.reporter.report(exc, "Could not restore the session")

    def _offer_restore(self) -> None:
        try:
            state = self.autosaver.load()
        except UserError as exc:
            self.reporter.report(exc, "The last autosave cannot be restored", dialog=False)
            return
        if state is None:
            return
        box = QMessageBox(
            QMessageBox.Icon.Question,
            "Restore the last session?",
            "CLIPXPlore did not close properly last time. Restore what you were exploring?",
            QMessageBox.StandardButton.Yes | QMessageBox.StandardButton.No,
            self,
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
        self.restoreOffered.emit()

    # --- sessions ------------------------------------------------------------------------

    def session_state(self) -> SessionState | None:
        """The current exploration as a session record (None before anything is explored)."""
        if self._input is None:
            return None
        category, _obj, source = self._input
        target, text_source = self.modes.text_pair()
        return SessionState(
            category=category,
            source=dict(source),
            mode=self.modes.mode(),
            attributes=self.modes.weights(),
            text_target=target,
            text_source=text_source,
            alpha=round(self.slider.alpha(), 6),
            picked_candidate=self._picked,
            n_candidates=self.strip.count(),
            sketch=self.canvas.sketch() if self._started is not None and self.canvas.is_edited() else None,
        )

    def autosave_now(self, wait: bool = True) -> bool:
        return self.autosaver.save_now(wait=wait)

    def save_session(self, path: str | Path | None = None) -> int | None:
        """Save to ``path`` (or the session's file, or ask); written on the file worker."""
        state = self.session_state()
        if state is None:
            self.reporter.report(UserError("there is nothing to save yet: explore a shape first"), "Nothing to save", dialog=False)
            return None
        if path is None:
            path = self._session_path
        if path is None:
            return self.save_session_as()
        path = Path(path)
        if path.suffix.lower() != SESSION_SUFFIX:
            path = path.with_suffix(SESSION_SUFFIX)
        self._session_path = path
        self.settings.set_folder("session", path)
        return self._submit("save-session", lambda: save_session(path, state), self._file_written, "Could not save the session", track_input=False, queue=self.io)

    def save_session_as(self) -> int | None:
        path, _f = QFileDialog.getSaveFileName(self, "Save session", self.settings.folder("session"), f"CLIPXPlore session (*{SESSION_SUFFIX})")
        return self.save_session(path) if path else None

    def open_session_dialog(self) -> None:
        path, _f = QFileDialog.getOpenFileName(self, "Open session", self.settings.folder("session"), f"CLIPXPlore session (*{SESSION_SUFFIX});;All files (*)")
        if path:
            self.open_session(path)

    def open_session(self, path: str | Path) -> bool:
        """Read a .clipx file and restore it; a bad file gives a plain error dialog."""
        path = Path(path)
        try:
            state = load_session(path)
        except UserError as exc:
            self.reporter.report(exc, "Could not open the session")
            return False
        self._session_path = path
        self.settings.set_folder("session", path)
        self.restore_session(state)
        return True

    # --- export --------------------------------------------------------------------------

    def export_shape_dialog(self) -> None:
        path, selected = QFileDialog.getSaveFileName(self, "Export shape", self.settings.folder("export"), MESH_EXPORT_FILTER)
        if path:
            self.export_shape(with_suffix_from_filter(path, selected, "obj"))

    def export_shape(self, path: str | Path) -> int | None:
        """Write the shape on screen to ``path`` (OBJ, PLY, STL or GLB by extension)."""
        mesh, path = self._current_mesh, Path(path)
        if mesh is None:
            self.reporter.report(UserError("there is no shape to export yet: explore a shape first"), "Nothing to export")
            return None
        self.settings.set_folder("export", path)
        return self._submit("export", lambda: export_shape(mesh, path), self._file_written, f"Could not export {path.name}", track_input=False, queue=self.io)

    def export_sketch_dialog(self) -> None:
        path, selected = QFileDialog.getSaveFileName(self, "Export sketch", self.settings.folder("export"), SKETCH_EXPORT_FILTER)
        if path:
            self.export_sketch(with_suffix_from_filter(path, selected, "png"))

    def export_sketch(self, path: str | Path) -> int | None:
        sketch, path = self.canvas.sketch(), Path(path)
        self.settings.set_folder("export", path)
        return self._submit("export-sketch", lambda: export_sketch(sketch, path), self._file_written, f"Could not save {path.name}", track_input=False, queue=self.io)

    def _file_written(self, path: Path, _ticket: int) -> None:
        self.statusBar().showMessage(f"Saved {path}", self.config.status_ms)
        self.fileWritten.emit(str(path))

    def copy_view_to_clipboard(self) -> None:
        """Put a picture of the 3D view on the clipboard."""
        image = np.ascontiguousarray(self.viewport.screenshot(), dtype=np.uint8)
        h, w = image.shape[:2]
        qimage = QImage(image.data, w, h, 3 * w, QImage.Format.Format_RGB888).copy()
        QGuiApplication.clipboard().setImage(qimage)
        self.statusBar().showMessage("3D view copied to the clipboard.", self.config.status_ms)

    # --- settings and help ---------------------------------------------------------------

    def choose_vl_backend(self) -> None:
        spec, ok = QInputDialog.getText(
            self,
            "Vision-language model",
            "'embedded' (shipped), or 'openai-clip:PATH' for a local CLIP ViT-B/32 folder:",
            text=self.settings.vl_backend,
        )
        if ok:
            self.set_vl_backend(spec)

    def set_vl_backend(self, spec: str) -> bool:
        if not valid_vl_backend(spec):
            self.reporter.report(UserError(f"{spec!r} is not a model: use 'embedded' or 'openai-clip:PATH'"), "Model not changed")
            return False
        self.settings.vl_backend = spec
        self.cache.clear()  # the next shape loads with the new model
        self.statusBar().showMessage(f"Vision-language model: {spec.strip()} (used from the next shape on).", self.config.status_ms)
        return True

    def _shortcut_text(self) -> str:
        rows = []
        for a in self.actions():
            keys = ", ".join(k.toString(QKeySequence.SequenceFormat.NativeText) for k in a.shortcuts())
            if keys:
                rows.append(f"{keys}\t{a.text().replace('&', '')}")
        rows.append("Arrow keys (slider focused)\tstep α")
        rows.append("Right mouse button (sketch)\terase")
        return "\n".join(rows)

    def show_shortcuts(self) -> None:
        self._show_help("Keyboard shortcuts", self._shortcut_text())

    def show_about(self) -> None:
        self._show_help(
            "About CLIPXPlore",
            "CLIPXPlore explores a space of 3D shapes through a sketch, a sentence or a part, "
            "by coupling a vision-language space with a 3D shape space.",
        )

    def _show_help(self, title: str, text: str) -> None:
        if self.help_dialog is not None:
            self.help_dialog.close()
        box = QMessageBox(QMessageBox.Icon.Information, title, text, QMessageBox.StandardButton.Close, self)
        box.setWindowModality(Qt.WindowModality.NonModal)
        box.setAttribute(Qt.WidgetAttribute.WA_DeleteOnClose, True)
        box.finished.connect(lambda _r: setattr(self, "help_dialog", None))
        self.help_dialog = box
        box.show()

    # --- window --------------------------------------------------------------------------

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

    def closeEvent(self, event: QCloseEvent) -> None:
        if not self._closed:
            self._closed = True
            self.settings.save_window(self.saveGeometry(), self.saveState())
            self.settings.sync()
            if self._cancel is not None:
                self._cancel.set()
            self.autosaver.save_now(wait=True)
            self.autosaver.stop()
            self.queue.shutdown()
            self.io.shutdown()
            self.marker.mark_clean_exit()
            self.reporter.close_dialog()
            for box in (self.restore_prompt, self.help_dialog):
                if box is not None:
                    box.close()
            self.viewport.close()
            gc.unfreeze()  # what the session froze is the collector's again
        super().closeEvent(event)


def freeze_long_lived() -> None:
    """Move every object alive now out of the garbage collector's reach (``gc.freeze``).

    What is alive once the engine is loaded or a start is shown (torch, the engines'
    weights, the window, the start) lives as long as the session. Python's full collections
    scanned all of it, 100-180 ms pauses on whichever thread triggered them, in the middle
    of a slider drag. Frozen, it is still freed by reference counting, and a full
    collection scans only what was made since (a bare engine: 54 ms -> 0.001 ms). Instant;
    the window's close gives it all back to the collector (``gc.unfreeze``).
    """
    gc.freeze()


def _categories() -> tuple[str, ...]:
    from core.shapes import CATEGORIES

    return CATEGORIES


def _dropped_file(mime) -> Path | None:
    if not mime.hasUrls():
        return None
    for url in mime.urls():
        if url.isLocalFile():
            path = Path(url.toLocalFile())
            if path.suffix.lower().lstrip(".") in MESH_FORMATS or path.suffix.lower() == SESSION_SUFFIX:
                return path
    return None


def engine_threads(environ: dict | None = None, cpus: int | None = None) -> int | None:
    """Torch threads for the engine's worker: ``CLIPXPLORE_ENGINE_THREADS`` if set, nothing
    (torch's own choice) where ``OMP_NUM_THREADS`` says, else one core less than the machine
    has, so the GUI thread and the 3D view keep one. Torch's default (every core) makes its
    threads spin against the GUI's; on a busy 2-core machine that made every engine call
    10-100 times slower (a co-optimization step 0.7 ms on one thread, 200 ms on two)."""
    environ = os.environ if environ is None else environ
    if environ.get("CLIPXPLORE_ENGINE_THREADS", "").strip():
        return max(1, int(environ["CLIPXPLORE_ENGINE_THREADS"]))
    if environ.get("OMP_NUM_THREADS", "").strip():
        return None
    return max(1, (cpus if cpus is not None else os.cpu_count() or 1) - 1)


def engine_factory(settings: AppSettings) -> ExplorerFactory:
    """``category -> Explorer`` with the real engine, importing it only when first used."""

    def factory(category: str) -> Any:
        from core.explore import (
            load_explorer,  # lazy: the window opens even without the engine
        )

        threads = engine_threads()
        if threads is not None:
            import torch

            torch.set_num_threads(threads)  # called on the worker, where every engine call runs
        return load_explorer(category, vl=settings.vl_backend)

    return factory


def run(argv: list[str] | None = None) -> int:
    """Open the window and run the Qt event loop; the exit code."""
    app = QApplication.instance() or QApplication(list(sys.argv if argv is None else argv))
    app.setOrganizationName(APP_NAME)
    app.setApplicationName(APP_NAME)
    settings = AppSettings()
    window = MainWindow(engine_factory(settings), settings.store)
    app.aboutToQuit.connect(window.close)  # however the loop ends, the plotter is closed and the exit marked clean
    window.show()
    return int(app.exec())
