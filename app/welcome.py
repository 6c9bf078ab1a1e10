"""The first thing a new window shows where the sketch will be: what to do first, as three large buttons.

It stands in for the sketch canvas until a shape is explored (and again if the first start
is cancelled or fails): explore a demo shape, open a mesh file, or bring back the last
session. The window routes the buttons; this widget only lays them out.
"""

from __future__ import annotations

from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import QLabel, QPushButton, QVBoxLayout, QWidget

BUTTON_HEIGHT = 52


class WelcomePanel(QWidget):
    """Signals: demoRequested, openRequested, restoreRequested."""

    demoRequested = Signal()
    openRequested = Signal()
    restoreRequested = Signal()

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setObjectName("welcome")
        layout = QVBoxLayout(self)
        layout.setContentsMargins(24, 24, 24, 24)
        layout.addStretch(1)
        title = QLabel("<b>Start here</b>")
        title.setAlignment(Qt.AlignmentFlag.AlignCenter)
        layout.addWidget(title)
        hint = QLabel("Pick a shape to explore. Its sketch appears here; draw on it, tick a part or type a sentence.")
        hint.setWordWrap(True)
        hint.setAlignment(Qt.AlignmentFlag.AlignCenter)
        layout.addWidget(hint)
        self.demo_button = self._button("Explore a demo shape", "The first demo shape of the category", self.demoRequested)
        self.open_button = self._button("Open a mesh…", "An OBJ, PLY, STL, OFF or GLB file of your own", self.openRequested)
        self.restore_button = self._button(
            "Restore last session", "What you were exploring when the app last closed", self.restoreRequested
        )
        for button in (self.demo_button, self.open_button, self.restore_button):
            layout.addWidget(button)
        layout.addStretch(2)

    def _button(self, text: str, tip: str, signal) -> QPushButton:
        button = QPushButton(text)
        button.setMinimumHeight(BUTTON_HEIGHT)
        button.setToolTip(tip)
        button.clicked.connect(lambda _checked=False: signal.emit())
        return button

    def set_demo_category(self, category: str) -> None:
        self.demo_button.setText(f"Explore a demo {category}")

    def set_restore_enabled(self, on: bool) -> None:
        self.restore_button.setEnabled(on)
