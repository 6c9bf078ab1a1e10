"""The shared style: the canvas pen matches the renderer's strokes at any canvas size."""

from __future__ import annotations

import numpy as np
import pytest

from core.sketch import DEFAULT_STYLE, SketchStyle, pen_width_px, stroke_width
from core.sketch.lines import draw_strokes, pen_kernel


def test_defaults():
    assert DEFAULT_STYLE.size == 256
    assert 1.5 <= DEFAULT_STYLE.line_width_px <= 2.5
    assert (DEFAULT_STYLE.canny_low, DEFAULT_STYLE.canny_high, DEFAULT_STYLE.blur_ksize) == (20, 180, 3)
    assert (DEFAULT_STYLE.ink, DEFAULT_STYLE.paper) == (0, 255)


def test_pen_width_scales_with_the_canvas():
    assert pen_width_px(256) == pytest.approx(DEFAULT_STYLE.line_width_px)
    assert pen_width_px(768) == pytest.approx(3 * DEFAULT_STYLE.line_width_px)
    assert SketchStyle(line_width_px=3.0).pen_width_px(512) == pytest.approx(6.0)
    with pytest.raises(ValueError):
        pen_width_px(0)


def test_pen_kernel_widths():
    for width in (1, 2, 3, 4, 5):
        k = pen_kernel(width)
        assert k.shape == (width, width) and k.any(axis=0).all()


@pytest.mark.parametrize("width", [2.0, 3.0, 4.0])
def test_drawn_strokes_have_the_style_width(width):
    skeleton = np.zeros((256, 256), bool)
    skeleton[40, 20:220] = True  # horizontal
    skeleton[60:200, 30] = True  # vertical
    idx = np.arange(60, 200)
    skeleton[idx, idx] = True  # diagonal
    ink = draw_strokes(skeleton, 256, SketchStyle(line_width_px=width))
    img = np.where(ink, 0, 255).astype(np.uint8)
    assert stroke_width(img) == pytest.approx(width, rel=0.15)


def test_validation():
    with pytest.raises(ValueError):
        SketchStyle(line_width_px=0.1)
    with pytest.raises(ValueError):
        SketchStyle(ink=255, paper=255)
    with pytest.raises(ValueError):
        SketchStyle(blur_ksize=4)
