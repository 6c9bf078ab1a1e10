"""The window's actions, menus and keyboard shortcuts, and the small dialogs they open.

:func:`build_actions` makes every ``QAction`` of :class:`app.main_window.MainWindow` (its
``*_action`` attributes, which tests and scripts trigger), :func:`build_menus` puts them in
the menu bar and the sketch toolbar. The help texts list the shortcuts from the actions
themselves, so they never drift apart.
"""

from __future__ import annotations

import html
from collections.abc import Callable
from functools import partial
from typing import TYPE_CHECKING

from PySide6.QtCore import Qt
from PySide6.QtGui import QAction, QActionGroup, QKeySequence
from PySide6.QtWidgets import QFileDialog, QInputDialog, QMenu, QMessageBox, QToolBar, QWidget

from app.errors import UserError
from app.settings import valid_vl_backend
from app.viewport import SHADINGS

if TYPE_CHECKING:
    from app.main_window import MainWindow

Shortcut = QKeySequence | str | list[QKeySequence] | None
ABOUT_TEXT = (
    "CLIPXPlore explores a space of 3D shapes through a sketch, a sentence or a part, "
    "by coupling a vision-language space with a 3D shape space."
)
PAPER = "CLIPXPlore: Coupled CLIP and Shape Spaces for 3D Shape Exploration"


def about_html() -> str:
    """The About box: what the app is, its version, the method, what runs where, the licences."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        ours = version("clipxplore")
    except PackageNotFoundError:  # a checkout that was never installed
        ours = "(not installed)"
    import torch

    rows = [
        ("Version", ours),
        ("Method", f"after “{PAPER}”"),
        ("Models", "shape spaces, mappers and a sketch–text model for chairs, tables, airplanes and cars, shipped with the app"),
        ("Runs", f"offline, on the CPU (PyTorch {torch.__version__.split('+')[0]}); no file leaves this computer"),
        ("Built with", "PySide6 (Qt), PyVista and VTK, scikit-image, trimesh, OpenCV"),
    ]
    table = "".join(f"<tr><td><b>{k}</b>&nbsp;&nbsp;</td><td>{v}</td></tr>" for k, v in rows)
    return f"<p>{ABOUT_TEXT}</p><table>{table}</table>"


class WindowActions:
    """The actions a window made by :func:`build_actions` has (declared here for the type checker)."""

    open_mesh_action: QAction
    open_session_action: QAction
    restore_last_action: QAction
    recent_menu: QMenu
    save_session_action: QAction
    save_session_as_action: QAction
    export_action: QAction
    file_units_action: QAction
    export_sketch_action: QAction
    copy_view_action: QAction
    vl_action: QAction
    quit_action: QAction
    undo_action: QAction
    redo_action: QAction
    reset_sketch_action: QAction
    clear_sketch_action: QAction
    pen_action: QAction
    eraser_action: QAction
    overlay_action: QAction
    frame_action: QAction
    view_actions: dict[str, QAction]
    shading_actions: dict[str, QAction]
    side_action: QAction
    ghost_action: QAction
    linked_action: QAction
    difference_action: QAction
    candidates_action: QAction
    whole_shape_action: QAction
    other_facing_action: QAction
    about_action: QAction
    shortcuts_action: QAction


def _action(w: QWidget, text: str, slot: Callable[[], object], shortcut: Shortcut = None, tip: str = "") -> QAction:
    action = QAction(text, w)
    if isinstance(shortcut, list):
        action.setShortcuts(shortcut)
    elif shortcut is not None:
        action.setShortcut(shortcut)
    action.setStatusTip(tip)
    action.triggered.connect(lambda _checked=False: slot())
    w.addAction(action)
    return action


def _checkable(action: QAction, checked: bool = False) -> QAction:
    action.setCheckable(True)
    action.setChecked(checked)
    return action


def build_actions(w: MainWindow) -> None:
    """Every action of the window, with its shortcut, as ``w.<name>_action``."""
    K = QKeySequence
    w.open_mesh_action = _action(
        w, "Open mesh…", w.open_mesh_dialog, K(K.StandardKey.Open), "Open an OBJ, PLY, STL, OFF or GLB file"
    )
    w.open_session_action = _action(w, "Open session…", w.files.open_session_dialog, K("Ctrl+Shift+O"))
    w.restore_last_action = _action(
        w, "Restore last session", w.files.restore_last_session, tip="What you were exploring when the app last closed"
    )
    w.restore_last_action.setEnabled(w.files.last_session is not None)
    w.save_session_action = _action(w, "Save session", w.save_session, K(K.StandardKey.Save))
    w.file_units_action = _checkable(
        _action(
            w,
            "Export in the file's own units",
            lambda: None,
            None,
            "A shape explored from a mesh file is exported in that file's axes, position and size (else the unit cube)",
        ),
        True,
    )
    w.save_session_as_action = _action(w, "Save session as…", w.files.save_session_as, K("Ctrl+Shift+S"))
    w.export_action = _action(
        w, "Export shape…", w.files.export_shape_dialog, K("Ctrl+E"), "Save the shape as OBJ, PLY, STL or GLB"
    )
    w.export_sketch_action = _action(w, "Export sketch…", w.files.export_sketch_dialog, K("Ctrl+Shift+E"))
    w.copy_view_action = _action(w, "Copy 3D view", w.files.copy_view_to_clipboard, K("Ctrl+Shift+C"))
    w.vl_action = _action(w, "Vision-language model…", lambda: choose_vl_backend(w))
    w.quit_action = _action(w, "Quit", w.close, K(K.StandardKey.Quit))

    canvas = w.canvas
    undo = canvas.undo_stack.createUndoAction(w, "Undo")
    redo = canvas.undo_stack.createRedoAction(w, "Redo")
    if undo is None or redo is None:
        raise RuntimeError("the sketch's undo stack gave no undo/redo actions")
    w.undo_action, w.redo_action = undo, redo
    undo.setShortcuts([K("Ctrl+Z")])
    redo.setShortcuts([K("Ctrl+Shift+Z"), K("Ctrl+Y")])
    undo.setIconText("Undo")  # the toolbar stays short; the menu says what is undone
    redo.setIconText("Redo")
    w.addActions([undo, redo])
    w.reset_sketch_action = _action(w, "Reset sketch", canvas.reset, K("Ctrl+R"), "Back to the rendered sketch")
    w.reset_sketch_action.setIconText("Reset")
    w.clear_sketch_action = _action(w, "Clear sketch", canvas.clear, None, "An empty page")
    w.pen_action = _checkable(_action(w, "Pen", lambda: w.set_tool("pen"), K("P")), True)
    w.eraser_action = _checkable(_action(w, "Eraser", lambda: w.set_tool("eraser"), K("E")))
    w.overlay_action = _checkable(
        _action(w, "Show original sketch", lambda: canvas.set_overlay(w.overlay_action.isChecked()), K("O"))
    )
    w.overlay_action.setIconText("Original")
    w.overlay_action.setToolTip("Show the rendered sketch under your edit (O)")

    viewport = w.viewport
    w.frame_action = _action(w, "Frame shapes", viewport.reset_camera, K("F"), "Reset the 3D camera")
    w.view_actions = {
        name: _action(w, f"{name.capitalize()} view", partial(viewport.set_view, name), K(key))
        for name, key in (("front", "1"), ("side", "3"), ("top", "7"), ("three-quarter", "0"))
    }
    shading = QActionGroup(w)  # one shading at a time
    w.shading_actions = {}
    for mode in SHADINGS:
        action = _checkable(_action(w, f"{mode.capitalize()} shading", partial(viewport.set_shading, mode)), mode == "smooth")
        shading.addAction(action)
        w.shading_actions[mode] = action
    w.side_action = _checkable(
        _action(w, "Side by side", lambda: viewport.set_side_by_side(w.side_action.isChecked()), K("Ctrl+T")), True
    )
    w.ghost_action = _checkable(
        _action(
            w,
            "Ghost of the input",
            lambda: viewport.set_ghost(w.ghost_action.isChecked()),
            K("G"),
            "Not side by side: the input drawn faintly where the result is",
        )
    )
    w.linked_action = _checkable(
        _action(
            w,
            "Linked twin views",
            lambda: viewport.set_linked(w.linked_action.isChecked()),
            K("L"),
            "Side by side: input and result in two views that turn together",
        ),
        viewport.linked,
    )
    w.difference_action = _checkable(
        _action(
            w,
            "Difference colours",
            lambda: viewport.set_difference(w.difference_action.isChecked()),
            K("D"),
            "Green where the result gained surface, red where your shape lost some",
        )
    )
    w.candidates_action = _action(w, "Show candidates", lambda: w.request_candidates(w.strip.count()), K("C"))
    w.whole_shape_action = _checkable(
        _action(
            w,
            "Regenerate the whole shape",
            lambda: w.explore.set_whole_shape(w.whole_shape_action.isChecked()),
            None,
            "Show the model's decode of the whole shape (the paper's) instead of your shape with the change",
        )
    )
    w.other_facing_action = _action(
        w, "Try the other facing", w.try_other_facing, K("Ctrl+Shift+F"), "Start again with the mesh turned the other likely way"
    )
    w.other_facing_action.setEnabled(False)
    w.about_action = _action(w, "About CLIPXPlore", lambda: show_help(w, "About CLIPXPlore", about_html()))
    w.shortcuts_action = _action(
        w, "Keyboard shortcuts", lambda: show_help(w, "Keyboard shortcuts", shortcut_text(w)), K(K.StandardKey.HelpContents)
    )


def _fill(target: QMenu | QToolBar, actions: tuple[QAction | None, ...]) -> None:
    for a in actions:
        if a is None:
            target.addSeparator()
        else:
            target.addAction(a)


def build_menus(w: MainWindow) -> None:
    """The menu bar (File, Edit, View, Help) and the sketch toolbar."""
    bar = w.menuBar()
    w.recent_menu = QMenu("Recent sessions", w)
    w.recent_menu.aboutToShow.connect(lambda: w.files.fill_recent_menu(w.recent_menu))
    w.files.fill_recent_menu(w.recent_menu)
    _fill(
        bar.addMenu("&File"),
        (
            w.open_mesh_action,
            None,
            w.open_session_action,
            w.recent_menu.menuAction(),
            w.restore_last_action,
            w.save_session_action,
            w.save_session_as_action,
            None,
            w.export_action,
            w.file_units_action,
            w.export_sketch_action,
            w.copy_view_action,
            None,
            w.vl_action,
            None,
            w.quit_action,
        ),
    )
    edit = (w.undo_action, w.redo_action, None, w.reset_sketch_action, w.clear_sketch_action, None, w.pen_action, w.eraser_action)
    _fill(bar.addMenu("&Edit"), edit)
    _fill(
        bar.addMenu("&View"),
        (
            w.frame_action,
            *w.view_actions.values(),
            None,
            *w.shading_actions.values(),
            None,
            w.side_action,
            w.linked_action,
            w.ghost_action,
            w.difference_action,
            w.overlay_action,
            None,
            w.candidates_action,
            None,
            w.whole_shape_action,
            w.other_facing_action,
        ),
    )
    _fill(bar.addMenu("&Help"), (w.shortcuts_action, w.about_action))
    tools = (w.pen_action, w.eraser_action, None, w.undo_action, w.redo_action, w.reset_sketch_action, None, w.overlay_action)
    _fill(w.canvas_tools, tools)


def shortcut_rows(w: QWidget) -> list[tuple[str, str]]:
    """(keys, what they do) per shortcut of the window's actions, then the mouse and keys that are no action."""
    rows = []
    for a in w.actions():
        keys = ", ".join(k.toString(QKeySequence.SequenceFormat.NativeText) for k in a.shortcuts())
        if keys:
            rows.append((keys, a.text().replace("&", "").rstrip("…")))
    rows.append(("Arrow keys (slider focused)", "step α by 1/64"))
    rows.append(("Page Up, Page Down (slider focused)", "step α by 1/4"))
    rows.append(("Right mouse button (sketch)", "erase"))
    return rows


def shortcut_text(w: QWidget) -> str:
    """The shortcuts as a two-column table (a tab-separated list does not line up in a message box)."""
    cells = "".join(
        f"<tr><td><b>{html.escape(k)}</b>&nbsp;&nbsp;&nbsp;</td><td>{html.escape(t)}</td></tr>" for k, t in shortcut_rows(w)
    )
    return f"<table>{cells}</table>"


def show_help(w: MainWindow, title: str, text: str) -> None:
    """A non-modal message box (one at a time: a new one replaces the old)."""
    if w.help_dialog is not None:
        w.help_dialog.close()
    box = QMessageBox(QMessageBox.Icon.Information, title, text, QMessageBox.StandardButton.Close, w)
    box.setTextFormat(Qt.TextFormat.RichText if text.lstrip().startswith("<") else Qt.TextFormat.PlainText)
    box.setWindowModality(Qt.WindowModality.NonModal)
    box.setAttribute(Qt.WidgetAttribute.WA_DeleteOnClose, True)
    box.finished.connect(lambda _r: setattr(w, "help_dialog", None))
    w.help_dialog = box
    box.show()


VL_CHOICES = ("The shipped model (embedded)", "OpenAI CLIP ViT-B/32 from a folder…")


def vl_spec(choice: int, folder: str = "") -> str | None:
    """The backend spec of a choice in the model dialog (None: a CLIP folder was not picked)."""
    if choice == 0:
        return "embedded"
    return f"openai-clip:{folder}" if folder else None


def choose_vl_backend(w: MainWindow) -> None:
    """Ask which vision-language model to use from the next shape on: the shipped one, or a local
    CLIP folder picked in a folder dialog (no text to type)."""
    current = w.settings.vl_backend
    item, ok = QInputDialog.getItem(
        w,
        "Vision-language model",
        "Read sketches and sentences with:",
        list(VL_CHOICES),
        0 if current == "embedded" else 1,
        False,
    )
    if not ok:
        return
    choice = VL_CHOICES.index(item)
    folder = ""
    if choice == 1:
        start = current.split(":", 1)[1] if current.startswith("openai-clip:") else ""
        folder = QFileDialog.getExistingDirectory(w, "The CLIP ViT-B/32 folder", start)
    spec = vl_spec(choice, folder)
    if spec is not None:
        set_vl_backend(w, spec)


def set_vl_backend(w: MainWindow, spec: str) -> bool:
    """Use ``spec`` from the next shape on (the explorers loaded so far are dropped)."""
    if not valid_vl_backend(spec):
        w.reporter.report(UserError(f"{spec!r} is not a model: use 'embedded' or 'openai-clip:PATH'"), "Model not changed")
        return False
    w.settings.vl_backend = spec
    w.cache.clear()  # the next shape loads with the new model
    w.statusBar().showMessage(f"Vision-language model: {spec.strip()} (used from the next shape on).", w.config.status_ms)
    return True
