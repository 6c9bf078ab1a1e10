"""Which categories a shape's layout allows, read from its SDF grid (y up).

The zero-shot category guess reads a sketch; a sketch of a real armchair or of a stool
can read as "a table" (6 of the 40 meshes of ../shared/realshapes were guessed wrong on
the sketch alone). What tells them apart is plain to measure on the grid's occupancy,
level by level (horizontal slices, as a fraction of the shape's footprint box):

* table: its widest level is at the top (a top covers the footprint: ``top`` ≥ 0.85),
  unless it is stool-like;
* stool-like (a chair without a back): a top level, but taller than wide and standing
  on splayed legs, so the seat covers well under the footprint seen from above;
* chair: stool-like, or a back rising over the seat (the top levels far narrower than the
  widest) and at least ``chair_min_height`` as tall as long;
* car: long and low (height ≤ ``low`` × length), its top narrower than its body;
* airplane: long or wide and low.

On the procedural world's shapes (30 of each category at 48³) every shape's own category is
allowed; on the 40 real meshes (their true up axis) the own category of all 40. Grids are
indexed [x, y, z] over the unit cube, negative inside (:func:`core.shapes.sdf_grid`,
:func:`core.shapes.mesh_sdf.mesh_to_sdf_grid`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RESOLUTION = 48


@dataclass(frozen=True)
class Layout:
    """A shape's proportions and how its levels fill its footprint."""

    height: float  # height over the longer horizontal side
    width: float  # shorter horizontal side over the longer
    top: float  # the fullest of the top 15 % of levels over the fullest level
    footprint: float  # share of the footprint box covered seen from above


@dataclass(frozen=True)
class LayoutRules:
    table_top: float = 0.85
    stool_height: float = 1.1  # a stool is taller than long ...
    stool_footprint: float = 0.7  # ... and its seat covers under this much of its splayed legs' box
    chair_min_height: float = 0.6
    low: float = 0.6  # a car's or an airplane's height over its length, at most
    airplane_footprint: float = 0.9  # an airplane's wings and tail leave part of its box empty seen from above


DEFAULT_RULES = LayoutRules()


def layout(grid: np.ndarray) -> Layout | None:
    """The layout of an SDF grid (y up), or None when it holds nothing inside."""
    grid = np.asarray(grid)
    occupied = grid < 0.5 / (grid.shape[1] - 1)  # within half a node spacing: a slab thinner than that is still there
    where = np.argwhere(occupied)
    if len(where) == 0:
        return None
    lo, hi = where.min(0), where.max(0) + 1
    box = occupied[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]
    ex, ey, ez = (float(v) for v in hi - lo)
    longer = max(ex, ez)
    levels = box.sum(axis=(0, 2)) / (ex * ez)  # bottom to top
    upper = levels[int(0.85 * len(levels)) :]
    return Layout(
        height=ey / longer,
        width=min(ex, ez) / longer,
        top=float(upper.max() / levels.max()),
        footprint=float(box.any(axis=1).mean()),
    )


def stool_like(shape: Layout, rules: LayoutRules = DEFAULT_RULES) -> bool:
    return shape.top >= rules.table_top and shape.height >= rules.stool_height and shape.footprint < rules.stool_footprint


def allowed_categories(shape: Layout, rules: LayoutRules = DEFAULT_RULES) -> tuple[str, ...]:
    """The categories (of core.shapes.CATEGORIES, in its order) this layout allows."""
    stool = stool_like(shape, rules)
    topped = shape.top >= rules.table_top
    allowed = {
        "chair": stool or (not topped and shape.height >= rules.chair_min_height),
        "table": topped and not stool,
        "airplane": shape.height <= rules.low and shape.footprint <= rules.airplane_footprint,
        "car": not topped and shape.height <= rules.low,
    }
    return tuple(c for c, ok in allowed.items() if ok)
