"""Training of the shape space (E_S, D_S) for one category: resumable, seeded, with progress.

The autoencoder is trained end to end: E_S reads the TSDF grid, D_S must reproduce the
exact SDF (clamped at the truncation) at sampled points; a small noise on z and an L2
pull on its norm keep the space smooth between training codes. Batches are a pure
function of (seed, step), so a run resumed from a checkpoint continues exactly where it
stopped. CPU by default, CUDA when present.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from core.checkpoint import Curve
from core.shape_space.data import PointSampling, ShapeSamples, make_samples
from core.shape_space.model import ShapeSpace, ShapeSpaceConfig
from core.shapes import GENERATOR_VERSION, STYLED_WORLD
from core.training import Entry, Record, fit

KIND = "shape_space"
VERSION = "1.0.0"


@dataclass(frozen=True)
class TrainConfig:
    """A training run: data, schedule and loss weights."""

    category: str = "chair"
    world: str = GENERATOR_VERSION  # the shape world the datasets are drawn from (core.shapes.WORLDS)
    n_shapes: int = 5000  # split 80/10/10; E_S/D_S see the training split only
    # training splits of this many datasets (seeds seed, seed + 1, ...): more shapes for the
    # same steps. Held-out shapes stay those of the first dataset's test split; seeds of
    # different datasets and splits never meet (core.shapes.dataset.shape_seed).
    train_sets: int = 1
    steps: int = 6000
    # (step, steps before) where the run's horizon was changed on the way (core.checkpoint.planned_lr)
    replans: tuple[tuple[int, int], ...] = ()
    batch: int = 16
    points: int = 4096  # per shape per step, drawn from the cached samples
    lr: float = 1e-3
    final_lr: float = 1e-5
    warmup: int = 200
    sign_weight: float = 0.1  # BCE on the sign, sharpens thin parts' inside/outside
    sign_temperature: float = 0.004
    code_noise: float = 0.05
    code_l2: float = 1e-4
    seed: int = 0
    checkpoint_every: int = 250
    log_every: int = 50
    eval_shapes: int = 200
    # "bf16": forward passes under bfloat16 autocast where the hardware runs it natively
    # (CPUs with AVX-512 BF16/AMX, CUDA), 1.8x faster steps on these machines; the weights,
    # Adam and the loss stay float32. "fp32" turns it off.
    precision: str = "bf16"
    sampling: PointSampling = field(default_factory=PointSampling)
    model: ShapeSpaceConfig = field(default_factory=ShapeSpaceConfig)

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d["model"] = self.model.to_json()
        return d


# Named runs. "shipped": the schedule the shipped 1.1 shape spaces were built with (the CLI
# passes their steps and train_sets). "sharp": the styled world, a third of the surface
# samples spread evenly over the primitives (thin parts), and a schedule about 1.7 times
# the shipped one (within the 4 hours a category on 2 shared CPU cores, at 0.5-1 s a step,
# checkpointed; minutes on a GPU; 24,000 steps did not fit). A 64³ feature volume (a fourth,
# 2-kernel up layer) was tried for it and lost: on 800 tables after 500 steps, held-out IoU
# 0.418 against 0.503 for the 32³ one.
RECIPES: dict[str, dict[str, Any]] = {
    "shipped": {},
    "sharp": {
        "world": STYLED_WORLD,
        "train_sets": 2,
        "steps": 16000,
        "warmup": 300,
        "sampling": PointSampling(per_primitive=0.35),
    },
}


def recipe_config(recipe: str, category: str) -> TrainConfig:
    """The :class:`TrainConfig` of a named run (:data:`RECIPES`) for ``category``."""
    if recipe not in RECIPES:
        raise ValueError(f"unknown shape-space recipe {recipe!r}: choose one of {', '.join(RECIPES)}")
    return TrainConfig(category=category, **RECIPES[recipe])


def device() -> torch.device:
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def bf16_native(dev: torch.device) -> bool:
    """Whether ``dev`` runs bfloat16 matrix maths natively (else autocast would be slower)."""
    if dev.type == "cuda":
        return torch.cuda.is_bf16_supported()
    return bool(torch.backends.mkldnn.is_available() and torch.ops.mkldnn._is_mkldnn_bf16_supported())


def autocast(cfg: TrainConfig, dev: torch.device) -> torch.autocast:
    """The forward pass's precision context for ``cfg`` on ``dev``."""
    on = cfg.precision == "bf16" and bf16_native(dev)
    return torch.autocast(dev.type, dtype=torch.bfloat16, enabled=on)


def training_datasets(cfg: TrainConfig) -> list:
    """The datasets whose training splits E_S and D_S learn from (``cfg.train_sets`` of them)."""
    from core.shapes.dataset import build_dataset

    return [build_dataset(cfg.category, cfg.n_shapes, seed=cfg.seed + k, world=cfg.world) for k in range(cfg.train_sets)]


def training_shapes(cfg: TrainConfig) -> list:
    return [s for ds in training_datasets(cfg) for s in ds.shapes("train")]


def batch_at(cfg: TrainConfig, samples: ShapeSamples, step: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The batch of ``step``: a pure function of (seed, step)."""
    rng = np.random.default_rng([cfg.seed, step])
    shapes = rng.choice(len(samples), size=cfg.batch, replace=len(samples) < cfg.batch)
    cols = rng.integers(0, samples.points.shape[1], size=(cfg.batch, cfg.points))
    grids = torch.from_numpy(samples.grids[shapes].astype(np.float32))
    pts = torch.from_numpy(np.take_along_axis(samples.points[shapes], cols[..., None], 1).astype(np.float32))
    sdf = torch.from_numpy(np.take_along_axis(samples.sdf[shapes], cols, 1).astype(np.float32))
    return grids, pts, sdf


def loss_fn(
    cfg: TrainConfig, model: ShapeSpace, grids: torch.Tensor, pts: torch.Tensor, sdf: torch.Tensor, step: int
) -> tuple[torch.Tensor, dict[str, float]]:
    t = cfg.model.truncation
    with autocast(cfg, grids.device):
        z = model.encode(grids)
        gen = torch.Generator(device="cpu").manual_seed(cfg.seed * 1_000_003 + step)
        noisy = z + cfg.code_noise * torch.randn(z.shape, generator=gen).to(z.device)
        pred = model.decoder(noisy, pts)
    z, pred = z.float(), pred.float()
    target = sdf.clamp(-t, t)
    recon = (pred.clamp(-t, t) - target).abs().mean() / t
    sign = F.binary_cross_entropy_with_logits(-pred / cfg.sign_temperature, (sdf < 0).float())
    reg = z.pow(2).mean()
    total = recon + cfg.sign_weight * sign + cfg.code_l2 * reg
    return total, {"recon": float(recon.detach()), "sign": float(sign.detach())}


def _summary(records: list[Record]) -> dict[str, float]:
    """A point of the shape space's curve: the mean loss since the last one and the last step's parts."""
    return {"loss": float(np.mean([r["loss"] for r in records])), **{k: v for k, v in records[-1].items() if k != "loss"}}


def train(
    cfg: TrainConfig,
    workdir: Path,
    samples: ShapeSamples | None = None,
    progress: bool = True,
    on_log: Callable[[Entry], None] | None = None,
    until: int | None = None,
    budget_s: float | None = None,
) -> tuple[ShapeSpace, Curve, float]:
    """Train (or resume) in ``workdir``; returns the model, the loss curve and seconds spent.

    ``until`` stops early at that step (with a checkpoint), as an interruption would; a
    later call resumes the same schedule from there. ``budget_s`` stops once this call has
    trained that long, the same way.
    """
    dev = device()
    if samples is None:
        samples = make_samples(
            training_shapes(cfg),
            cfg.model.input_resolution,
            cfg.sampling,
            seed=cfg.seed,
            cache=workdir / "samples.npz",
            progress=progress,
        )
    data = samples

    def step_loss(model: ShapeSpace, step: int) -> tuple[torch.Tensor, dict[str, float]]:
        grids, pts, sdf = (x.to(dev) for x in batch_at(cfg, data, step))
        return loss_fn(cfg, model, grids, pts, sdf, step)

    model, curve, seconds = fit(
        cfg,
        lambda: ShapeSpace(cfg.model).to(dev),
        step_loss,
        workdir,
        summary=_summary,
        desc=f"shape space {cfg.category}",
        progress=progress,
        on_log=on_log,
        until=until,
        budget_s=budget_s,
    )
    return model.cpu(), curve, seconds
