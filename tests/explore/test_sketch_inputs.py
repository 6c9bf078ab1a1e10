"""Sketches as designers bring them: imported at another size, drawn with a thick or a thin pen.

Each must give a sketch direction (a finite, non-zero Δ) through the same reading the CLI and
the app use (core.explore.headless.read_sketch: any size, alpha on white, padded square).
How well such sketches steer is the bench's to measure; here they must be read at all.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from core.explore import load_explorer
from core.explore.headless import read_sketch
from core.shapes import toggle

# armrests drawn over the chair's sketch, in the 256-pixel sketch's coordinates
ARM_STROKES = [[(70, 150), (70, 120), (180, 120), (180, 150)], [(80, 118), (170, 118)]]


@pytest.fixture(scope="module")
def chair_start():
    chair = load_explorer("chair")
    shape = chair.demo_shapes(1)[0]
    if shape.attributes["armrests"]:
        shape = toggle(shape, "armrests")
    return chair, chair.start(shape)


def _drawn(sketch: np.ndarray, size: tuple[int, int], pen_px: int) -> np.ndarray:
    """The sketch scaled onto a page of ``size`` (w, h) with the armrests drawn at ``pen_px``."""
    w, h = size
    side = min(w, h)
    page = np.full((h, w), 255, np.uint8)
    x0, y0 = (w - side) // 2, (h - side) // 2
    page[y0 : y0 + side, x0 : x0 + side] = cv2.resize(sketch, (side, side), interpolation=cv2.INTER_AREA)
    k = side / sketch.shape[0]
    for stroke in ARM_STROKES:
        pts = np.array([[x0 + k * x, y0 + k * y] for x, y in stroke], np.int32)
        cv2.polylines(page, [pts], False, 0, thickness=pen_px, lineType=cv2.LINE_AA)
    return page


@pytest.mark.parametrize(
    "size,pen_px",
    [((700, 500), 6), ((256, 256), 1), ((1024, 1024), 14), ((300, 420), 2)],
    ids=["imported-700x500", "thin-pen-1px", "thick-pen-at-1024", "tablet-portrait"],
)
def test_any_page_size_and_pen_gives_a_sketch_direction(chair_start, tmp_path, size, pen_px):
    chair, start = chair_start
    path = tmp_path / "edited.png"
    cv2.imwrite(str(path), _drawn(start.sketch, size, pen_px))
    edited = read_sketch(path)
    assert edited.shape == start.sketch.shape and edited.dtype == np.uint8
    assert (edited < 128).sum() > (start.sketch < 128).sum() * 0.5  # the drawing survived the reading
    d = chair.sketch_direction(start, edited)
    assert d.mode == "sketch" and np.isfinite(d.vector).all() and float(np.linalg.norm(d.vector)) > 0
