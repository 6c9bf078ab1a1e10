"""The canvas's edits as data (strokes and page replacements), replayed at any size for export.

The canvas draws into a 256 px sketch, the engine's size; a designer's export is larger. So the
canvas also keeps the list of what it did since the rendered sketch, and :func:`replay` draws
that list again over the input rendered at the export's size: the strokes come out sharp, not
as scaled-up pixels. Qt-free (OpenCV), so that it runs on the worker thread.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from core.sketch.style import DEFAULT_STYLE, SketchStyle

SUBPIXEL_BITS = 4  # stroke points are drawn with 1/16 px precision


@dataclass(frozen=True)
class Stroke:
    """One pen or eraser stroke, in sketch pixels."""

    erasing: bool
    width: float
    points: tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class Replace:
    """The page replaced: by the rendered sketch (``image`` None: a reset) or by an image."""

    image: np.ndarray | None = None


Edit = Stroke | Replace


def scaled(image: np.ndarray, size: int, style: SketchStyle | None = None) -> np.ndarray:
    """A binary sketch resized to ``size`` px and made binary again (ink where it is darker than mid-grey)."""
    style = style or DEFAULT_STYLE
    up = cv2.resize(np.ascontiguousarray(image, dtype=np.uint8), (size, size), interpolation=cv2.INTER_LINEAR)
    return np.where(up < 128, style.ink, style.paper).astype(np.uint8)


def replay(edits: tuple[Edit, ...], rendered: np.ndarray, sketch_size: int, style: SketchStyle | None = None) -> np.ndarray:
    """The edited sketch at the size of ``rendered`` (the input's sketch rendered at that size):
    ``edits``, made on a ``sketch_size`` canvas, drawn again on it, scaled."""
    style = style or DEFAULT_STYLE
    size = int(rendered.shape[0])
    scale = size / float(sketch_size)
    page = _copy(rendered)
    for edit in edits:
        if isinstance(edit, Replace):
            page = _copy(rendered) if edit.image is None else scaled(edit.image, size, style)
            continue
        grey = int(style.paper if edit.erasing else style.ink)
        thickness = max(1, round(edit.width * scale))
        pts = np.round(np.asarray(edit.points, np.float64) * scale * (1 << SUBPIXEL_BITS)).astype(np.int32)
        if len(pts) == 1:
            centre = (int(pts[0, 0]), int(pts[0, 1]))
            cv2.circle(page, centre, max(1, thickness // 2) << SUBPIXEL_BITS, grey, -1, cv2.LINE_8, SUBPIXEL_BITS)
        else:
            cv2.polylines(page, [pts.reshape(-1, 1, 2)], False, grey, thickness, cv2.LINE_8, SUBPIXEL_BITS)
    return page


def _copy(rendered: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(rendered, dtype=np.uint8).copy()
