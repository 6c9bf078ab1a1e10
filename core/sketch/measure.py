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
    to_a = cv2.distanceTransform((~ink_a).astype(np.uint8), cv2.DIST_L2, 3)
    to_b = cv2.distanceTransform((~ink_b).astype(np.uint8), cv2.DIST_L2, 3)
    return float(to_b[ink_a].mean() + to_a[ink_b].mean()) / 2.0


EDIT_MARGIN_PX = 2.0  # ink within this of the other drawing's ink counts as unchanged
EDIT_REACH_PX = 6.0  # the edited region: the changed strokes, widened by this
EDIT_WHOLE_WEIGHT = 0.25  # how much the rest of the drawing counts beside the edited region


def edit_region(original: np.ndarray, edited: np.ndarray, style: SketchStyle = DEFAULT_STYLE) -> tuple[np.ndarray, np.ndarray]:
    """The strokes an edit drew (ink of ``edited`` away from ``original``'s) and erased (the other
    way round), as boolean masks."""
    ink_o, ink_e = ink_mask(original, style), ink_mask(edited, style)
    to_o = cv2.distanceTransform((~ink_o).astype(np.uint8), cv2.DIST_L2, 3)
    to_e = cv2.distanceTransform((~ink_e).astype(np.uint8), cv2.DIST_L2, 3)
    return ink_e & (to_o > EDIT_MARGIN_PX), ink_o & (to_e > EDIT_MARGIN_PX)


def edit_distance(candidate: np.ndarray, edited: np.ndarray, original: np.ndarray, style: SketchStyle = DEFAULT_STYLE) -> float:
    """How far a candidate's drawing is from showing the edit that turned ``original`` into ``edited``,
    in pixels: judged where the edit acts, not over the whole drawing (where the unchanged rest
    outweighs a small drawn part, so that a candidate without the part can score best).

    Within the edited region (the drawn and erased strokes, widened by ``EDIT_REACH_PX``): the mean
    distance from each drawn stroke pixel to the candidate's ink (is the part there?) plus the mean
    distance from the candidate's ink to the edited drawing's (is there more, or is an erased
    stroke still there?); plus ``EDIT_WHOLE_WEIGHT`` × the whole drawing's distance. Without a
    visible change it is :func:`drawing_distance`; ``inf`` for a blank candidate.
    """
    whole = drawing_distance(candidate, edited, style)
    drawn, erased = edit_region(original, edited, style)
    if not (drawn.any() or erased.any()) or not np.isfinite(whole):
        return whole
    changed = (drawn | erased).astype(np.uint8)
    region = cv2.distanceTransform(1 - changed, cv2.DIST_L2, 3) <= EDIT_REACH_PX
    ink_c, ink_e = ink_mask(candidate, style), ink_mask(edited, style)
    to_c = cv2.distanceTransform((~ink_c).astype(np.uint8), cv2.DIST_L2, 3)
    to_e = cv2.distanceTransform((~ink_e).astype(np.uint8), cv2.DIST_L2, 3)
    shown = float(to_c[drawn].mean()) if drawn.any() else 0.0
    inside = ink_c & region
    extra = float(to_e[inside].mean()) if inside.any() else 0.0
    return shown + extra + EDIT_WHOLE_WEIGHT * whole
