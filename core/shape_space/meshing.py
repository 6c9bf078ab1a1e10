"""Coarse-to-fine meshing of D_S: evaluate a coarse grid, refine only cells near the surface.

Grids are nested: a level of R points per axis refines to 2R - 1, so every coarse node is
a fine node. Fine nodes of cells the surface cannot cross (all corners farther from it than
``band`` cell diagonals, no sign change) take the trilinear upsampling of the coarse level
instead of a decoder call; that is what keeps a 65³ preview within a slider's frame time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
import trimesh

from core.shapes.mesh import grid_to_mesh


@dataclass(frozen=True)
class MeshingConfig:
    """Resolutions (points per axis) of the coarse level, the slider's preview and exports."""

    coarse: int = 33
    preview: int = 65  # 64 cells per axis: "64³" near the surface
    final: int = 129  # 128 cells per axis
    band: float = 1.0  # refine cells whose corners come within this many cell diagonals
    chunk: int = 131072  # decoder points per call


def _axis(res: int) -> torch.Tensor:
    return torch.linspace(-0.5, 0.5, res)


def _query(decoder, volume: torch.Tensor, pts: torch.Tensor, chunk: int) -> torch.Tensor:
    out = [decoder.query(volume, pts[None, i : i + chunk])[0] for i in range(0, len(pts), chunk)]
    return torch.cat(out) if out else torch.zeros(0)


def _full(decoder, volume, res: int, chunk: int) -> torch.Tensor:
    ax = _axis(res)
    pts = torch.stack(torch.meshgrid(ax, ax, ax, indexing="ij"), -1).reshape(-1, 3)
    return _query(decoder, volume, pts, chunk).reshape(res, res, res)


def _refine(decoder, volume, coarse: torch.Tensor, band: float, chunk: int) -> tuple[torch.Tensor, int]:
    rc = coarse.shape[0]
    rf = 2 * rc - 1
    fine = F.interpolate(coarse[None, None], size=(rf, rf, rf), mode="trilinear", align_corners=True)[0, 0]
    diag = np.sqrt(3.0) / (rc - 1)
    corners = torch.stack([coarse[a : rc - 1 + a, b : rc - 1 + b, c : rc - 1 + c] for a in (0, 1) for b in (0, 1) for c in (0, 1)])
    crossing = (corners.min(0).values < 0) & (corners.max(0).values > 0)
    active = crossing | (corners.abs().min(0).values < band * diag)
    cells = torch.nonzero(active)
    if len(cells) == 0:
        return fine, 0
    offsets = torch.stack(torch.meshgrid(*(torch.arange(3),) * 3, indexing="ij"), -1).reshape(-1, 3)
    idx = (2 * cells[:, None, :] + offsets[None]).reshape(-1, 3)
    flat = torch.unique(idx[:, 0] * rf * rf + idx[:, 1] * rf + idx[:, 2])
    ijk = torch.stack([flat // (rf * rf), (flat // rf) % rf, flat % rf], -1)
    pts = ijk.to(torch.float32) / (rf - 1) - 0.5
    fine.view(-1)[flat] = _query(decoder, volume, pts, chunk)
    return fine, len(flat)


@torch.inference_mode()
def decode_grid(decoder, z: torch.Tensor, resolution: int, config: MeshingConfig = MeshingConfig()) -> tuple[np.ndarray, dict]:
    """D_S(z) on a ``resolution``-point grid over the unit cube, coarse to fine.

    ``resolution`` must be ``config.coarse`` refined k times (33, 65, 129, 257); the
    returned stats say how many decoder evaluations each level needed.
    """
    z = torch.as_tensor(z, dtype=torch.float32).reshape(1, -1)
    volume = decoder.volume(z)
    res = config.coarse
    if resolution < res:
        grid = _full(decoder, volume, resolution, config.chunk)
        return grid.numpy(), {"evaluated": resolution**3, "levels": [resolution]}
    grid = _full(decoder, volume, res, config.chunk)
    stats = {"evaluated": res**3, "levels": [res]}
    while res < resolution:
        grid, n = _refine(decoder, volume, grid, config.band, config.chunk)
        res = 2 * res - 1
        stats["evaluated"] += n
        stats["levels"].append(res)
    if res != resolution:
        raise ValueError(f"resolution {resolution} is not {config.coarse} refined by doubling (33, 65, 129, 257)")
    return grid.numpy(), stats


def extract_mesh(decoder, z, resolution: int, config: MeshingConfig = MeshingConfig()) -> trimesh.Trimesh:
    """Mesh of D_S(z): coarse-to-fine grid, then scikit-image marching cubes."""
    grid, _ = decode_grid(decoder, z, resolution, config)
    return grid_to_mesh(grid)
