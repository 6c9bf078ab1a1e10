"""How a sketch looks: one style shared by the renderer and the app's canvas pen.

Training sketches (what the vision-language encoder E_I sees), the sketch the user edits
in the app and the sketches rendered for automatic alpha selection must look alike, or
the CLIP code of a user's edit lands away from the training codes. So the stroke width,
ink and paper values live here once, and the canvas pen asks :meth:`SketchStyle.pen_width_px`
for its width instead of choosing its own.
"""

from __future__ import annotations

from dataclasses import dataclass

REFERENCE_SIZE = 256  # widths below are given in pixels of a 256 x 256 sketch


@dataclass(frozen=True)
class SketchStyle:
    """Everything that decides what a rendered sketch looks like.

    Widths and lengths are in pixels of a ``REFERENCE_SIZE`` (256) image and scale with
    the image size; angles are in degrees; depths in unit-cube units.

    Parameters
    ----------
    size
        Default side of the square sketch in pixels.
    line_width_px
        Stroke width at 256 px.
    ink, paper
        Grey values of strokes and background (dark strokes on white).
    supersample
        Find edges on a grid this many times finer, pooled back to the output grid.
        1 (the default) is twice as fast as 2 and draws nearly the same lines at 256 px
        (2 keeps both outlines of very thin parts, which then read as bold lines).
    canny_low, canny_high, blur_ksize
        OpenCV Canny hysteresis thresholds and the Gaussian blur applied before it,
        as in the paper's "render, then Canny" sketches.
    crease_deg
        Neighbouring pixels whose surface normals differ by more than this draw a crease.
    smooth_deg
        Mesh faces within this angle of their vertex's mean normal are shaded smooth
        (cylinders and spheres show no facet lines); sharper corners stay creases.
    depth_jump
        A depth step larger than this (beyond what the surface's own slope explains)
        between neighbouring pixels is an occluding contour.
    min_stroke_px
        Edge fragments shorter than this (at 256 px) are speckle and dropped.
    """

    size: int = 256
    line_width_px: float = 2.0
    ink: int = 0
    paper: int = 255
    supersample: int = 1
    canny_low: int = 20
    canny_high: int = 180
    blur_ksize: int = 3
    crease_deg: float = 35.0
    smooth_deg: float = 30.0
    depth_jump: float = 0.02
    min_stroke_px: float = 5.0

    def __post_init__(self) -> None:
        if int(self.size) < 16:
            raise ValueError(f"SketchStyle.size must be at least 16 px, got {self.size}")
        if not 0.5 <= float(self.line_width_px) <= 16:
            raise ValueError(f"SketchStyle.line_width_px must be in [0.5, 16], got {self.line_width_px}")
        if int(self.supersample) not in (1, 2, 3, 4):
            raise ValueError(f"SketchStyle.supersample must be 1..4, got {self.supersample}")
        for name in ("ink", "paper"):
            if not 0 <= int(getattr(self, name)) <= 255:
                raise ValueError(f"SketchStyle.{name} must be a grey value 0..255")
        if self.ink == self.paper:
            raise ValueError("SketchStyle.ink and SketchStyle.paper must differ")
        if self.blur_ksize % 2 != 1:
            raise ValueError(f"SketchStyle.blur_ksize must be odd, got {self.blur_ksize}")
        if not 0 <= self.canny_low <= self.canny_high:
            raise ValueError("SketchStyle needs 0 <= canny_low <= canny_high")

    def pen_width_px(self, canvas_size: int) -> float:
        """Stroke width, in pixels of a ``canvas_size`` square, that matches rendered sketches."""
        return pen_width_px(canvas_size, self)

    def scaled(self, size: int) -> float:
        """Factor from reference (256 px) lengths to lengths in a ``size`` image."""
        return float(size) / REFERENCE_SIZE


DEFAULT_STYLE = SketchStyle()


def pen_width_px(canvas_size: int, style: SketchStyle | None = None) -> float:
    """Pen width for a square canvas of ``canvas_size`` pixels, so strokes match training sketches.

    The canvas shows the sketch scaled to ``canvas_size``; a user stroke of this width
    becomes, once the canvas is resized to the sketch size, a stroke as wide as the
    renderer's (``style.line_width_px`` at 256 px).
    """
    if canvas_size <= 0:
        raise ValueError(f"canvas_size must be positive, got {canvas_size}")
    style = style or DEFAULT_STYLE
    return float(style.line_width_px) * float(canvas_size) / REFERENCE_SIZE


@dataclass(frozen=True)
class ShadedStyle:
    """Look of :func:`core.sketch.render_shaded` pictures (contact sheets, thumbnails).

    ``light`` is a direction in camera coordinates (x right, y up, z towards the viewer):
    from the upper left, in front.
    """

    background: tuple[int, int, int] = (246, 246, 243)
    colour: tuple[int, int, int] = (176, 190, 210)
    ambient: float = 0.35
    diffuse: float = 0.7
    light: tuple[float, float, float] = (-0.45, 0.6, 0.65)
    supersample: int = 2
