"""The sketch canvas: the input's rendered sketch, edited with pen and eraser, undoable.

The sketch lives in a ``sketch_size`` square grey ``QImage`` (paper 255, ink 0), the
same size and style as the engine's rendered sketches; the widget shows it scaled. The
pen's width is :func:`core.sketch.style.pen_width_px` of that size, and strokes are drawn
without anti-aliasing, so an edit looks like the binary sketches the encoder was trained on.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from PySide6.QtCore import QPointF, QRectF, QSize, Qt, QTimer, Signal
from PySide6.QtGui import (
    QColor,
    QImage,
    QMouseEvent,
    QPainter,
    QPaintEvent,
    QPen,
    QUndoCommand,
    QUndoStack,
)
from PySide6.QtWidgets import QSizePolicy, QWidget

from app.sketch_edits import Edit, Replace, Stroke
from core.sketch.style import DEFAULT_STYLE, SketchStyle, pen_width_px

TOOLS = ("pen", "eraser")
CANVAS_HINT = "Left button draws, right button erases. Ctrl+Z undoes a stroke, Ctrl+R goes back to the rendered sketch."


@dataclass(frozen=True)
class CanvasConfig:
    """Look and timing of the canvas."""

    sketch_size: int = 256  # side of the edited sketch in pixels (the engine's sketch size)
    eraser_factor: float = 6.0  # eraser width in pen widths
    live_delay_ms: int = 300  # "live sketch" fires this long after the last change
    overlay_colour: tuple[int, int, int] = (60, 120, 220)
    overlay_opacity: float = 0.35
    margin_colour: tuple[int, int, int] = (246, 246, 243)  # the 3D view's background: one stage
    border_colour: tuple[int, int, int] = (200, 200, 196)
    min_side_px: int = 192
    hint_colour: tuple[int, int, int] = (110, 110, 116)


def to_qimage(array: np.ndarray) -> QImage:
    """A grey (H, W) uint8 array as an owned Grayscale8 QImage."""
    array = np.ascontiguousarray(array, dtype=np.uint8)
    if array.ndim != 2:
        raise ValueError(f"a sketch is a (H, W) grey image, got shape {array.shape}")
    h, w = array.shape
    return QImage(array.data, w, h, w, QImage.Format.Format_Grayscale8).copy()


def to_array(image: QImage) -> np.ndarray:
    """A Grayscale8 QImage as an owned (H, W) uint8 array."""
    if image.format() != QImage.Format.Format_Grayscale8:
        image = image.convertToFormat(QImage.Format.Format_Grayscale8)
    h, w, bpl = image.height(), image.width(), image.bytesPerLine()
    return np.frombuffer(image.constBits(), dtype=np.uint8).reshape(h, bpl)[:, :w].copy()


class _ImageEdit(QUndoCommand):
    """One stroke (or a reset): the sketch, and the list of edits since the rendered sketch, before and after."""

    def __init__(
        self, canvas: SketchCanvas, before: tuple[QImage, tuple[Edit, ...]], after: tuple[QImage, tuple[Edit, ...]], text: str
    ) -> None:
        super().__init__(text)
        self._canvas, self._before, self._after = canvas, before, after
        self._applied = True  # the stroke is already on the canvas when pushed

    def redo(self) -> None:
        if self._applied:
            self._applied = False
            return
        self._canvas._replace_image(*self._after)

    def undo(self) -> None:
        self._canvas._replace_image(*self._before)


class SketchCanvas(QWidget):
    """Pen-and-eraser editor of a square grey sketch.

    Signals
    -------
    sketchEdited(np.ndarray)
        After every stroke, undo, redo and reset: the edited sketch, (H, W) uint8.
    liveSketch(np.ndarray)
        The same, ``live_delay_ms`` after the last change (debounced), for live updates.
    strokeDrawn()
        After a pen or eraser stroke by the user (not an undo, reset or restore).
    """

    sketchEdited = Signal(object)
    liveSketch = Signal(object)
    strokeDrawn = Signal()

    def __init__(
        self, config: CanvasConfig | None = None, style: SketchStyle | None = None, parent: QWidget | None = None
    ) -> None:
        super().__init__(parent)
        self.config = config or CanvasConfig()
        self.sketch_style = style or DEFAULT_STYLE
        size = self.config.sketch_size
        self.undo_stack = QUndoStack(self)
        self._original = np.full((size, size), self.sketch_style.paper, np.uint8)
        self._image = to_qimage(self._original)
        self._overlay_image = self._make_overlay(self._original)
        self._overlay = False
        self._tool = "pen"
        self._stroke_before: QImage | None = None
        self._stroke_points: list[tuple[float, float]] = []
        self._edits: tuple[Edit, ...] = ()  # since the rendered sketch: what export replays at print size
        self._last_point: QPointF | None = None
        self._erasing = False
        self._live_timer = QTimer(self)
        self._live_timer.setSingleShot(True)
        self._live_timer.setInterval(self.config.live_delay_ms)
        self._live_timer.timeout.connect(lambda: self.liveSketch.emit(self.sketch()))
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Expanding)
        self.setMinimumSize(self.config.min_side_px, self.config.min_side_px)
        self.setCursor(Qt.CursorShape.CrossCursor)
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
        self.setToolTip("Draw with the left button; the right button erases.")

    # --- state ---------------------------------------------------------------------------

    @property
    def sketch_size(self) -> int:
        return self.config.sketch_size

    def pen_width(self) -> float:
        """Pen width in sketch pixels: the shared style's width for a sketch of this size."""
        return pen_width_px(self.sketch_size, self.sketch_style)

    def eraser_width(self) -> float:
        return self.pen_width() * self.config.eraser_factor

    @property
    def tool(self) -> str:
        return self._tool

    def set_tool(self, tool: str) -> None:
        if tool not in TOOLS:
            raise ValueError(f"unknown tool {tool!r}: choose one of {', '.join(TOOLS)}")
        self._tool = tool

    def set_sketch(self, sketch: np.ndarray) -> None:
        """Show a new input's rendered sketch; it becomes the original and the undo history is cleared."""
        sketch = self._fit(sketch)
        self._original = sketch.copy()
        self._overlay_image = self._make_overlay(sketch)
        self.undo_stack.clear()
        self._image = to_qimage(sketch)
        self._edits = ()
        self._live_timer.stop()
        self.update()

    def set_edited(self, sketch: np.ndarray) -> None:
        """Replace the edited sketch (a restored session) as one undoable step."""
        fitted = self._fit(sketch)
        self._apply(to_qimage(fitted), "Restore sketch", Replace(fitted))

    def sketch(self) -> np.ndarray:
        """The edited sketch I', (H, W) uint8, paper 255, ink 0."""
        return to_array(self._image)

    def edits(self) -> tuple[Edit, ...]:
        """The strokes and replacements that turn the rendered sketch into :meth:`sketch`."""
        return self._edits

    def original(self) -> np.ndarray:
        """The rendered sketch I of the input."""
        return self._original.copy()

    def is_edited(self) -> bool:
        return not np.array_equal(self.sketch(), self._original)

    def is_blank(self) -> bool:
        return bool(np.all(self.sketch() == self.sketch_style.paper))

    def reset(self) -> None:
        """Back to the rendered sketch (undoable)."""
        if self.is_edited():
            self._apply(to_qimage(self._original), "Reset sketch", Replace(None))

    def clear(self) -> None:
        """An empty page (undoable), to draw from scratch."""
        blank = np.full_like(self._original, self.sketch_style.paper)
        if not np.array_equal(self.sketch(), blank):
            self._apply(to_qimage(blank), "Clear sketch", Replace(blank))

    @property
    def overlay(self) -> bool:
        return self._overlay

    def set_overlay(self, on: bool) -> None:
        """Show the original sketch faintly under the edit."""
        self._overlay = bool(on)
        self.update()

    def _fit(self, sketch: np.ndarray) -> np.ndarray:
        sketch = np.asarray(sketch)
        if sketch.ndim != 2:
            raise ValueError(f"a sketch is a (H, W) grey image, got shape {sketch.shape}")
        size = self.sketch_size
        if sketch.shape != (size, size):
            sketch = cv2.resize(sketch.astype(np.uint8), (size, size), interpolation=cv2.INTER_AREA)
            sketch = np.where(sketch < 128, self.sketch_style.ink, self.sketch_style.paper)
        return sketch.astype(np.uint8)

    def _make_overlay(self, sketch: np.ndarray) -> QImage:
        r, g, b = self.config.overlay_colour
        h, w = sketch.shape
        rgba = np.zeros((h, w, 4), np.uint8)
        rgba[..., 0], rgba[..., 1], rgba[..., 2] = r, g, b
        rgba[..., 3] = np.where(sketch < 128, int(255 * self.config.overlay_opacity), 0)
        return QImage(rgba.data, w, h, 4 * w, QImage.Format.Format_RGBA8888).copy()

    def _apply(self, after: QImage, text: str, edit: Edit) -> None:
        before = (self._image.copy(), self._edits)
        self._image, self._edits = after, (*self._edits, edit)
        self.undo_stack.push(_ImageEdit(self, before, (after.copy(), self._edits), text))
        self._changed()

    def _replace_image(self, image: QImage, edits: tuple[Edit, ...]) -> None:  # from undo/redo
        self._image, self._edits = image.copy(), edits
        self._changed()

    def _changed(self) -> None:
        self.update()
        self.sketchEdited.emit(self.sketch())
        self._live_timer.start()

    # --- geometry ------------------------------------------------------------------------

    def sizeHint(self) -> QSize:
        return QSize(self.sketch_size * 2, self.sketch_size * 2)

    def target_rect(self) -> QRectF:
        """Where the sketch is drawn in the widget: the largest square, centred across and at
        the top (the room below holds a hint)."""
        side = float(min(self.width(), self.height()))
        return QRectF((self.width() - side) / 2, 0.0, side, side)

    def to_sketch(self, pos: QPointF) -> QPointF:
        """Widget coordinates to sketch pixel coordinates."""
        rect = self.target_rect()
        scale = self.sketch_size / max(rect.width(), 1.0)
        return QPointF((pos.x() - rect.x()) * scale, (pos.y() - rect.y()) * scale)

    def to_widget(self, point: QPointF) -> QPointF:
        """Sketch pixel coordinates to widget coordinates (tests draw through this)."""
        rect = self.target_rect()
        scale = rect.width() / self.sketch_size
        return QPointF(rect.x() + point.x() * scale, rect.y() + point.y() * scale)

    # --- drawing -------------------------------------------------------------------------

    def _pen(self, eraser: bool) -> QPen:
        grey = self.sketch_style.paper if eraser else self.sketch_style.ink
        width = self.eraser_width() if eraser else self.pen_width()
        return QPen(QColor(grey, grey, grey), width, Qt.PenStyle.SolidLine, Qt.PenCapStyle.RoundCap, Qt.PenJoinStyle.RoundJoin)

    def _draw(self, a: QPointF, b: QPointF) -> None:
        painter = QPainter(self._image)
        painter.setRenderHint(QPainter.RenderHint.Antialiasing, False)  # binary strokes, like the renderer's
        painter.setPen(self._pen(self._erasing))
        if a == b:
            painter.drawPoint(a)
        else:
            painter.drawLine(a, b)
        painter.end()
        self.update()

    def mousePressEvent(self, event: QMouseEvent) -> None:
        if event.button() not in (Qt.MouseButton.LeftButton, Qt.MouseButton.RightButton):
            return super().mousePressEvent(event)
        self._erasing = self._tool == "eraser" or event.button() == Qt.MouseButton.RightButton
        self._stroke_before = self._image.copy()
        self._last_point = self.to_sketch(event.position())
        self._stroke_points = [(self._last_point.x(), self._last_point.y())]
        self._draw(self._last_point, self._last_point)
        event.accept()

    def mouseMoveEvent(self, event: QMouseEvent) -> None:
        if self._stroke_before is None or self._last_point is None:
            return super().mouseMoveEvent(event)
        point = self.to_sketch(event.position())
        self._draw(self._last_point, point)
        self._last_point = point
        self._stroke_points.append((point.x(), point.y()))
        event.accept()

    def mouseReleaseEvent(self, event: QMouseEvent) -> None:
        if self._stroke_before is None or self._last_point is None:
            return super().mouseReleaseEvent(event)
        point = self.to_sketch(event.position())
        self._draw(self._last_point, point)
        self._stroke_points.append((point.x(), point.y()))
        before, self._stroke_before, self._last_point = self._stroke_before, None, None
        if self._image != before:
            text = "Erase" if self._erasing else "Stroke"
            width = self.eraser_width() if self._erasing else self.pen_width()
            edits = (before, self._edits)
            self._edits = (*self._edits, Stroke(self._erasing, width, tuple(self._stroke_points)))
            self.undo_stack.push(_ImageEdit(self, edits, (self._image.copy(), self._edits), text))
            self._changed()
            self.strokeDrawn.emit()
        event.accept()

    def paintEvent(self, event: QPaintEvent) -> None:
        painter = QPainter(self)
        painter.fillRect(self.rect(), QColor(*self.config.margin_colour))
        rect = self.target_rect()
        painter.setRenderHint(QPainter.RenderHint.SmoothPixmapTransform, True)
        painter.drawImage(rect, self._image)
        if self._overlay:
            painter.drawImage(rect, self._overlay_image)
        painter.setPen(QColor(*self.config.border_colour))
        painter.drawRect(rect.adjusted(0, 0, -1, -1))
        below = self.height() - rect.bottom()
        if below >= 2.5 * self.fontMetrics().height():
            painter.setPen(QColor(*self.config.hint_colour))
            hint = QRectF(8, rect.bottom() + 6, self.width() - 16, below - 12)
            painter.drawText(
                hint, int(Qt.AlignmentFlag.AlignHCenter | Qt.AlignmentFlag.AlignTop | Qt.TextFlag.TextWordWrap), CANVAS_HINT
            )
        painter.end()
