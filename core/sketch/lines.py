"""From depth and normal buffers to clean strokes: the line-drawing half of the sketch renderer.

Edges are the union of four detectors, each catching what a designer would draw:

* silhouette: object pixels next to background;
* occluding contours: a depth step between neighbours larger than the surface's own
  slope explains (a leg in front of the seat);
* creases: neighbouring normals more than ``crease_deg`` apart (box edges, a leg meeting
  the seat);
* OpenCV Canny (3x3 Gaussian blur, thresholds 20/180 as in the paper's "render, then
  Canny" sketches) on the camera-space normal map, which also catches rounded edges
  whose normals turn over a few pixels (marching-cubes meshes).

Edges found on the supersampled grid are pooled to the output grid, then cleaned to one
consistent width: speckles are dropped, near-parallel double responses merged, the
result thinned to one-pixel centre lines and redrawn with a round pen of
``line_width_px`` (scaled with the image, rounded to whole pixels: a binary image cannot
hold fractional widths).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from core.sketch.raster import Raster
from core.sketch.style import SketchStyle

NORMAL_GAIN = 127.5  # normal map encoding: (n + 1) * gain, 8-bit
SLOPE_CAP = 6.0  # depth slope (per pixel, in pixel sizes) beyond which a surface counts as grazing
SLOPE_SLACK = 1.5  # how much of the expected depth change between neighbours to tolerate
CANNY_SUPPRESS_PX = 5  # a Canny pixel this close (box side, working pixels) to a geometric edge is a duplicate
CROP_PAD = 4  # output pixels of paper kept around the object (beyond the pen's reach) while drawing


def _neighbour_pairs(valid: np.ndarray):
    """Slices for (p, q) pairs of right and down neighbours, both covered."""
    for p, q in (
        ((slice(None), slice(None, -1)), (slice(None), slice(1, None))),
        ((slice(None, -1), slice(None)), (slice(1, None), slice(None))),
    ):
        yield p, q, valid[p] & valid[q]


def silhouette(mask: np.ndarray) -> np.ndarray:
    """Object pixels with a 4-neighbour on the background (or on the image border)."""
    m = mask.astype(np.uint8)
    cross = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
    inner = cv2.erode(m, cross, borderType=cv2.BORDER_CONSTANT, borderValue=0)
    return mask & (inner == 0)


def depth_edges(raster: Raster, style: SketchStyle) -> np.ndarray:
    """Occluding contours: the nearer side of a depth step between neighbouring pixels."""
    depth = raster.depth
    cam = raster.normal
    pixel = 1.0 / raster.view.pixels_per_unit(raster.size)
    nz = np.maximum(np.abs(cam[..., 2]), 1.0 / SLOPE_CAP)
    out = np.zeros(depth.shape, bool)
    depth = np.where(raster.mask, depth, 0.0)  # background pairs are masked out anyway
    for axis, (p, q, both) in enumerate(_neighbour_pairs(raster.mask)):
        slope = np.abs(cam[..., axis]) / nz  # |dz/dx| (or |dz/dy|) of the surface, per unit
        allowed = style.depth_jump + SLOPE_SLACK * pixel * np.maximum(slope[p], slope[q])
        dz = depth[q] - depth[p]
        jump = both & (np.abs(dz) > allowed)
        out[p] |= jump & (dz > 0)  # p is nearer
        out[q] |= jump & (dz < 0)
    return out


def crease_edges(raster: Raster, style: SketchStyle) -> np.ndarray:
    """Creases: neighbouring surface normals further apart than ``style.crease_deg``."""
    planes = np.moveaxis(raster.normal, -1, 0).copy()  # (3, H, W): contiguous channels
    cos_limit = math.cos(math.radians(style.crease_deg))
    out = np.zeros(raster.mask.shape, bool)
    for p, q, both in _neighbour_pairs(raster.mask):
        dot = planes[0][p] * planes[0][q] + planes[1][p] * planes[1][q] + planes[2][p] * planes[2][q]
        out[p] |= both & (dot < cos_limit)
    return out


def normal_map(raster: Raster) -> np.ndarray:
    """8-bit camera-space normal image; the background reads as a surface facing the viewer."""
    cam = raster.normal.copy()
    cam[~raster.mask] = (0.0, 0.0, 1.0)
    return np.clip((cam + 1.0) * NORMAL_GAIN, 0, 255).astype(np.uint8)


def canny_edges(raster: Raster, style: SketchStyle) -> np.ndarray:
    """The paper's detector: Canny after a small Gaussian blur, here on the normal map."""
    img = cv2.GaussianBlur(normal_map(raster), (style.blur_ksize, style.blur_ksize), 0)
    return cv2.Canny(img, style.canny_low, style.canny_high) > 0


def edge_map(raster: Raster, style: SketchStyle) -> np.ndarray:
    """Union of all detectors at the raster's resolution (bool).

    The geometric detectors all mark the same side of a line (the object's, the nearer
    surface's); Canny's responses sit a pixel either way, so where a geometric edge is
    already near, Canny's copy is dropped and only its extra lines are kept.
    """
    geometric = silhouette(raster.mask) | depth_edges(raster, style) | crease_edges(raster, style)
    near = cv2.dilate(geometric.astype(np.uint8), np.ones((CANNY_SUPPRESS_PX, CANNY_SUPPRESS_PX), np.uint8)) > 0
    return geometric | (canny_edges(raster, style) & ~near)


def _drop_small(binary: np.ndarray, min_pixels: float) -> np.ndarray:
    count, labels, stats, _ = cv2.connectedComponentsWithStats(binary.astype(np.uint8), connectivity=8)
    if count <= 1:
        return binary.astype(bool)
    big = stats[:, cv2.CC_STAT_AREA] >= min_pixels
    big[0] = False
    return big[np.asarray(labels)]  # OpenCV's stubs type labels as a Mat


def pool(edges: np.ndarray, factor: int) -> np.ndarray:
    """Any-pooling by ``factor`` (a supersampled edge map to the output grid)."""
    if factor == 1:
        return edges
    h, w = edges.shape
    return np.asarray(edges.reshape(h // factor, factor, w // factor, factor).any(axis=(1, 3)))


def centre_lines(edges: np.ndarray, style: SketchStyle, size: int) -> np.ndarray:
    """One-pixel centre lines of an output-resolution edge map, without speckles."""
    min_px = style.min_stroke_px * style.scaled(size)
    kept = _drop_small(edges, min_px)
    skeleton = cv2.ximgproc.thinning(kept.astype(np.uint8) * 255) > 0
    return _drop_small(skeleton, min_px)


def pen_kernel(width_px: float) -> np.ndarray:
    """Disk-shaped pen of a whole number of pixels; even widths centre on a pixel corner."""
    w = max(1, round(width_px))
    centre = 0.5 if w % 2 == 0 else 0.0
    r = w / 2.0
    offsets = np.arange(-(w // 2), w // 2 + 1, dtype=np.float64)
    dy, dx = np.meshgrid(offsets, offsets, indexing="ij")
    inside = (dx - centre) ** 2 + (dy - centre) ** 2 <= r * r + 1e-9
    rows, cols = np.flatnonzero(inside.any(axis=1)), np.flatnonzero(inside.any(axis=0))
    return inside[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1].astype(np.uint8)


def draw_strokes(skeleton: np.ndarray, size: int, style: SketchStyle) -> np.ndarray:
    """Strokes of ``style.line_width_px`` (at 256 px, scaled to ``size``) along centre lines."""
    kernel = pen_kernel(style.line_width_px * style.scaled(size))
    anchor = (0, 0) if kernel.shape[0] % 2 == 0 else (-1, -1)
    return cv2.dilate(skeleton.astype(np.uint8), kernel, anchor=anchor) > 0


def sketch_from_raster(raster: Raster, size: int, style: SketchStyle) -> np.ndarray:
    """The (size, size) uint8 sketch (ink on paper) of a rasterised shape."""
    factor = raster.size // size
    out = np.full((size, size), np.uint8(style.paper), np.uint8)
    pad = CROP_PAD + math.ceil(style.line_width_px * style.scaled(size))  # room for the pen
    box = raster.bbox(pad=pad * factor)
    if box is None:
        return out
    # Work on the object's bounding box (aligned to the output grid): most of the image is paper.
    r0, r1 = box[0].start // factor * factor, -(-box[0].stop // factor) * factor
    c0, c1 = box[1].start // factor * factor, -(-box[1].stop // factor) * factor
    crop = raster.crop(slice(r0, r1), slice(c0, c1))
    edges = pool(edge_map(crop, style), factor)
    ink = draw_strokes(centre_lines(edges, style, size), size, style)
    out[r0 // factor : r1 // factor, c0 // factor : c1 // factor][ink] = np.uint8(style.ink)
    return out
