"""Camera views for sketches: the canonical view of each category and training variations.

World convention (fixed by the shape world): right-handed, **y up**, an object's **front
faces +z**, x is the side axis (width, wing span); shapes live in the unit cube
[-0.5, 0.5]^3.

The camera is orthographic (parallel projection, as in technical and design drawings:
no perspective, so a part's size on paper does not depend on its depth and an edit in
the sketch maps to the same region of the shape). A :class:`View` puts the camera on
the unit sphere around the origin:

* ``azimuth_deg`` turns it about +y, starting in front of the object (on +z) and
  going towards +x (the object's left side for someone sitting on the chair; the side
  seen on the right of the drawing from the front): 0 is a front view, 90 a side view
  from +x, 180 a back view.
* ``elevation_deg`` raises it above the horizon (positive: looking down).
* ``roll_deg`` turns the picture about the viewing axis (augmentation only).
* Framing: the projection of the whole unit cube, not the object's own bounding box,
  is fitted into the image with a ``margin`` (fraction of the half-width) on each side,
  then scaled by ``zoom``. Shapes therefore keep comparable scale across a category, and
  a part that grows grows on paper too.

Canonical views (three-quarter front views from the object's right-front, the way a
designer draws these objects; ``zoom`` per category so the largest of 80 generated
shapes fills about 90% of the frame, the same for every shape of the category):

============  =======  =========  =====  =============================================
category      azimuth  elevation  zoom   shows
============  =======  =========  =====  =============================================
chair         35       20         1.25   seat top, back front, armrests, legs, stretchers
table         35       22         1.10   top, apron/drawer front, legs, stretchers, shelf
airplane      35       25         1.45   fuselage, wing and tail planform, engines and
                                         propeller in front of the wing, tail fins
car           50       20         1.45   front and right side, all wheels, roof line
============  =======  =========  =====  =============================================

Airplanes are seen a little higher (25 degrees) because a wing seen at 20 degrees is a
sliver; cars a little more from the side (50) so the wheels and the bed or trunk show.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

DEFAULT_MARGIN = 0.04


@dataclass(frozen=True)
class View:
    """An orthographic camera around the unit cube (see the module docstring for conventions)."""

    azimuth_deg: float = 35.0
    elevation_deg: float = 20.0
    roll_deg: float = 0.0
    zoom: float = 1.0
    margin: float = DEFAULT_MARGIN

    def __post_init__(self) -> None:
        values = (self.azimuth_deg, self.elevation_deg, self.roll_deg, self.zoom, self.margin)
        if not all(math.isfinite(float(v)) for v in values):
            raise ValueError(f"View values must be finite, got {self}")
        if not -90.0 < float(self.elevation_deg) < 90.0:
            raise ValueError(f"View.elevation_deg must be in (-90, 90), got {self.elevation_deg}")
        if float(self.zoom) <= 0:
            raise ValueError(f"View.zoom must be positive, got {self.zoom}")
        if not 0.0 <= float(self.margin) < 0.5:
            raise ValueError(f"View.margin must be in [0, 0.5), got {self.margin}")

    def basis(self) -> np.ndarray:
        """(3, 3) float64 rows: image right, image up, towards the camera (world coordinates)."""
        az, el, roll = (math.radians(float(a)) for a in (self.azimuth_deg, self.elevation_deg, self.roll_deg))
        toward = np.array([math.sin(az) * math.cos(el), math.sin(el), math.cos(az) * math.cos(el)])
        right = np.array([math.cos(az), 0.0, -math.sin(az)])  # cross(world up, toward), normalised
        up = np.cross(toward, right)
        c, s = math.cos(roll), math.sin(roll)
        right, up = c * right + s * up, -s * right + c * up
        return np.stack([right, up, toward])

    def pixels_per_unit(self, size: int) -> float:
        """Image scale: the unit cube's projection, less the margin, fills the image."""
        b = self.basis()
        half_extent = 0.5 * float(max(np.abs(b[0]).sum(), np.abs(b[1]).sum()))
        return 0.5 * size * (1.0 - float(self.margin)) * float(self.zoom) / half_extent

    def project(self, points: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World points (N, 3) -> (x, y, depth): pixel column, pixel row, distance along the view.

        Pixel (i, j) covers [i, i+1) x [j, j+1), its centre at (i + 0.5, j + 0.5); row 0 is
        the top of the image. Smaller depth is nearer the camera.
        """
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        b = self.basis()
        scale = self.pixels_per_unit(size)
        cam = p @ b.T
        x = 0.5 * size + cam[:, 0] * scale
        y = 0.5 * size - cam[:, 1] * scale
        return x, y, -cam[:, 2]

    def project_box(self, lo, hi, size: int) -> tuple[float, float, float, float]:
        """Pixel rectangle (x0, y0, x1, y1) covering an axis-aligned 3D box's projection."""
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        ends = (lo, hi)
        corners = np.array([[ends[i][0], ends[j][1], ends[k][2]] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
        x, y, _ = self.project(corners, size)
        return float(x.min()), float(y.min()), float(x.max()), float(y.max())


DEFAULT_VIEW = View()

CANONICAL_VIEWS: dict[str, View] = {
    "chair": View(azimuth_deg=35.0, elevation_deg=20.0, zoom=1.25),
    "table": View(azimuth_deg=35.0, elevation_deg=22.0, zoom=1.10),
    "airplane": View(azimuth_deg=35.0, elevation_deg=25.0, zoom=1.45),
    "car": View(azimuth_deg=50.0, elevation_deg=20.0, zoom=1.45),
}


@dataclass(frozen=True)
class AugmentationRange:
    """How far training views stray from the canonical one (uniform, deterministic by seed)."""

    azimuth_deg: float = 15.0
    elevation_deg: float = 8.0
    roll_deg: float = 3.0
    zoom: tuple[float, float] = (0.9, 1.05)  # times the canonical zoom
    min_elevation_deg: float = 5.0
    max_elevation_deg: float = 40.0


AUGMENTATION = AugmentationRange()


def canonical_view(category: str | None) -> View:
    """The three-quarter view a category is drawn in; :data:`DEFAULT_VIEW` for ``None``."""
    if category is None:
        return DEFAULT_VIEW
    if not isinstance(category, str):
        raise TypeError(f"category must be a string such as 'chair', got {type(category).__name__}")
    try:
        return CANONICAL_VIEWS[category]
    except KeyError:
        raise ValueError(
            f"no canonical view for category {category!r}: choose one of {', '.join(CANONICAL_VIEWS)} "
            "or pass category=None for the default three-quarter view"
        ) from None


def augmentation_views(category: str | None, n: int, seed: int, spread: AugmentationRange = AUGMENTATION) -> list[View]:
    """``n`` views jittered around the category's canonical view, the same for the same seed.

    The first view is always the canonical one, so a training set built from these
    views contains the view the app renders.
    """
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    base = canonical_view(category)
    rng = np.random.default_rng([int(seed), 0x5EE])
    views = [base] if n else []
    for _ in range(max(n - 1, 0)):
        u = rng.uniform(-1.0, 1.0, size=3)
        zoom = base.zoom * rng.uniform(*spread.zoom)
        el = base.elevation_deg + u[1] * spread.elevation_deg
        el = float(np.clip(el, spread.min_elevation_deg, spread.max_elevation_deg))
        views.append(
            replace(
                base,
                azimuth_deg=float(base.azimuth_deg + u[0] * spread.azimuth_deg),
                elevation_deg=el,
                roll_deg=float(u[2] * spread.roll_deg),
                zoom=float(zoom),
            )
        )
    return views
