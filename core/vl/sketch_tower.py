"""The embedded backend's sketch encoder E_I: a compact CNN trained from scratch on sketches.

Input: a grey sketch (paper 1, ink 0) resized to ``input_size`` (area interpolation), then
inverted so ink is 1 and paper 0. Stride-2 first layers keep it fast on two cores; the
last feature map is flattened (not pooled) so the code knows *where* a part is.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import cv2
import numpy as np
import torch
from torch import nn


@dataclass(frozen=True)
class SketchTowerConfig:
    input_size: int = 128
    widths: tuple[int, ...] = (24, 48, 96, 192, 256)  # one stride-2 stage each
    extra_convs: tuple[int, ...] = (0, 1, 1, 1, 0)  # stride-1 3×3 convs after each stage's stride-2 conv
    hidden: int = 512
    dim: int = 256

    def to_json(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> SketchTowerConfig:
        fields: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
        return cls(**fields)


def _block(cin: int, cout: int, stride: int, k: int = 3) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, k, stride, k // 2, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


class SketchTower(nn.Module):
    def __init__(self, cfg: SketchTowerConfig = SketchTowerConfig()):
        super().__init__()
        self.cfg = cfg
        layers = []
        cin = 1
        for i, (w, extra) in enumerate(zip(cfg.widths, cfg.extra_convs, strict=True)):
            layers.append(_block(cin, w, 2, 5 if i == 0 else 3))
            for _ in range(extra):
                layers.append(_block(w, w, 1))
            cin = w
        self.features = nn.Sequential(*layers)
        side = cfg.input_size // (2 ** len(cfg.widths))
        self.head = nn.Sequential(
            nn.Flatten(), nn.Linear(cin * side * side, cfg.hidden), nn.GELU(), nn.Linear(cfg.hidden, cfg.dim)
        )

    def forward(self, ink: torch.Tensor) -> torch.Tensor:
        """(N, 1, S, S) ink images (ink 1, paper 0) -> (N, dim) unnormalised codes."""
        return self.head(self.features(ink))


def to_ink(images: list[np.ndarray] | np.ndarray, size: int) -> np.ndarray:
    """Sketches (paper 1 or 255, ink 0) -> (N, 1, size, size) float32 ink maps (ink 1)."""
    out = np.empty((len(images), 1, size, size), np.float32)
    for i, img in enumerate(images):
        img = np.asarray(img)
        f: np.ndarray = img.astype(np.float32) / 255.0 if img.dtype == np.uint8 else img.astype(np.float32)
        if f.shape[0] != size:
            f = cv2.resize(f, (size, size), interpolation=cv2.INTER_AREA if f.shape[0] > size else cv2.INTER_LINEAR)
        out[i, 0] = 1.0 - f
    return out


def downsample_u8(img: np.ndarray, size: int) -> np.ndarray:
    """A uint8 sketch resized to ``size`` by area averaging (what :func:`to_ink` does)."""
    if img.shape[0] == size:
        return img
    return cv2.resize(img, (size, size), interpolation=cv2.INTER_AREA)
