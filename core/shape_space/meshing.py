"""Coarse-to-fine meshing of D_S: evaluate a coarse grid, refine only cells near the surface.

Grids are nested: a level of R points per axis refines to 2R - 1 (17, 33, 65, 129), so
every coarse node is a fine node. Fine nodes of cells the surface cannot cross (all corners farther from it than
``band`` cell diagonals, no sign change) take the trilinear upsampling of the coarse level
instead of a decoder call; that is what keeps a 65³ preview within a slider's frame time.

Every point queried is a node of a regular grid, so for the shape space's own decoder
(:class:`core.shape_space.model.ShapeDecoder`) the per-point work that depends on one
coordinate only is done once per axis (:class:`_GridQuery`): the trilinear weights into
the feature volume and the input layer's share of the Fourier encoding. The result is
the same function as ``decoder.query`` (equal to float rounding, ~1e-7; tests/shape_space
checks it); any other decoder is queried through its ``query``. Points go through in
chunks of ``chunk``: small enough that a chunk's activations stay in the core's cache
(one 131k-point call was 1.5x slower than the same points in 8k chunks).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
import trimesh

from core.shapes.mesh import grid_mesh_with_normals


@dataclass(frozen=True)
class MeshingConfig:
    """Resolutions (points per axis) of the coarse level, the slider's preview and exports."""

    coarse: int = 33  # the coarse level: resolutions are it refined k times (smaller ones: a full grid)
    first: int = 17  # evaluated everywhere, then refined to ``coarse`` like every later level
    preview: int = 65  # 64 cells per axis: "64³" near the surface
    final: int = 129  # 128 cells per axis
    # refine cells whose corners come within this many cell diagonals of the surface. A
    # surface that crosses a cell passes within half a diagonal of one of its corners (for a
    # distance field), so 0.5 finds every such cell; the inside/outside of 288 decoded codes
    # (4 categories, attributes at α -1.4..1.4) equals a dense decode's at 0.5 as at 1.0, and
    # a preview evaluates 30-39% fewer points (chair 32.1 -> 26.8 ms).
    band: float = 0.5
    chunk: int = 8192  # decoder points per call


def _axis(res: int) -> torch.Tensor:
    return torch.linspace(-0.5, 0.5, res)


def _fine_axis(res: int) -> torch.Tensor:
    """The coordinates of a refined level's nodes (as :func:`_refine` has always placed them)."""
    return torch.arange(res, dtype=torch.float32) / (res - 1) - 0.5


class _GridQuery:
    """D_S(z) at nodes (i, j, k) of a grid with per-axis coordinates ``coords``, for a ShapeDecoder.

    ``decoder.query`` feeds its MLP ``[trilinear(volume, p), p, sin(p f), cos(p f)]``. The
    trilinear corner indices and weights and the first layer's product with the point's
    own terms (p, sin, cos: each depends on one axis) are computed once per axis value;
    per point that leaves two weighted row sums (``embedding_bag``) and the MLP's rest.
    """

    def __init__(self, decoder, volume: torch.Tensor, coords: torch.Tensor, features: torch.Tensor | None = None):
        channels, side = volume.shape[1], volume.shape[2]
        first = decoder.mlp[0]
        octaves = decoder.freqs.numel()
        weight = first.weight
        u = (coords + 0.5) * (side - 1)  # grid_sample's align_corners=True source index
        i0 = u.floor().clamp(0, side - 2).long()
        w = u - i0
        res = len(coords)
        pair = torch.stack([1 - w, w], 1)  # (res, 2): weights of the lower and upper node along an axis
        # per node index i: x's share; per (j, k), numbered j * res + k: the y and z shares together
        self.corner_x = i0 * side * side
        self.corner_yz = (i0[:, None] * side + i0[None, :]).reshape(-1)
        self.pair_x = pair
        self.pair_yz = (pair[:, None, :, None] * pair[None, :, None, :]).reshape(res * res, 4)
        angles = coords[:, None] * decoder.freqs[None, :]
        sin, cos = torch.sin(angles), torch.cos(angles)
        rows = []
        for a in range(3):
            s0 = channels + 3 + a * octaves
            c0 = channels + 3 + 3 * octaves + a * octaves
            rows.append(
                coords[:, None] * weight[:, channels + a][None, :]
                + sin @ weight[:, s0 : s0 + octaves].T
                + cos @ weight[:, c0 : c0 + octaves].T
            )
        self.table = torch.cat(rows, 0)  # (3 * res, width): axis a's rows at a * res
        self.res = res
        self.side = side
        # (V³, C), node [x, y, z] at (x V + y) V + z (the same for every level of one decode)
        self.features = features if features is not None else volume_rows(volume)
        self.w_feat = weight[:, :channels].T
        self.bias = first.bias
        self.rest = decoder.mlp[1:]
        v = side
        self.offsets = torch.tensor([dx * v * v + dy * v + dz for dx in (0, 1) for dy in (0, 1) for dz in (0, 1)])
        self.axis_rows = torch.tensor([0, res, 2 * res])  # where each axis' rows start in ``table``

    @staticmethod
    def fits(decoder, volume: torch.Tensor) -> bool:
        """Whether ``decoder`` is built like ShapeDecoder (else it is queried through ``query``)."""
        mlp, freqs = getattr(decoder, "mlp", None), getattr(decoder, "freqs", None)
        if mlp is None or freqs is None or volume.dim() != 5 or volume.shape[0] != 1:
            return False
        first = mlp[0]
        return (
            isinstance(first, torch.nn.Linear)
            and first.in_features == volume.shape[1] + 3 + 6 * freqs.numel()
            and min(volume.shape[2:]) >= 2
            and len(set(volume.shape[2:])) == 1
        )

    def corners(self, ijk: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The trilinear corners of (N, 3) integer nodes: (N, 8) feature rows and (N, 8) weights."""
        i, j, k = ijk.unbind(1)
        jk = j * self.res + k
        base = self.corner_x[i] + self.corner_yz[jk]
        weights = (self.pair_x[i][:, :, None] * self.pair_yz[jk][:, None, :]).reshape(-1, 8)
        return base[:, None] + self.offsets[None], weights

    def point_terms(self, ijk: torch.Tensor) -> torch.Tensor:
        """The first layer's share of the nodes' own terms (p, sin, cos) plus its bias: (N, width)."""
        return F.embedding_bag(ijk + self.axis_rows, self.table, mode="sum").add_(self.bias)

    def head(self, feats: torch.Tensor, terms: torch.Tensor) -> torch.Tensor:
        """The MLP on (N, C) interpolated features and the nodes' :meth:`point_terms` -> (N,) SDF."""
        h = torch.addmm(terms, feats, self.w_feat)
        for layer in self.rest:  # the MLP's other layers, activations in place
            h = F.silu(h, inplace=True) if isinstance(layer, torch.nn.SiLU) else layer(h)
        return h.squeeze(-1)

    def __call__(self, ijk: torch.Tensor) -> torch.Tensor:
        """SDF at (N, 3) integer nodes -> (N,)."""
        ids, weights = self.corners(ijk)
        feats = F.embedding_bag(ids, self.features, mode="sum", per_sample_weights=weights)
        return self.head(feats, self.point_terms(ijk))


def volume_rows(volume: torch.Tensor) -> torch.Tensor:
    """A (1, C, V, V, V) feature volume as (V³, C) rows, for :class:`_GridQuery`."""
    return volume[0].reshape(volume.shape[1], -1).T.contiguous()


def _query_nodes(
    decoder, volume: torch.Tensor, ijk: torch.Tensor, coords: torch.Tensor, chunk: int, rows: torch.Tensor | None = None
) -> torch.Tensor:
    """D_S at integer grid nodes ``ijk`` (N, 3) of a grid whose axes take the values ``coords``
    (``rows``: the volume's :func:`volume_rows`, shared by the levels of one decode)."""
    if len(ijk) == 0:
        return torch.zeros(0)
    if _GridQuery.fits(decoder, volume):
        query = _GridQuery(decoder, volume, coords, rows)
        return torch.cat([query(ijk[s : s + chunk]) for s in range(0, len(ijk), chunk)])
    pts = coords[ijk]
    return torch.cat([decoder.query(volume, pts[None, s : s + chunk])[0] for s in range(0, len(pts), chunk)])


def _full(decoder, volume, res: int, chunk: int, rows: torch.Tensor | None = None) -> torch.Tensor:
    r = torch.arange(res)
    ijk = torch.stack(torch.meshgrid(r, r, r, indexing="ij"), -1).reshape(-1, 3)
    return _query_nodes(decoder, volume, ijk, _axis(res), chunk, rows).reshape(res, res, res)


def _refine(
    decoder,
    volume,
    coarse: torch.Tensor,
    band: float,
    chunk: int,
    rows: torch.Tensor | None = None,
    within: Box | None = None,
) -> tuple[torch.Tensor, int]:
    rc = coarse.shape[0]
    rf = 2 * rc - 1
    fine = F.interpolate(coarse[None, None], size=(rf, rf, rf), mode="trilinear", align_corners=True)[0, 0]
    diag = np.sqrt(3.0) / (rc - 1)
    # per cell, over its 8 corners: the largest value, the smallest, the smallest |value|
    g = coarse[None, None]
    high = F.max_pool3d(g, 2, stride=1)[0, 0]
    low = -F.max_pool3d(-g, 2, stride=1)[0, 0]
    nearest = -F.max_pool3d(-g.abs(), 2, stride=1)[0, 0]
    active = ((low < 0) & (high > 0)) | (nearest < band * diag)
    if within is not None:  # only the cells that reach into the box
        keep = torch.zeros_like(active)
        keep[_cells_within(within, rc - 1)] = True
        active &= keep
    if not bool(active.any()):
        return fine, 0
    # the fine nodes of the active cells: cell (a, b, c) owns nodes 2a..2a+2 per axis
    nodes = torch.zeros((rf, rf, rf), dtype=torch.bool)
    n = rc - 1
    for a in range(3):
        for b in range(3):
            for c in range(3):
                nodes[a : a + 2 * n : 2, b : b + 2 * n : 2, c : c + 2 * n : 2] |= active
    ijk = torch.nonzero(nodes)  # in ascending node order, as the node ids were before
    fine[ijk[:, 0], ijk[:, 1], ijk[:, 2]] = _query_nodes(decoder, volume, ijk, _fine_axis(rf), chunk, rows)
    return fine, len(ijk)


Box = tuple[tuple[float, float], tuple[float, float], tuple[float, float]]  # per axis, in [0, 1] across the cube


def _cells_within(box: Box, cells: int) -> tuple[slice, slice, slice]:
    """The cells (``cells`` per axis) of a grid over the cube that overlap ``box``."""
    out = []
    for lo, hi in box:
        first = min(max(int(np.floor(lo * cells)), 0), cells)
        last = min(max(int(np.ceil(hi * cells)), first), cells)
        out.append(slice(first, last))
    return out[0], out[1], out[2]


def _reaches(res: int, target: int) -> bool:
    """Whether refining ``res`` by doubling (R -> 2R - 1) lands on ``target``."""
    while res < target:
        res = 2 * res - 1
    return res == target


@torch.inference_mode()
def decode_grid(
    decoder,
    z: torch.Tensor | np.ndarray | None,
    resolution: int,
    config: MeshingConfig = MeshingConfig(),
    volume: torch.Tensor | None = None,
    within: Box | None = None,
) -> tuple[np.ndarray, dict[str, Any]]:
    """D_S(z) on a ``resolution``-point grid over the unit cube, coarse to fine; or the field of
    a feature ``volume`` (``decoder.volume(z)``, or a blend of such volumes) in place of z's.
    ``within`` (per axis (lo, hi) in [0, 1] across the cube) refines only the cells that reach
    into that box: elsewhere the grid is the coarse level's, upsampled (for callers that read
    the box alone).

    ``resolution`` must be ``config.coarse`` refined k times (33, 65, 129, 257), or smaller
    than it (a full grid). The grid starts at ``config.first`` (17) when that refines to
    ``config.coarse``: its far field is then upsampled from 17³ instead of evaluated (22%
    fewer points for a preview, the same surface: tests/shape_space/test_meshing.py). The
    returned stats say how many decoder evaluations each level needed.
    """
    if volume is None:
        volume = decoder.volume(torch.as_tensor(z, dtype=torch.float32).reshape(1, -1))
    rows = volume_rows(volume) if _GridQuery.fits(decoder, volume) else None
    if resolution < config.coarse:
        grid = _full(decoder, volume, resolution, config.chunk, rows)
        return grid.numpy(), {"evaluated": resolution**3, "levels": [resolution]}
    res = config.first if 2 <= config.first <= config.coarse and _reaches(config.first, config.coarse) else config.coarse
    grid = _full(decoder, volume, res, config.chunk, rows)
    stats: dict[str, Any] = {"evaluated": res**3, "levels": [res]}
    while res < resolution:
        grid, n = _refine(decoder, volume, grid, config.band, config.chunk, rows, within)
        res = 2 * res - 1
        stats["evaluated"] += n
        stats["levels"].append(res)
    if res != resolution:
        valid = ", ".join(str((config.coarse - 1) * 2**k + 1) for k in range(5))
        raise ValueError(f"resolution {resolution} is not {config.coarse} refined by doubling ({valid})")
    return grid.numpy(), stats


def extract_mesh(
    decoder, z, resolution: int, config: MeshingConfig = MeshingConfig(), volume: torch.Tensor | None = None
) -> trimesh.Trimesh:
    """Mesh of D_S(z): coarse-to-fine grid, then scikit-image marching cubes.

    The mesh is :func:`core.shapes.mesh.grid_to_mesh`'s, and it carries vertex normals:
    the SDF's gradient, which marching cubes computes anyway (outward; within a degree or
    two of trimesh's angle-weighted face normals on decoded chairs). The viewport shades
    with them, so a slider frame does not compute them again.
    """
    grid, _ = decode_grid(decoder, z, resolution, config, volume)
    return grid_mesh_with_normals(grid)
