"""Training of CLIP2Shape F: L2 regression F(E_I(I_i)) -> E_S(S_i), both encoders frozen.

Pairs come from the training split only: every shape of the vision-language training set
(the shape-space training shapes and their one-toggle partners), each with two sketch
variants (clean and hand-drawn), so F learns to read the sketches users draw too.
Batches are pure functions of (seed, step); training resumes bit for bit.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from core.checkpoint import Curve
from core.mapper.model import CLIP2Shape, MapperConfig
from core.training import Entry, fit


@dataclass(frozen=True)
class MapperTrainConfig:
    mapper: MapperConfig = field(default_factory=MapperConfig)
    steps: int = 6000
    batch: int = 256
    # The paper's 1e-4 leaves F under-fitted in this budget (chair, 6,000 steps: co-optimized
    # IoU 0.73 vs 0.83 with 1e-3, on 12 held-out chairs); 1e-3 with cosine decay fits it.
    lr: float = 1e-3
    final_lr: float = 1e-5
    warmup: int = 100
    code_noise: float = 0.01  # Gaussian noise on c: F stays smooth off the training codes
    # rows c(S) ± Δ_A → z(toggle(S, A)) for the training set's toggle pairs (core.explore.build.edit_pair_rows)
    edit_pairs: bool = False
    # rows from the training shapes' co-optimized codes c̃(S) under F trained without them: c̃(S) → z(S),
    # and from c̃ the sketch and attribute steps to toggle(S, A) (core.explore.build.co_optimized_rows)
    coopt_rows: bool = False
    # training anchors beyond the VL training set's, each with a toggled partner, in F's rows and the
    # bundle's directions (core.vl.data.extension_set): shapes E_I never saw, as the user's are
    extra_anchors: int = 0
    log_every: int = 100
    checkpoint_every: int = 1000
    seed: int = 0

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d["mapper"] = self.mapper.to_json()
        for option in ("edit_pairs", "coopt_rows", "extra_anchors"):
            if not d[option]:  # the key of every mapper trained before the option existed
                del d[option]
        return d

    def key(self) -> str:
        return hashlib.sha256(json.dumps(self.to_json(), sort_keys=True).encode()).hexdigest()[:12]


@dataclass
class MapperPairs:
    clip_codes: np.ndarray  # (N, m) float32
    shape_codes: np.ndarray  # (N, 256) float32


def batch_at(cfg: MapperTrainConfig, pairs: MapperPairs, step: int) -> tuple[torch.Tensor, torch.Tensor]:
    rng = np.random.default_rng([cfg.seed, step, 3])
    idx = rng.integers(0, len(pairs.clip_codes), cfg.batch)
    c = torch.from_numpy(pairs.clip_codes[idx])
    noise = torch.from_numpy(rng.standard_normal(c.shape).astype(np.float32)) * cfg.code_noise
    return c + noise, torch.from_numpy(pairs.shape_codes[idx])


def train_mapper(
    cfg: MapperTrainConfig,
    pairs: MapperPairs,
    workdir: Path,
    progress: bool = True,
    on_log: Callable[[Entry], None] | None = None,
    until: int | None = None,
    desc: str = "mapper",
) -> tuple[CLIP2Shape, Curve, float]:
    """Train (or resume) F in ``workdir``; returns the model, the loss curve and seconds spent."""

    def step_loss(model: CLIP2Shape, step: int) -> tuple[torch.Tensor, dict[str, float]]:
        c, z = batch_at(cfg, pairs, step)
        return (model(c) - z).pow(2).sum(-1).mean(), {}

    return fit(
        cfg,
        lambda: CLIP2Shape(cfg.mapper),
        step_loss,
        workdir,
        config=cfg.to_json(),
        log_lr=False,
        desc=desc,
        progress=progress,
        on_log=on_log,
        until=until,
    )
