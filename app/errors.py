"""Errors for the user: a plain-words status-bar line and a non-blocking dialog with details.

The engine's own errors (:class:`core.errors.ClipXploreError`) already say what was wrong
and what to do, so their message is shown as is. Anything else is a bug or an environment
problem: the user reads what the app was doing, and the traceback is only in the
dialog's expandable details, never in the main text.
"""

from __future__ import annotations

from dataclasses import dataclass

from PySide6.QtCore import QObject, Qt, Signal
from PySide6.QtWidgets import QMessageBox, QPushButton, QStatusBar, QWidget

from core.errors import ClipXploreError, system_error_message


class UserError(ClipXploreError):
    """A request the app itself refuses, with a message for the user (nothing to export, empty sketch...)."""


@dataclass(frozen=True)
class UserMessage:
    """What the user reads about a failure."""

    title: str  # what the app was doing ("Could not open the mesh")
    text: str  # what went wrong and what to do, in plain words
    details: str = ""  # technical details, shown only on request


def describe(error: BaseException, doing: str, details: str = "") -> UserMessage:
    """Turn an exception into words for the user; ``doing`` names the failed action."""
    if isinstance(error, ClipXploreError):
        text = str(error) or type(error).__name__
    elif isinstance(error, MemoryError):
        text = "The computer ran out of memory. Close other programs or open a smaller mesh."
    elif isinstance(error, OSError):  # a full disk, a permission, a read-only folder: what to do (nothing was overwritten)
        text = system_error_message(error)
    elif isinstance(error, ImportError):
        text = (
            "A part of CLIPXPlore is not installed or did not load "
            f"({getattr(error, 'name', None) or error}). Reinstall the application."
        )
    else:
        text = "Something unexpected went wrong. The details below help to report it."
    text = text.strip()
    if text and text[-1] not in ".!?:":
        text += "."
    return UserMessage(title=doing, text=text[0].upper() + text[1:] if text else text, details=details)


class ErrorReporter(QObject):
    """Shows failures in the status bar and, for actions the user asked for, in a dialog.

    Dialogs are non-modal (``show()``, not ``exec()``): the window keeps running, and tests
    can find the open dialog as :attr:`dialog` and close it.
    """

    reported = Signal(object)  # UserMessage

    def __init__(self, parent: QWidget, status_bar: QStatusBar) -> None:
        super().__init__(parent)
        self._parent = parent
        self._status = status_bar
        self._details_button = QPushButton("Details…")
        self._details_button.setFlat(True)
        self._details_button.setVisible(False)
        self._details_button.clicked.connect(self.show_last)
        status_bar.addPermanentWidget(self._details_button)
        self.dialog: QMessageBox | None = None
        self.last: UserMessage | None = None

    def report(self, error: BaseException, doing: str, details: str = "", dialog: bool = True) -> UserMessage:
        """Tell the user about ``error``; ``dialog=False`` for background updates (status bar only)."""
        message = describe(error, doing, details)
        self.show_message(message, dialog=dialog)
        return message

    def show_message(self, message: UserMessage, dialog: bool = True) -> None:
        self.last = message
        self._status.showMessage(f"{message.title}: {message.text}")
        self._details_button.setVisible(True)
        if dialog:
            self.show_last()
        self.reported.emit(message)

    def show_last(self) -> None:
        """Open (or refresh) the dialog for the latest message."""
        if self.last is None:
            return
        self.close_dialog()
        box = QMessageBox(QMessageBox.Icon.Warning, self.last.title, self.last.text, QMessageBox.StandardButton.Ok, self._parent)
        box.setObjectName("errorDialog")
        box.setWindowModality(Qt.WindowModality.NonModal)
        box.setAttribute(Qt.WidgetAttribute.WA_DeleteOnClose, True)
        if self.last.details:
            box.setDetailedText(self.last.details)
        box.finished.connect(lambda _=0, b=box: self._forget(b))
        self.dialog = box
        box.show()

    def clear(self) -> None:
        self._details_button.setVisible(False)

    def close_dialog(self) -> None:
        if self.dialog is not None:
            box, self.dialog = self.dialog, None
            box.close()

    def _forget(self, box: QMessageBox) -> None:
        if self.dialog is box:
            self.dialog = None
