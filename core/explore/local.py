"""Local sketch edits: the shape changes where the sketch changed.

An edit I → I' says where as well as what: the strokes that differ. The sketch camera is
orthographic and frames the unit cube the same way for every shape (core.sketch.views), so
each pixel of the drawing is a known ray through the shape space's cube. D_S first decodes
a coarse feature volume V(z) over that cube and then reads it with a small MLP
(core.shape_space.model). A local sketch edit decodes

    V = m · V(F(c̃ + αΔ)) + (1 − m) · V(F(c̃))

with m = 1 on the voxels whose projection falls in the edited region of the drawing and 0
elsewhere: the trajectory c̃ + αΔ of the paper inside the region, the unedited start
outside it. At α = 0 it is D_S(F(c̃)) exactly. Without it the whole shape drifts along the
trajectory (a table's legs and top move when a shelf is drawn in).
"""

from __future__ import annotations

import cv2
import numpy as np

from core.sketch.views import View

INK = 0.5  # a pixel darker than this is ink


def edit_region(sketch: np.ndarray, edited: np.ndarray, pad: int) -> np.ndarray:
    """Where I and I' differ: pixels whose ink changed, widened by ``pad`` px, with the paper
    they enclose (a shelf drawn as an outline takes its inside too). Both are grey images in
    [0, 1] (core.vl.base.check_sketches); I' is resized to I's side if it differs. (S, S) bool."""
    sketch = np.asarray(sketch, np.float32)
    edited = np.asarray(edited, np.float32)
    if edited.shape != sketch.shape:
        edited = cv2.resize(edited, sketch.shape[::-1], interpolation=cv2.INTER_AREA)
    changed: np.ndarray = ((sketch < INK) ^ (edited < INK)).astype(np.uint8)
    if pad > 0:
        changed = cv2.dilate(changed, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * pad + 1, 2 * pad + 1)))
    # paper that the border cannot reach without crossing the region is enclosed by it
    outside = np.ones((changed.shape[0] + 2, changed.shape[1] + 2), np.uint8)
    outside[1:-1, 1:-1] = 1 - changed
    cv2.floodFill(outside, None, (0, 0), 2)
    region: np.ndarray = (changed > 0) | (outside[1:-1, 1:-1] == 1)
    return region


def region_weights(region: np.ndarray, view: View, side: int) -> np.ndarray:
    """m over a ``side``³ feature volume spanning the unit cube (node i at -0.5 + i / (side - 1),
    indexed [x, y, z]): 1 where the node projects into ``region`` in ``view``, else 0."""
    size = region.shape[0]
    axis = np.linspace(-0.5, 0.5, side)
    nodes = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3)
    x, y, _ = view.project(nodes, size)
    inside = (x >= 0) & (x < size) & (y >= 0) & (y < size)
    col = np.clip(np.floor(x).astype(np.int64), 0, size - 1)
    row = np.clip(np.floor(y).astype(np.int64), 0, size - 1)
    weights: np.ndarray = (region[row, col] & inside).astype(np.float32).reshape(side, side, side)
    return weights
