"""A sketch as an SVG drawing: the ink's outlines traced into filled paths (even-odd, so holes stay holes).

The outlines are the boundaries of the ink pixels, simplified by at most ``tolerance_px``; at the
page's size the SVG draws what the raster shows, and it scales without steps.
"""

from __future__ import annotations

import cv2
import numpy as np

from core.sketch.measure import ink_mask
from core.sketch.style import DEFAULT_STYLE, SketchStyle


def ink_outlines(sketch: np.ndarray, tolerance_px: float = 0.6, style: SketchStyle = DEFAULT_STYLE) -> list[np.ndarray]:
    """Closed outlines of the ink, (N, 2) float arrays of (x, y) pixel corners, outer and hole boundaries alike."""
    mask = ink_mask(sketch, style).astype(np.uint8)
    # trace pixel corners, not centres: pad, upsample ×2 so a one-pixel line has an area to outline
    big = cv2.resize(mask, (mask.shape[1] * 2, mask.shape[0] * 2), interpolation=cv2.INTER_NEAREST)
    contours, _ = cv2.findContours(big, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_SIMPLE)
    outlines = []
    for contour in contours:
        simple = cv2.approxPolyDP(contour, 2 * tolerance_px, True).reshape(-1, 2).astype(np.float64)
        if len(simple) >= 3:
            outlines.append((simple + 0.5) / 2.0)
    return outlines


def sketch_svg(sketch: np.ndarray, style: SketchStyle = DEFAULT_STYLE, tolerance_px: float = 0.6) -> str:
    """An SVG document of the sketch: one black even-odd path on a white page of the sketch's size."""
    h, w = sketch.shape[:2]
    paths = []
    for outline in ink_outlines(sketch, tolerance_px, style):
        pts = " ".join(f"{x:.1f},{y:.1f}" for x, y in outline)
        paths.append(f"M{pts}Z")
    ink = "#{0:02x}{0:02x}{0:02x}".format(int(style.ink))
    paper = "#{0:02x}{0:02x}{0:02x}".format(int(style.paper))
    body = f'<path fill="{ink}" fill-rule="evenodd" d="{" ".join(paths)}"/>' if paths else ""
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}">\n'
        f'<rect width="{w}" height="{h}" fill="{paper}"/>\n{body}\n</svg>\n'
    )
