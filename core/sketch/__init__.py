"""Sketches of shapes (the paper's rendered sketch images I_i), headless and deterministic.

The paper pairs every training shape with a sketch: render it, run Canny. Here the
rendering is a bit-exact numpy rasteriser (:mod:`core.sketch.raster`), the lines come
from depth, normal and Canny edges cleaned to one width (:mod:`core.sketch.lines`), in
a canonical three-quarter view per category (:mod:`core.sketch.views`), in one shared
style (:mod:`core.sketch.style`) that the app's canvas pen also uses.
:mod:`core.sketch.augment` makes training sketches look hand-drawn.
"""

from core.sketch.augment import HandDrawn, hand_drawn
from core.sketch.errors import EmptySketchWarning, SketchWarning
from core.sketch.measure import drawing_distance, ink_fraction, stroke_width
from core.sketch.raster import Raster, ShadingNormals, corner_normals, crease_normals, rasterize
from core.sketch.render import as_mesh, render_shaded, render_sketch, render_sketches
from core.sketch.style import DEFAULT_STYLE, ShadedStyle, SketchStyle, pen_width_px
from core.sketch.views import CANONICAL_VIEWS, DEFAULT_VIEW, View, augmentation_views, canonical_view

__all__ = [
    "CANONICAL_VIEWS",
    "DEFAULT_STYLE",
    "DEFAULT_VIEW",
    "EmptySketchWarning",
    "HandDrawn",
    "Raster",
    "ShadedStyle",
    "ShadingNormals",
    "SketchStyle",
    "SketchWarning",
    "View",
    "as_mesh",
    "augmentation_views",
    "canonical_view",
    "corner_normals",
    "crease_normals",
    "drawing_distance",
    "hand_drawn",
    "ink_fraction",
    "pen_width_px",
    "rasterize",
    "render_shaded",
    "render_sketch",
    "render_sketches",
    "stroke_width",
]
