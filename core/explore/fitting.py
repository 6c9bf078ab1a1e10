"""Fit the input: optimise D_S's feature volume so that the decoded start lies on the input.

E_S and the co-optimization give a code whose decode keeps the input's proportions but not
its design (a real chair's spindles, splats and turned legs melt: IoU 0.39 on a real chair).
An edit composed onto the input (:mod:`core.explore.compose`) only keeps the input's own
parts where the decoded start lies on them, so after the start the engine auto-decodes, as
DeepSDF does, but one level down: it optimises the feature volume V that D_S's MLP reads
(:class:`core.shape_space.model.ShapeDecoder`), starting from V(F(c̃)), against the input's
SDF at grid nodes near its surface (and a few far ones), with the MLP frozen and a pull
back toward V(F(c̃)) that keeps the volume where the input says nothing. A code alone
(256 numbers through the transposed convolutions) reached IoU 0.51 on that chair in 7 s;
the volume reaches 0.88 in a fraction of that.

The points are the nodes of the input's SDF grid, so the MLP's per-axis terms are computed
once (:class:`core.shape_space.meshing._GridQuery`, which also decodes the slider's grids).
Deterministic: a fixed point sample from ``seed`` and full-batch Adam steps.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from core.shape_space.meshing import _GridQuery, volume_rows
from core.threads import torch_threads


@dataclass(frozen=True)
class FitConfig:
    steps: int = 60
    # past ``steps``, the fit goes on (up to ``max_steps``) while its distance to the input (the
    # loss without the pull) still fell by more than ``go_on_gain`` over the last ``go_on_window``
    # steps. A procedural shape's has flattened by step 60 (at 60 over at 40: 0.66-0.88 on 64
    # held-out shapes of the four categories), so its fit is as before; a real mesh's is still
    # falling fast (0.21-0.55 on ten files of ../shared/realshapes) and goes on until it flattens
    max_steps: int = 150
    go_on_window: int = 20
    go_on_gain: float = 0.4
    lr: float = 0.1  # the features' scale is about 15 (their standard deviation on the shipped decoders)
    near_voxels: float = 2.5  # grid nodes this close to the input's surface (in voxels) are the near points
    near_points: int = 12288
    far_points: int = 2048
    truncation: float = 0.1  # both fields are compared clipped to ±this (the input grids' truncation)
    pull: float = 1e-3  # weight of the mean squared distance to the starting volume
    seed: int = 0


DEFAULT_FIT = FitConfig()


def sample_nodes(grid: np.ndarray, cfg: FitConfig) -> np.ndarray:
    """(N, 3) node indices of ``grid``: up to ``near_points`` within ``near_voxels`` of its
    surface and ``far_points`` elsewhere, a fixed sample from ``cfg.seed``."""
    res = grid.shape[0]
    flat = np.abs(np.asarray(grid, np.float32)).reshape(-1)
    near = flat < cfg.near_voxels / (res - 1)
    rng = np.random.default_rng(cfg.seed)
    picked = []
    for where, n in ((np.flatnonzero(near), cfg.near_points), (np.flatnonzero(~near), cfg.far_points)):
        picked.append(where if len(where) <= n else np.sort(rng.choice(where, n, replace=False)))
    ids = np.concatenate(picked)
    return np.stack(np.unravel_index(ids, grid.shape), axis=1).astype(np.int64)


def fit_volume(
    decoder: Any, volume: torch.Tensor, grid: np.ndarray, cfg: FitConfig = DEFAULT_FIT
) -> tuple[torch.Tensor, dict[str, float]]:
    """The feature volume (1, C, V, V, V) whose decode fits the SDF ``grid`` (R³ over the unit cube,
    the input's), from ``volume``; and the fit's figures (loss before and after, steps, points)."""
    res = grid.shape[0]
    nodes = torch.from_numpy(sample_nodes(grid, cfg))
    target = torch.from_numpy(np.asarray(grid, np.float32)[tuple(nodes.T.numpy())]).clamp(-cfg.truncation, cfg.truncation)
    v0 = volume.detach().clone()
    channels, side = v0.shape[1], v0.shape[2]
    rows0 = volume_rows(v0)
    with torch_threads(1):
        with torch.no_grad():
            query = _GridQuery(decoder, v0, torch.linspace(-0.5, 0.5, res), rows0)
            ids, weights = query.corners(nodes)
            terms = query.point_terms(nodes)
        # only the volume nodes some point reads move: the rest keep V(F(c̃)) (the pull's optimum)
        active, local_ids = torch.unique(ids, return_inverse=True)
        corners = _Corners.of(local_ids, weights, len(active))
        start = rows0[active]
        rows = start.clone().requires_grad_(True)
        moments = (torch.zeros_like(rows), torch.zeros_like(rows))
        curve: list[float] = []  # the loss
        misfit: list[float] = []  # its distance to the input alone (what going on is judged by)
        with torch.enable_grad():
            for step in range(max(cfg.steps, cfg.max_steps)):
                if step >= cfg.steps and not still_falling(misfit, cfg.go_on_window, cfg.go_on_gain):
                    break
                pred = query.head(_Trilinear.apply(rows, corners), terms)  # type: ignore[no-untyped-call]  # torch's Function.apply is untyped
                distance = _sdf_loss(pred, target, cfg.truncation)
                loss = distance + cfg.pull * (rows - start).pow(2).sum() / rows0.numel()
                rows.grad = None
                loss.backward()  # type: ignore[no-untyped-call]  # torch's backward is untyped
                with torch.no_grad():
                    adam_step(rows, rows.grad, *moments, step + 1, cfg.lr)
                curve.append(float(loss.detach()))
                misfit.append(float(distance.detach()))
    fitted_rows = rows0.clone()
    fitted_rows[active] = rows.detach()
    fitted = fitted_rows.T.reshape(1, channels, side, side, side).contiguous()
    first, last = (curve[0], curve[-1]) if curve else (float("nan"), float("nan"))
    return fitted, {"steps": len(curve), "points": len(nodes), "loss_first": first, "loss_last": last}


def adam_step(param: torch.Tensor, grad: Any, m: torch.Tensor, v: torch.Tensor, step: int, lr: float) -> None:
    """One step of ``torch.optim.Adam`` (its defaults, its single-tensor arithmetic in its order, so
    the same numbers bit for bit; tested) on ``param`` in place, ``step`` counted from 1. Written
    out because the optimizer's first step imports ``torch._dynamo``: 1.4 s on the first start."""
    beta1, beta2, eps = 0.9, 0.999, 1e-8
    m.lerp_(grad, 1 - beta1)
    v.mul_(beta2).addcmul_(grad, grad, value=1 - beta2)
    step_size = lr / (1 - beta1 ** float(step))
    denom = (v.sqrt() / (1 - beta2 ** float(step)) ** 0.5).add_(eps)
    param.addcdiv_(m, denom, value=-step_size)


def still_falling(curve: list[float], window: int, gain: float) -> bool:
    """Whether the last loss is lower than ``1 - gain`` times the loss ``window`` steps before it
    (the losses recorded so far: one per step)."""
    return len(curve) > window and curve[-1] < (1.0 - gain) * curve[-1 - window]


@dataclass(frozen=True)
class _Corners:
    """The fixed trilinear corners of N points in R volume rows, both ways round: per point its
    (N, 8) rows and weights (the forward), and per row the points that read it, as bags of a
    weighted row sum (the backward)."""

    ids: torch.Tensor  # (N, 8) row of each corner
    weights: torch.Tensor  # (N, 8)
    readers: torch.Tensor  # (8N,) the point of each corner, grouped by row
    reader_weights: torch.Tensor  # (8N,) its weight, in the same order
    offsets: torch.Tensor  # (R,) where each row's group starts in ``readers``

    @classmethod
    def of(cls, ids: torch.Tensor, weights: torch.Tensor, rows: int) -> _Corners:
        flat = ids.reshape(-1)
        order = torch.argsort(flat, stable=True)
        counts = torch.bincount(flat, minlength=rows)
        point = torch.arange(ids.shape[0]).repeat_interleave(ids.shape[1])
        return cls(ids, weights, point[order], weights.reshape(-1)[order], torch.cumsum(counts, 0) - counts)


class _Trilinear(torch.autograd.Function):
    """(N, C) features of (R, C) volume rows at fixed trilinear corners (:class:`_Corners`). Both
    ways are weighted row sums (``embedding_bag``): the backward gathers, for each row, the
    gradients of the points that read it (``index_add_`` of the corners' weighted gradients took
    10x as long, a sixth of a fit step)."""

    @staticmethod
    def forward(ctx: Any, rows: torch.Tensor, corners: _Corners) -> torch.Tensor:
        ctx.corners = corners
        return F.embedding_bag(corners.ids, rows, mode="sum", per_sample_weights=corners.weights)

    @staticmethod
    def backward(ctx: Any, grad: torch.Tensor) -> tuple[torch.Tensor, None]:
        c = ctx.corners
        return F.embedding_bag(c.readers, grad, c.offsets, mode="sum", per_sample_weights=c.reader_weights), None


def _sdf_loss(pred: torch.Tensor, target: torch.Tensor, truncation: float) -> torch.Tensor:
    """Mean L1 to the target where it is within the truncation; where it is clipped (±truncation),
    only a prediction short of it counts (a clamp on the prediction would stop the gradient where
    the starting volume is far from the input, which is where the fit has most to do)."""
    clipped = target.abs() >= truncation
    near = (pred - target).abs()
    beyond = torch.relu(target.sign() * (target - pred))
    return torch.where(clipped, beyond, near).mean()
