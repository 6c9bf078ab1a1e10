"""The candidates strip: N shapes along the trajectory; click one to pick it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from PySide6.QtCore import QSize, Qt, Signal
from PySide6.QtGui import QBrush, QColor, QIcon
from PySide6.QtWidgets import (
    QHBoxLayout,
    QLabel,
    QListView,
    QListWidget,
    QListWidgetItem,
    QPushButton,
    QSpinBox,
    QStackedWidget,
    QVBoxLayout,
    QWidget,
)

from app.browser import array_to_pixmap

AUTO_MARK = "★"
EMPTY_HINT = "Show candidates: N shapes along the direction, from a little to a lot. Click one to pick it."


@dataclass(frozen=True)
class StripConfig:
    thumb_size: int = 104
    count_range: tuple[int, int] = (2, 16)
    default_count: int = 8
    auto_colour: tuple[int, int, int] = (255, 226, 150)


class CandidateStrip(QWidget):
    """Thumbnails of candidates with their alpha; the automatic choice is starred.

    Signals
    -------
    requested(int)       "Show candidates" with N
    candidatePicked(int) index of the clicked candidate
    """

    requested = Signal(int)
    candidatePicked = Signal(int)

    def __init__(self, config: StripConfig | None = None, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.config = config or StripConfig()
        self._alphas: list[float] = []
        self.auto_index: int | None = None
        self.picked: int | None = None
        outer = QHBoxLayout(self)
        outer.setContentsMargins(4, 0, 4, 0)
        controls = QVBoxLayout()
        self.count_box = QSpinBox()
        self.count_box.setObjectName("candidateCount")
        self.count_box.setRange(*self.config.count_range)
        self.count_box.setValue(self.config.default_count)
        self.count_box.setPrefix("N = ")
        self.count_box.setToolTip("How many candidates to show along the trajectory")
        self.show_button = QPushButton("Show candidates")
        self.show_button.setObjectName("showCandidates")
        self.show_button.clicked.connect(lambda: self.requested.emit(self.count()))
        controls.addWidget(self.count_box)
        controls.addWidget(self.show_button)
        controls.addStretch(1)
        outer.addLayout(controls)

        side = self.config.thumb_size
        self.list = QListWidget()
        self.list.setObjectName("candidateList")
        self.list.setViewMode(QListView.ViewMode.IconMode)
        self.list.setFlow(QListView.Flow.LeftToRight)
        self.list.setWrapping(False)
        self.list.setMovement(QListView.Movement.Static)
        self.list.setIconSize(QSize(side, side))
        self.list.setGridSize(QSize(side + 16, side + 28))
        self.list.setFixedHeight(side + 48)
        self.list.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAsNeeded)
        self.list.itemClicked.connect(self._clicked)
        # before there are candidates, the strip says what it is for
        self.hint = QLabel(EMPTY_HINT)
        self.hint.setObjectName("candidateHint")
        self.hint.setWordWrap(True)
        self.hint.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.hint.setStyleSheet("color: palette(dark); border: 1px dashed palette(mid); border-radius: 4px;")
        self.stack = QStackedWidget()
        self.stack.addWidget(self.hint)
        self.stack.addWidget(self.list)
        self.stack.setFixedHeight(side + 48)
        outer.addWidget(self.stack, 1)
        self.placeholder = QLabel("")
        outer.addWidget(self.placeholder)

    def count(self) -> int:
        return int(self.count_box.value())

    def set_count(self, n: int) -> None:
        self.count_box.setValue(int(n))

    def alphas(self) -> list[float]:
        return list(self._alphas)

    def clear(self) -> None:
        self.list.clear()
        self._alphas = []
        self.auto_index = self.picked = None
        self.hint.setText(EMPTY_HINT)
        self.stack.setCurrentWidget(self.hint)

    def set_busy(self, busy: bool) -> None:
        self.placeholder.setText("computing…" if busy else "")
        if self.list.count() == 0:
            self.hint.setText("Computing the candidates…" if busy else EMPTY_HINT)

    def set_candidates(self, alphas: list[float], thumbnails: list[np.ndarray], auto_index: int | None = None) -> None:
        self.clear()
        self._alphas = [float(a) for a in alphas]
        self.auto_index = auto_index
        for i, (alpha, thumb) in enumerate(zip(self._alphas, thumbnails, strict=True)):
            text = f"α {alpha:.2f}"
            if i == auto_index:
                text = f"{AUTO_MARK} {text}"
            item = QListWidgetItem(QIcon(array_to_pixmap(thumb)), text)
            item.setData(Qt.ItemDataRole.UserRole, i)
            item.setToolTip("automatic choice: closest to your sketch" if i == auto_index else f"candidate at α = {alpha:.3f}")
            if i == auto_index:
                item.setBackground(QBrush(QColor(*self.config.auto_colour)))
            self.list.addItem(item)
        self.placeholder.setText("")
        self.stack.setCurrentWidget(self.list if self._alphas else self.hint)

    def mark_picked(self, index: int | None) -> None:
        self.picked = index
        self.list.blockSignals(True)
        try:
            if index is None:
                self.list.clearSelection()
            else:
                self.list.setCurrentRow(index)
        finally:
            self.list.blockSignals(False)

    def item_rect_center(self, index: int):
        """Where candidate ``index`` is, in the list's viewport coordinates (for clicks in tests)."""
        return self.list.visualItemRect(self.list.item(index)).center()

    def _clicked(self, item: QListWidgetItem) -> None:
        index = item.data(Qt.ItemDataRole.UserRole)
        if index is not None:
            self.picked = int(index)
            self.candidatePicked.emit(int(index))
