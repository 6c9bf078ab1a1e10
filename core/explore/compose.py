"""Your shape, edited: the trajectory's change composed onto the input's own SDF.

The paper shows D_S(F(c̃ + αΔ)), a shape decoded from scratch: the edit moves the whole
shape and a real mesh comes back as a generic one. Here the result at α is the input with
the change the trajectory makes to the decoded start:

    result = s_in + w · (s_α − s_0)

where s_in is the input's SDF grid (the exact SDF of a procedural shape, the mesh's SDF grid
for a file), s_0 the decoded start (the fitted volume, :mod:`core.explore.fitting`) and s_α
the decode at α (the start's volume plus the trajectory's change of features). Where s_α gains
material against s_0 the result gains it; where it loses material, the result loses it from the
input. w is 1 around the change and fades to 0 over a few voxels; elsewhere the result *is* the
input, to the bit. At α = 0, s_α = s_0 and the result is the input.

Where the change is (:func:`change_weights`): voxels that s_α and s_0 put on different sides of
the surface where the surface moved past them by more than ``move_voxels`` (|s_α| + |s_0|),
i.e. material that is really gained or lost, not the surface sliding by a voxel (a trajectory
also drifts the whole decoded shape a little). A thin part removed counts: the voxel was barely
inside it, but the surface that is left is far. Those cores are grown by ``grow_voxels`` (to take in
the part's rim and its seam with the input) and faded out over 2 · ``fade_voxels``. The weights are
computed on the 65³ grid (the judge's and the preview's) and resampled for the export's 129³, so
the preview and the export change the same region (a coarser grid takes its own).

Two decoded pairs (:class:`Pair`): the fitted one, D_S(V_fit) → D_S(V_fit + ΔV), lies on the input,
so its losses take the input's own material; but the decoder does not respond to ΔV on the fitted
volume as it does on the one it was trained on, and thin parts a trajectory adds (a spoiler, a
spare wheel, winglets) often do not appear there. Where the decoded start D_S(V(F(c̃))) already
agrees with the input in the edit's region, its own pair D_S(V(F(c̃))) → D_S(V(F(c̃ + αΔ))) shows
them: the trajectory then takes gains (and losses) from that pair too (:func:`change_weights_of`,
:func:`compose_pairs` take any number of pairs).

Loose pieces (:func:`drop_loose_pieces`): pieces of the result under ``min_piece`` of its
volume that touch the changed region and are not the input's own are debris of the change and
are dropped, and (``drop_detached``) so are new pieces of any size that hold nothing of the
input: a part that joins nothing is not an edit a designer can use. The input's pieces stay,
however small.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from scipy import ndimage

WEIGHT_RESOLUTION = 65  # the grid the change region is found on (64 cells per axis)


@dataclass(frozen=True)
class ComposeConfig:
    move_voxels: float = 1.5  # gained (lost) material counts where the surface moved past it by more than this
    move_voxels_local: float = 1.0  # the same within a part's region or a sketch edit's (drift is kept out already)
    grow_voxels: int = 2  # the cores grown by this many voxels (a cube, per axis)
    fade_voxels: int = 2  # then faded to 0 over twice this many
    overlap_voxels: float = 1.0
    truncation: float = 0.1  # the input grids' (core.shapes.world.DEFAULT_TRUNCATION, MeshSDFConfig's)
    # an attribute whose adding gains at least this share of the material it changes (armrests) only
    # adds when added and only takes away when removed; one at most 1 - this (a back hole) the other
    # way round; in between (a swivel base for legs) both
    one_way_share: float = 0.9
    min_piece: float = 0.005  # pieces of the result under this share of its volume, in the change, are dropped
    drop_detached: bool = True  # and new pieces of any size that come nowhere near the input (they join nothing)
    attach_voxels: int = 2  # near: within this many voxels (a spoiler on struts thinner than a voxel is near)
    # the decoded start's own pair is composed too where it agrees with the input this well (IoU
    # of inside in the edit's region, 64³); above 1: never
    pair_agreement: float = 0.8


@dataclass(frozen=True)
class Pair:
    """One decoded change: ``base`` → ``moved`` (SDF grids on the same nodes, negative inside) and
    what of it counts: "gain" (material ``moved`` has and ``base`` lacks), "loss" or "both"."""

    base: np.ndarray
    moved: np.ndarray
    keep: str = "both"


def change_cores(
    base: np.ndarray, moved: np.ndarray, cfg: ComposeConfig, localized: bool = False, keep: str = "both"
) -> np.ndarray:
    """Voxels gained or lost by ``moved`` against ``base`` (SDF grids, negative inside) where the
    surface moved by more than ``move_voxels`` (``move_voxels_local`` for a change already kept
    to a region): |base| + |moved| is about how far the surface passed over the voxel. (R, R, R) bool."""
    step = (cfg.move_voxels_local if localized else cfg.move_voxels) / (base.shape[0] - 1)
    if keep == "gain":  # material moved has and base lacks
        flipped = (moved < 0) & (base >= 0)
    elif keep == "loss":
        flipped = (base < 0) & (moved >= 0)
    else:
        flipped = (moved < 0) != (base < 0)
    cores: np.ndarray = flipped & (np.abs(moved) + np.abs(base) > step)
    return cores


def change_weights(
    base: np.ndarray,
    moved: np.ndarray,
    cfg: ComposeConfig = ComposeConfig(),
    allowed: np.ndarray | None = None,
    localized: bool = False,
    keep: str = "both",
) -> np.ndarray:
    """:func:`change_weights_of` one pair."""
    return change_weights_of([Pair(base, moved, keep)], cfg, allowed, localized)


def change_weights_of(
    pairs: Sequence[Pair],
    cfg: ComposeConfig = ComposeConfig(),
    allowed: np.ndarray | None = None,
    localized: bool = False,
) -> np.ndarray:
    """w over the grid of the pairs: 1 within ``grow_voxels`` of a change core of any pair (per
    axis), falling smoothly to 0 over the next 2 · ``fade_voxels``; all 0 where nothing changes.
    Cores outside ``allowed`` (R³ bool, a part prior) do not count. (R, R, R) float32."""
    shape = pairs[0].base.shape
    cores = np.zeros(shape, bool)
    for p in pairs:
        cores |= change_cores(p.base, p.moved, cfg, localized or allowed is not None, p.keep)
    if allowed is not None:
        cores &= allowed
    out = np.zeros(shape, np.float32)
    box = bounds(cores, cfg.grow_voxels + 3 * cfg.fade_voxels + 1)
    if box is None:
        return out
    # within the cores' bounds, widened past where a box mean could still see them: the same
    # weights as over the whole grid, for the cost of the changed part of it
    w = _box_max(cores[box], cfg.grow_voxels).astype(np.float32)
    if cfg.fade_voxels:
        # the box mean of the grown region widened by fade_voxels: 1 on the grown region, a ramp
        # to 0 at 2 · fade_voxels outside it
        w = _box_mean(_box_max(w > 0, cfg.fade_voxels), cfg.fade_voxels)
    out[box] = np.clip(w, 0.0, 1.0)
    return out


def bounds(mask: np.ndarray, pad: int) -> tuple[slice, ...] | None:
    """The slices of ``mask``'s bounding box widened by ``pad`` (clipped to the grid); None when it is empty."""
    found = []
    for axis in range(mask.ndim):
        hit = np.flatnonzero(mask.any(axis=tuple(a for a in range(mask.ndim) if a != axis)))
        if len(hit) == 0:
            return None
        found.append(slice(max(int(hit[0]) - pad, 0), min(int(hit[-1]) + pad + 1, mask.shape[axis])))
    return tuple(found)


def _box_max(m: np.ndarray, r: int) -> np.ndarray:
    """A bool grid dilated by a (2r + 1)³ box, one axis at a time by shifted ORs (torch's 5³
    max_pool3d took 50 ms at 65³)."""
    out = m.copy()
    for axis in range(3):
        src = np.moveaxis(out.copy(), axis, 0)
        dst = np.moveaxis(out, axis, 0)
        for k in range(1, r + 1):
            dst[k:] |= src[:-k]
            dst[:-k] |= src[k:]
    return out


def _box_mean(x: np.ndarray, r: int) -> np.ndarray:
    """The mean over the (2r + 1)³ box clipped to the grid, one axis at a time (running sums)."""
    out = x.astype(np.float32)
    for axis in range(3):
        v = np.moveaxis(out, axis, 0)
        n = v.shape[0]
        c = np.concatenate([np.zeros((1, *v.shape[1:]), np.float32), np.cumsum(v, axis=0, dtype=np.float32)])
        hi = np.minimum(np.arange(n) + r + 1, n)
        lo = np.maximum(np.arange(n) - r, 0)
        shape = (n,) + (1,) * (v.ndim - 1)
        out = np.moveaxis((c[hi] - c[lo]) / (hi - lo).reshape(shape).astype(np.float32), 0, axis)
    return out


def resample_weights(weights: np.ndarray, resolution: int) -> np.ndarray:
    """``weights`` of one grid over the unit cube on another's nodes (trilinear; nested grids keep
    the shared nodes' values)."""
    if weights.shape[0] == resolution:
        return weights
    w = torch.from_numpy(np.ascontiguousarray(weights, np.float32))[None, None]
    out: np.ndarray = F.interpolate(w, size=(resolution,) * 3, mode="trilinear", align_corners=True)[0, 0].numpy()
    return out


def compose(
    input_grid: np.ndarray,
    base: np.ndarray,
    moved: np.ndarray,
    weights: np.ndarray,
    truncation: float = 0.1,
    overlap: float = 0.0,
    keep: str = "both",
) -> np.ndarray:
    """:func:`compose_pairs` of one pair."""
    return compose_pairs(input_grid, [Pair(base, moved, keep)], weights, truncation, overlap)


def compose_pairs(
    input_grid: np.ndarray, pairs: Sequence[Pair], weights: np.ndarray, truncation: float = 0.1, overlap: float = 0.0
) -> np.ndarray:
    """The input's grid with the pairs' changes where ``weights`` allow them; exactly ``input_grid``
    where w is 0. The decodes are clipped to ±``truncation`` as the input's grid is. A pair that
    keeps "gain" applies only the material it gains (reaching ``overlap`` into its base, so that
    the part joins), "loss" only what it loses (with ``overlap`` around it), "both" both; every
    gain is applied first, then every loss."""
    w = np.asarray(weights, np.float32)
    out = np.asarray(input_grid, np.float32).copy()
    where = w > 0
    s_in = out[where]
    target = s_in
    clipped = [
        (
            p,
            np.clip(np.asarray(p.moved, np.float32)[where], -truncation, truncation),
            np.clip(np.asarray(p.base, np.float32)[where], -truncation, truncation),
        )
        for p in pairs
    ]
    for p, m, b in clipped:
        if p.keep in ("gain", "both"):  # inside moved, outside base
            target = np.minimum(target, np.maximum(m, -b - overlap))
    for p, m, b in clipped:
        if p.keep in ("loss", "both"):  # inside base (and ``overlap`` around it), outside moved
            target = np.maximum(target, -np.maximum(b - overlap, -m))
    out[where] = s_in + w[where] * (target - s_in)
    return out


def drop_loose_pieces(
    grid: np.ndarray,
    weights: np.ndarray,
    min_piece: float,
    input_grid: np.ndarray | None = None,
    detached: bool = False,
    attach_voxels: int = 2,
) -> tuple[np.ndarray, int]:
    """``grid`` without the pieces (connected inside, 26-neighbours) under ``min_piece`` of its
    inside volume that touch the changed region (w > 0) and are not the input's own (less than
    half of the piece inside ``input_grid``); with ``detached``, also every piece of any size that
    touches the change and comes no nearer the input than ``attach_voxels`` (per axis): a part that
    does not join the shape (struts thinner than a voxel may leave a real part a voxel or two off). And
    how many were dropped. A dropped piece's voxels are set just outside (+ one voxel), so it
    leaves no surface; the whole shape is never dropped."""
    inside = grid < 0
    changed = weights > 0
    box = bounds(changed, 1)
    if box is None:
        return grid, 0
    # a piece that touches the change lies in its bounds; one that reaches their edge goes on into
    # the unchanged input, and is not debris
    sub = inside[box]
    labels, n = ndimage.label(sub, structure=np.ones((3, 3, 3), bool))
    if n == 0:
        return grid, 0
    sizes = np.bincount(labels.reshape(-1), minlength=n + 1)
    touched = np.zeros(n + 1, bool)
    touched[np.unique(labels[changed[box] & sub])] = True
    small = (sizes < min_piece * max(int(inside.sum()), 1)) & touched
    edge = np.zeros(n + 1, bool)
    for axis in range(3):
        for end, limit in ((box[axis].start, 0), (box[axis].stop, grid.shape[axis])):
            if end != limit:  # a face of the bounds inside the grid
                face = np.take(labels, 0 if end == box[axis].start else -1, axis=axis)
                edge[np.unique(face)] = True
    small &= ~edge
    if input_grid is not None:
        own = np.bincount(labels[sub & (np.asarray(input_grid)[box] < 0)], minlength=n + 1)
        small &= own < 0.5 * sizes
        if detached:  # new material that comes nowhere near the input, whatever its size
            near = np.asarray(input_grid)[box] < 0
            if attach_voxels:
                near = _box_max(near, attach_voxels)
            close = np.bincount(labels[sub & near], minlength=n + 1)
            small |= touched & (close == 0) & ~edge
    small[0] = False
    if not small.any() or sizes[small].sum() >= inside.sum():  # never all of it
        return grid, 0
    out = grid.copy()
    view = out[box]
    view[small[labels]] = 1.0 / (grid.shape[0] - 1)
    return out, int(small.sum())


def loose_pieces(grid: np.ndarray, min_piece: float = 0.0) -> int:
    """Pieces (connected inside, 26-neighbours) of a grid beyond its largest, counting those of at
    least ``min_piece`` of the inside volume."""
    inside = grid < 0
    labels, n = ndimage.label(inside, structure=np.ones((3, 3, 3), bool))
    if n <= 1:
        return 0
    sizes = np.bincount(labels.reshape(-1))[1:]
    return int((sizes >= min_piece * sizes.sum()).sum()) - 1
