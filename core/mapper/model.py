"""CLIP2Shape F: 8 fully connected layers with leaky-ReLU and skip connections between adjacent layers."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn


@dataclass(frozen=True)
class MapperConfig:
    in_dim: int = 256  # m, the vision-language space
    out_dim: int = 256  # the shape code z
    width: int = 512
    layers: int = 8  # linear layers in all: input, layers - 2 residual hidden, output
    negative_slope: float = 0.2

    def to_json(self) -> dict:
        return asdict(self)


class CLIP2Shape(nn.Module):
    """F(c): input layer, residual hidden layers (x + act(W x)), output layer."""

    def __init__(self, cfg: MapperConfig = MapperConfig()):
        super().__init__()
        if cfg.layers < 3:
            raise ValueError("the mapper needs at least 3 layers")
        self.cfg = cfg
        self.inp = nn.Linear(cfg.in_dim, cfg.width)
        self.hidden = nn.ModuleList(nn.Linear(cfg.width, cfg.width) for _ in range(cfg.layers - 2))
        self.out = nn.Linear(cfg.width, cfg.out_dim)
        self.act = nn.LeakyReLU(cfg.negative_slope)

    def forward(self, c: torch.Tensor) -> torch.Tensor:
        h = self.act(self.inp(c))
        for layer in self.hidden:
            h = h + self.act(layer(h))
        return self.out(h)
