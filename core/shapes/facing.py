"""Which way a shape faces about its up axis, read from its layout.

A mesh file may face any way; the shape world's shapes face +z (y up, x from side to
side). This module scores the four quarter turns of an SDF grid by how well the turned
shape is laid out like its category's shapes in the world:

* chair: the top of the chair (its back) is behind, at -z; mirror symmetric from side
  to side (x), not from front to back;
* airplane: the highest part (the tail fin) is at the back; mirror symmetric in x;
* car: longer along z than across; the rear end stands at least as high as the front
  (a hood in front, a boot, hatch, box or bed behind); mirror symmetric in x;
* table: the long side runs along x; a panel that closes one edge under the top (a
  desk's modesty panel, a shelf's back) is at the back.

Layout, not how well a learned model rebuilds each turn: a model rebuilds a chair whose
back is beside the seat about as well as an upright one, while "the back is behind the
seat" is plain to measure and says nothing wrong where it has nothing to say (a stool,
a round table: every turn scores alike).

Turn k is the grid turned by ``np.rot90(grid, -k, axes=(0, 2))``: k quarter turns
counter-clockwise seen from above, what turning a mesh's vertices by k × 90° about +y
does. Grids are SDFs (negative inside) indexed [x, y, z] over the unit cube, as
:func:`core.shapes.sdf_grid` and :func:`core.shapes.mesh_sdf.mesh_to_sdf_grid` make them.
Turns whose turned shapes are alike (a square or round table, a stool) are one facing:
:func:`choose_turn` folds them and does not call them a doubt.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # trimesh (and scipy with it) is imported where used: the window opens sooner
    import trimesh

Term = Callable[[np.ndarray], float]

MIN_RESOLUTION = 16
TOP_SHARE = 0.1  # the highest tenth of a shape's height is its top (a chair's back, a fin)
SIDE_SYMMETRY_SCALE = 0.2  # this much more alike mirrored in x than in z counts in full
OFFSET_SCALE = 0.5  # a top this far behind the middle (in half-depths) counts in full
LENGTH_SCALE = 0.2  # (long - short) / (long + short) at which "long" counts in full
END_SHARE = 0.15  # a car's ends compared for height: this share of its length at each end
END_HEIGHT_SCALE = 0.1  # a rear this much higher than the front (in heights) counts in full
TOP_AREA_SHARE = 0.5  # layers holding at least this share of the widest layer's area make a table's top
PANEL_COVER = 0.5  # a row of a side's projection this much covered belongs to a panel
EDGE_SHARE = 0.1  # a table's edge: the outer tenth of its depth
PANEL_SCALE = 0.2  # a back panel this much taller (in heights under the top) than the front's counts in full
ALIKE_VOXELS_PER_UNIT = 31  # alike forgives a voxel of a 32^3 grid: 1/31 of the cube, whatever the resolution
SAME = 0.95  # turned shapes this alike are one facing
ALWAYS_FACING = frozenset({"car", "airplane"})  # never symmetric under a turn
DEFAULT_MARGIN = 0.1  # a runner-up this close is a doubt (sure answers on the real meshes lead by 0.2 or more)


def turned(grid: np.ndarray, k: int) -> np.ndarray:
    """The grid turned by ``k`` quarter turns counter-clockwise seen from above."""
    return np.rot90(grid, -k, axes=(0, 2))


def solid(grid: np.ndarray) -> np.ndarray:
    """Grid points inside or within half a voxel of the surface: thin parts (a wing, a
    panel) that fall between grid points stay in."""
    return np.asarray(grid < 0.5 / (grid.shape[0] - 1))


def span(mask: np.ndarray, axis: int) -> tuple[int, int]:
    """First and last index along ``axis`` that holds any of ``mask``."""
    others = tuple(a for a in range(3) if a != axis)
    idx = np.flatnonzero(mask.any(axis=others))
    return int(idx[0]), int(idx[-1])


def mirrored(mask: np.ndarray, axis: int) -> np.ndarray:
    """``mask`` mirrored along ``axis`` about the middle of its own extent."""
    lo, hi = span(mask, axis)
    out = np.zeros_like(mask)
    cut = tuple(slice(lo, hi + 1) if a == axis else slice(None) for a in range(3))
    out[cut] = np.flip(mask[cut], axis)
    return out


def alike(a: np.ndarray, b: np.ndarray) -> float:
    """How much two masks hold the same shape, in [0, 1]: the smaller share of either
    that lies within about a voxel of a 32^3 grid of the other (so thin legs a voxel off
    still match)."""
    from scipy import ndimage

    if not (a.any() and b.any()):
        return float(a.any() == b.any())
    reach = max(1, round((a.shape[0] - 1) / ALIKE_VOXELS_PER_UNIT))
    cube = np.ones((3, 3, 3), dtype=bool)
    near_a = ndimage.binary_dilation(a, cube, iterations=reach)
    near_b = ndimage.binary_dilation(b, cube, iterations=reach)
    return float(min((a & near_b).sum() / a.sum(), (b & near_a).sum() / b.sum()))


def side_symmetry(mask: np.ndarray) -> float:
    """In [-1, 1]: positive when the shape is more alike mirrored from side to side (x)
    than from front to back (z), as chairs, cars and airplanes are."""
    gap = alike(mask, mirrored(mask, 0)) - alike(mask, mirrored(mask, 2))
    return float(np.clip(gap / SIDE_SYMMETRY_SCALE, -1.0, 1.0))


def top_offset(mask: np.ndarray) -> tuple[float, float]:
    """Where the shape's top (its highest tenth) lies across (x) and along (z), from the
    middle of its extent, in half-extents: (0, -1) is a top at the very back."""
    y_lo, y_hi = span(mask, 1)
    top = mask.copy()
    top[:, : y_hi - max(1, round(TOP_SHARE * (y_hi - y_lo))) + 1, :] = False
    offset = []
    for axis in (0, 2):
        lo, hi = span(mask, axis)
        weights = top.sum(axis=tuple(a for a in range(3) if a != axis))
        centre = float((weights * np.arange(len(weights))).sum() / weights.sum())
        offset.append((centre - (lo + hi) / 2) / max((hi - lo) / 2, 0.5))
    return offset[0], offset[1]


def top_behind(mask: np.ndarray) -> float:
    """In [-1, 1]: positive when the top (a chair's back, an airplane's fin) is behind."""
    return float(np.clip(-top_offset(mask)[1] / OFFSET_SCALE, -1.0, 1.0))


def lengthwise(mask: np.ndarray, axis: int) -> float:
    """In [-1, 1]: positive when the shape is longer along ``axis`` (0: x, 2: z) than
    along the other level axis."""
    lengths = [hi - lo + 1 for lo, hi in (span(mask, 0), span(mask, 2))]
    along, across = (lengths[0], lengths[1]) if axis == 0 else (lengths[1], lengths[0])
    return float(np.clip((along - across) / (along + across) / LENGTH_SCALE, -1.0, 1.0))


def long_along_x(mask: np.ndarray) -> float:
    return lengthwise(mask, 0)


def long_along_z(mask: np.ndarray) -> float:
    return lengthwise(mask, 2)


def rear_higher(mask: np.ndarray) -> float:
    """In [-1, 1]: positive when the rear end (the last ``END_SHARE`` of the length: a
    boot, hatch, box or bed) stands higher than the front end (a hood and bumper). The
    ends only: the windscreen and a spare wheel on the hood lie further in."""
    y_lo, y_hi = span(mask, 1)
    z_lo, z_hi = span(mask, 2)
    side = np.asarray(mask.any(axis=0))[:, z_lo : z_hi + 1]  # [y, z]: the side view
    tops = side.shape[0] - 1 - np.argmax(side[::-1], axis=0)
    tops = np.where(side.any(axis=0), tops, y_lo)
    end = max(1, round(END_SHARE * len(tops)))
    gap = (tops[:end].mean() - tops[-end:].mean()) / max(y_hi - y_lo, 1)
    return float(np.clip(gap / END_HEIGHT_SCALE, -1.0, 1.0))


def under_top(mask: np.ndarray) -> np.ndarray:
    """What stands under a table's top: the mask from the floor up to the top's
    underside (the top: the highest run of layers at least half as wide as the widest)."""
    area = mask.sum(axis=(0, 2))
    wide = area >= TOP_AREA_SHARE * area.max()
    underside = int(np.flatnonzero(wide)[-1])
    while underside > 0 and wide[underside - 1]:
        underside -= 1
    return mask[:, span(mask, 1)[0] : underside, :]


def panel_rows(side: np.ndarray) -> float:
    """Share of the rows of one side's projection onto the x-y plane that a panel
    covers (at least ``PANEL_COVER`` of the row's width)."""
    if side.size == 0:
        return 0.0
    cover = side.any(axis=2).mean(axis=0)
    return float((cover >= PANEL_COVER).mean())


def back_panel(mask: np.ndarray) -> float:
    """In [-1, 1]: positive when a panel under the top closes the back edge more than the
    front edge (a desk's modesty panel, a shelf's back). Only panels at the edge count:
    a board set in under the top may be a rail behind or a drawer's front."""
    under = under_top(mask)
    if under.shape[1] == 0 or not under.any():
        return 0.0
    x_lo, x_hi = span(mask, 0)
    z_lo, z_hi = span(mask, 2)
    edge = max(1, round(EDGE_SHARE * (z_hi - z_lo + 1)))
    back = under[x_lo : x_hi + 1, :, z_lo : z_lo + edge]
    front = under[x_lo : x_hi + 1, :, z_hi - edge + 1 : z_hi + 1]
    return float(np.clip((panel_rows(back) - panel_rows(front)) / PANEL_SCALE, -1.0, 1.0))


# per category: (term, weight); every term is in [-1, 1], positive for the world's facing
TERMS: dict[str, tuple[tuple[Term, float], ...]] = {
    "chair": ((top_behind, 0.8), (side_symmetry, 0.2)),
    "airplane": ((top_behind, 0.6), (side_symmetry, 0.4)),
    "car": ((long_along_z, 0.5), (rear_higher, 0.3), (side_symmetry, 0.2)),
    "table": ((long_along_x, 0.7), (back_panel, 0.3)),
}


def layout_score(mask: np.ndarray, category: str) -> float:
    """How well a mask (already turned) is laid out like the world's shapes of
    ``category``, in [0, 1]."""
    terms = TERMS[category]
    total = sum(weight * term(mask) for term, weight in terms) / sum(weight for _, weight in terms)
    return 0.5 + 0.5 * float(total)


def check_grid(grid: np.ndarray) -> np.ndarray:
    """The grid as an array, or a ValueError saying what is wrong with it."""
    grid = np.asarray(grid)
    if grid.ndim != 3 or len(set(grid.shape)) != 1 or grid.shape[0] < MIN_RESOLUTION:
        raise ValueError(f"an SDF grid must be a cube of at least {MIN_RESOLUTION}^3 samples, got shape {grid.shape}")
    if not np.all(np.isfinite(grid)):
        raise ValueError("the SDF grid holds NaN or infinite values")
    return grid


def turn_scores(grid: np.ndarray, category: str) -> list[float]:
    """For each quarter turn k (0..3), how well the grid turned by k faces as the world's
    shapes of ``category`` do, in [0, 1]; higher is better. An empty grid scores 0.5."""
    if category not in TERMS:
        raise ValueError(f"no facing rules for category {category!r}: choose one of {', '.join(TERMS)}")
    mask = solid(check_grid(grid))
    if not mask.any():
        return [0.5] * 4
    return [layout_score(turned(mask, k), category) for k in range(4)]


def turn_likeness(grid: np.ndarray) -> list[float]:
    """How alike the grid is to itself turned by d quarter turns, for d = 0..3 (the grid
    turned by a and by b are as alike as it is to itself turned by b - a)."""
    mask = solid(check_grid(grid))
    return [1.0] + [alike(mask, turned(mask, d)) for d in (1, 2, 3)]


def choose_turn(
    scores: Sequence[float], margin: float = DEFAULT_MARGIN, grid: np.ndarray | None = None, category: str | None = None
) -> tuple[int, int | None]:
    """The best turn and, where another scores within ``margin`` of it, that runner-up
    (a doubt to ask about), else None.

    With the ``grid``, turns within the margin whose turned shapes are alike to the
    best's (at least ``SAME``) are the same facing, not a doubt: a symmetric table turned
    half round, a stool. Of them the smallest turn is kept, so a shape that needs no turn
    gets none. Cars and airplanes are never folded so (``category``): one turned round
    faces backwards however alike its grid is.
    """
    if len(scores) != 4:
        raise ValueError(f"expected a score for each of the 4 quarter turns, got {len(scores)}")
    order = sorted(range(4), key=lambda k: (-scores[k], k))
    best = order[0]
    near = [k for k in order[1:] if scores[best] - scores[k] <= margin]
    if grid is not None and near and category not in ALWAYS_FACING:
        likeness = turn_likeness(grid)
        folded = [k for k in near if likeness[(k - best) % 4] >= SAME]
        near = [k for k in near if k not in folded]
        best = min([best, *folded])
    return best, (near[0] if near else None)


def quarter_turn(k: int) -> np.ndarray:
    """The 3×3 rotation by ``k`` quarter turns about +y (counter-clockwise seen from above)."""
    c, s = [(1, 0), (0, 1), (-1, 0), (0, -1)][k % 4]
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], np.float64)


def turned_mesh(mesh: trimesh.Trimesh, k: int) -> trimesh.Trimesh:
    """A copy of ``mesh`` turned by ``k`` quarter turns about +y (as :func:`turned` turns a grid),
    its metadata kept, with ``turns`` set to k."""
    import trimesh

    out = trimesh.Trimesh(np.asarray(mesh.vertices) @ quarter_turn(k).T, np.asarray(mesh.faces), process=False)
    out.metadata.update(mesh.metadata)
    out.metadata["turns"] = k % 4
    return out
