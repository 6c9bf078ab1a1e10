"""Measurements on sketches (ink fraction, stroke width) for tests, checks and the app's pen.

The app checks a user's canvas against the renderer's look with the same functions the
tests use, so "strokes are 2 px wide" means one thing everywhere.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from core.sketch.style import DEFAULT_STYLE, SketchStyle


def ink_mask(sketch: np.ndarray, style: SketchStyle = DEFAULT_STYLE) -> np.ndarray:
    """Boolean mask of the strokes: pixels nearer the ink value than the paper value."""
    img = np.asarray(sketch)
    if img.ndim == 3:
        img = img.mean(axis=2)
    mid = (float(style.ink) + float(style.paper)) / 2.0
    return img < mid if style.ink < style.paper else img > mid


def ink_fraction(sketch: np.ndarray, style: SketchStyle = DEFAULT_STYLE) -> float:
    """Share of the image covered by strokes."""
    return float(ink_mask(sketch, style).mean())


def centre_line_length(skeleton: np.ndarray) -> float:
    """Length in pixels of one-pixel-wide curves: unit steps, plus sqrt(2) for bare diagonals."""
    s = skeleton.astype(bool)
    right = s[:, :-1] & s[:, 1:]
    down = s[:-1, :] & s[1:, :]
    a, b, c, d = s[:-1, :-1], s[:-1, 1:], s[1:, :-1], s[1:, 1:]
    diag = (a & d & ~b & ~c).sum() + (b & c & ~a & ~d).sum()
    return float(right.sum() + down.sum() + math.sqrt(2.0) * diag)


def stroke_width(sketch: np.ndarray, style: SketchStyle = DEFAULT_STYLE) -> float:
    """Mean stroke width in pixels: ink area over centre-line length (0 for a blank sketch)."""
    ink = ink_mask(sketch, style)
    if not ink.any():
        return 0.0
    skeleton = cv2.ximgproc.thinning(ink.astype(np.uint8) * 255) > 0
    length = centre_line_length(skeleton)
    return float(ink.sum()) / max(length, 1.0)


def distance_to_ink(ink: np.ndarray) -> np.ndarray:
    """Each pixel's distance in pixels to the nearest ink pixel of the boolean mask ``ink``."""
    return cv2.distanceTransform((~ink).astype(np.uint8), cv2.DIST_L2, 3)


def drawing_distance(a: np.ndarray, b: np.ndarray, style: SketchStyle = DEFAULT_STYLE) -> float:
    """How far two drawings of one view are apart: the symmetric mean chamfer distance in
    pixels (each ink pixel of one to the nearest ink pixel of the other, averaged both ways).

    0 for the same strokes; a stroke one drawing has and the other lacks adds its distance to
    the nearest stroke there. ``inf`` when either drawing is blank.
    """
    ink_a, ink_b = ink_mask(a, style), ink_mask(b, style)
    if ink_a.shape != ink_b.shape:
        raise ValueError(f"the drawings differ in size: {ink_a.shape} and {ink_b.shape}")
    if not ink_a.any() or not ink_b.any():
        return float("inf")
    return float(distance_to_ink(ink_b)[ink_a].mean() + distance_to_ink(ink_a)[ink_b].mean()) / 2.0


EDIT_MARGIN_PX = 2.0  # ink within this of the other drawing's ink counts as unchanged
EDIT_REACH_PX = 6.0  # the edited region: the changed strokes, widened by this
EDIT_WHOLE_WEIGHT = 0.25  # how much the rest of the drawing counts beside the edited region


def drawn_and_erased(
    original: np.ndarray, edited: np.ndarray, style: SketchStyle = DEFAULT_STYLE
) -> tuple[np.ndarray, np.ndarray]:
    """The strokes an edit drew (ink of ``edited`` away from ``original``'s) and erased (the other
    way round), as boolean masks. (Unlike :func:`core.explore.local.edit_region`, a stroke moved
    by less than ``EDIT_MARGIN_PX`` is no change.)"""
    ink_o, ink_e = ink_mask(original, style), ink_mask(edited, style)
    return ink_e & (distance_to_ink(ink_o) > EDIT_MARGIN_PX), ink_o & (distance_to_ink(ink_e) > EDIT_MARGIN_PX)


class EditedDrawing:
    """An edit I → I', read once, against which candidates' drawings are judged (:meth:`distance`)."""

    def __init__(self, original: np.ndarray, edited: np.ndarray, style: SketchStyle = DEFAULT_STYLE) -> None:
        self.edited, self.style = edited, style
        self.drawn, erased = drawn_and_erased(original, edited, style)
        changed = self.drawn | erased
        self.region = distance_to_ink(changed) <= EDIT_REACH_PX if changed.any() else None
        self.to_edited = distance_to_ink(ink_mask(edited, style))

    def distance(self, candidate: np.ndarray, whole: float | None = None) -> float:
        """How far ``candidate``'s drawing is from showing the edit, in pixels: judged where the
        edit acts, not over the whole drawing (where the unchanged rest outweighs a small drawn
        part, so that a candidate without the part can score best).

        Within the edited region (the drawn and erased strokes, widened by ``EDIT_REACH_PX``): the
        mean distance from each drawn stroke pixel to the candidate's ink (is the part there?) plus
        the mean distance from the candidate's ink to the edited drawing's (is there more, or is an
        erased stroke still there?); plus ``EDIT_WHOLE_WEIGHT`` × the whole drawing's distance
        (``whole``: :func:`drawing_distance` of the candidate and I', when already computed).
        Without a visible change it is the whole drawing's distance; ``inf`` for a blank candidate.
        """
        if whole is None:
            whole = drawing_distance(candidate, self.edited, self.style)
        if self.region is None or not np.isfinite(whole):
            return whole
        ink_c = ink_mask(candidate, self.style)
        shown = float(distance_to_ink(ink_c)[self.drawn].mean()) if self.drawn.any() else 0.0
        inside = ink_c & self.region
        extra = float(self.to_edited[inside].mean()) if inside.any() else 0.0
        return shown + extra + EDIT_WHOLE_WEIGHT * whole


def edit_distance(candidate: np.ndarray, edited: np.ndarray, original: np.ndarray, style: SketchStyle = DEFAULT_STYLE) -> float:
    """:meth:`EditedDrawing.distance` of one candidate (to judge many against one edit, make the
    :class:`EditedDrawing` once)."""
    return EditedDrawing(original, edited, style).distance(candidate)
