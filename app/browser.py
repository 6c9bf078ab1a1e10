"""The shape browser: pick a category and one of its demo shapes, or open a mesh file."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from PySide6.QtCore import QSize, Qt, Signal
from PySide6.QtGui import QColor, QIcon, QImage, QPixmap
from PySide6.QtWidgets import (
    QComboBox,
    QFormLayout,
    QLabel,
    QListView,
    QListWidget,
    QListWidgetItem,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

from core.shapes import CATEGORIES, Shape
from core.shapes.mesh import MESH_FORMATS, UP_CHOICES

UP_AXIS_NAMES = {
    "auto": "Auto (guess)",
    "y": "+Y (most files)",
    "z": "+Z (CAD, Blender)",
    "x": "+X",
    "-y": "−Y",
    "-z": "−Z",
    "-x": "−X",
}


@dataclass(frozen=True)
class BrowserConfig:
    thumb_size: int = 96  # pixels of a demo thumbnail
    placeholder_colour: tuple[int, int, int] = (236, 236, 232)  # a tile whose picture is still being drawn
    thumbs_per_job: int = 4  # thumbnails drawn per worker job (they appear in groups of this many)
    thumbs_delay_ms: int = 150  # after the list appears; a click before then starts its shape first


def mesh_file_filter() -> str:
    """The file-dialog filter for the mesh formats core.shapes.mesh reads."""
    patterns = " ".join(f"*.{ext}" for ext in MESH_FORMATS)
    return f"Meshes ({patterns});;All files (*)"


def array_to_pixmap(image: np.ndarray) -> QPixmap:
    """A grey (H, W) or RGB (H, W, 3) uint8 array as a QPixmap (GUI thread)."""
    image = np.ascontiguousarray(image, dtype=np.uint8)
    h, w = image.shape[:2]
    if image.ndim == 2:
        qimage = QImage(image.data, w, h, w, QImage.Format.Format_Grayscale8)
    else:
        qimage = QImage(image.data, w, h, 3 * w, QImage.Format.Format_RGB888)
    return QPixmap.fromImage(qimage.copy())


class ShapeBrowser(QWidget):
    """Category chooser, demo thumbnails and "Open mesh…" with its up axis.

    Signals
    -------
    categoryChanged(str)
        The user picked another category.
    shapeChosen(object)
        The user clicked a demo shape (a core.shapes.Shape).
    openMeshRequested()
        The user pressed "Open mesh…" (the window shows the file dialog).
    """

    categoryChanged = Signal(str)
    shapeChosen = Signal(object)
    openMeshRequested = Signal()

    def __init__(self, config: BrowserConfig | None = None, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.config = config or BrowserConfig()
        self._shapes: list[Shape] = []
        self._thumbnailed: list[bool] = []
        self._placeholder_icon: QIcon | None = None
        layout = QVBoxLayout(self)
        form = QFormLayout()
        self.category_box = QComboBox()
        self.category_box.setObjectName("categoryBox")
        for category in CATEGORIES:
            self.category_box.addItem(category.capitalize(), category)
        self.category_box.currentIndexChanged.connect(self._category_changed)
        form.addRow("Category", self.category_box)
        layout.addLayout(form)

        self.list = QListWidget()
        self.list.setObjectName("demoShapes")
        self.list.setViewMode(QListView.ViewMode.IconMode)
        self.list.setResizeMode(QListView.ResizeMode.Adjust)
        self.list.setMovement(QListView.Movement.Static)
        self.list.setUniformItemSizes(True)
        side = self.config.thumb_size
        self.list.setIconSize(QSize(side, side))
        self.list.setGridSize(QSize(side + 12, side + 12))
        self.list.setSpacing(2)
        self.list.setToolTip("Click a shape to explore it")
        self.list.itemClicked.connect(self._item_clicked)
        layout.addWidget(self.list, 1)

        self.status = QLabel("")
        self.status.setWordWrap(True)
        # room for two lines from the start: a dock does not grow a wrapped label when its text changes
        self.status.setMinimumHeight(2 * self.status.fontMetrics().lineSpacing() + 4)
        layout.addWidget(self.status)

        self.open_button = QPushButton("Open mesh…")
        self.open_button.setToolTip("Open an OBJ, PLY, STL, OFF or GLB file (or drop one on the window)")
        self.open_button.clicked.connect(self.openMeshRequested)
        mesh_form = QFormLayout()
        self.up_box = QComboBox()
        self.up_box.setObjectName("upAxisBox")
        for axis in UP_CHOICES:
            self.up_box.addItem(UP_AXIS_NAMES.get(axis, axis), axis)
        self.up_box.setToolTip(
            "Which axis of the file points up. Auto guesses it from where the shape stands "
            "(legs, a base or wheels on the floor, seats and tops up); pick the axis if it guesses wrong: "
            "the open file loads again that way and keeps the choice, the next file is guessed afresh."
        )
        mesh_form.addRow("Up axis", self.up_box)
        layout.addWidget(self.open_button)
        layout.addLayout(mesh_form)

    # --- category ------------------------------------------------------------------------

    def category(self) -> str:
        return str(self.category_box.currentData())

    def set_category(self, category: str, notify: bool = False) -> None:
        index = self.category_box.findData(category)
        if index < 0:
            raise ValueError(f"unknown category {category!r}: choose one of {', '.join(CATEGORIES)}")
        if index == self.category_box.currentIndex():
            return
        self.category_box.blockSignals(not notify)
        try:
            self.category_box.setCurrentIndex(index)
        finally:
            self.category_box.blockSignals(False)

    def _category_changed(self, _index: int) -> None:
        self.categoryChanged.emit(self.category())

    # --- up axis -------------------------------------------------------------------------

    def up_axis(self) -> str:
        return str(self.up_box.currentData())

    def set_up_axis(self, axis: str, notify: bool = True) -> None:
        index = self.up_box.findData(axis)
        if index >= 0:
            self.up_box.blockSignals(not notify)
            try:
                self.up_box.setCurrentIndex(index)
            finally:
                self.up_box.blockSignals(False)

    # --- demo shapes ---------------------------------------------------------------------

    def set_loading(self, category: str) -> None:
        self.list.clear()
        self._shapes = []
        self._thumbnailed = []
        self.status.setText(f"Loading {category} shapes…")

    def set_shapes(self, shapes: Sequence[Shape], thumbnails: Sequence[np.ndarray] = ()) -> None:
        """List ``shapes`` with the pictures of the first ones; the others show a blank tile
        until :meth:`set_thumbnails` brings theirs (every shape can be clicked at once)."""
        self.list.clear()
        self._shapes = list(shapes)
        self._thumbnailed = [False] * len(self._shapes)
        placeholder = self._placeholder()
        for i, shape in enumerate(self._shapes):
            item = QListWidgetItem(placeholder, "")
            item.setData(Qt.ItemDataRole.UserRole, i)
            parts = [a.replace("_", " ") for a, on in shape.attributes.items() if on]
            item.setToolTip(f"{shape.category} #{shape.seed}" + (f": {', '.join(parts)}" if parts else ""))
            self.list.addItem(item)
        self.set_thumbnails(0, list(thumbnails))
        self.status.setText(f"{len(shapes)} {self.category()} shapes: click one to explore it.")

    def set_thumbnails(self, start: int, thumbnails: list[np.ndarray]) -> None:
        """Give shapes ``start``, ``start + 1``, … their pictures."""
        for i, thumb in enumerate(thumbnails, start):
            item = self.list.item(i)
            if item is None:
                break
            item.setIcon(QIcon(array_to_pixmap(thumb)))
            self._thumbnailed[i] = True

    def thumbnail_count(self) -> int:
        """How many listed shapes have their picture (the rest show a blank tile)."""
        return sum(self._thumbnailed)

    def _placeholder(self) -> QIcon:
        if self._placeholder_icon is None:
            side = self.config.thumb_size
            pixmap = QPixmap(side, side)
            pixmap.fill(QColor(*self.config.placeholder_colour))
            self._placeholder_icon = QIcon(pixmap)
        return self._placeholder_icon

    def set_message(self, text: str) -> None:
        self.status.setText(text)

    def shapes(self) -> list[Shape]:
        return list(self._shapes)

    def item_rect_center(self, index: int):
        """Where demo ``index`` is, in the list's viewport coordinates (for clicks in tests)."""
        return self.list.visualItemRect(self.list.item(index)).center()

    def _item_clicked(self, item: QListWidgetItem) -> None:
        index = item.data(Qt.ItemDataRole.UserRole)
        if index is not None and 0 <= int(index) < len(self._shapes):
            self.shapeChosen.emit(self._shapes[int(index)])
