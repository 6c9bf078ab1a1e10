"""CLIP2Shape F: 8 fully connected layers with leaky-ReLU and skip connections between adjacent layers."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import cast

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


class InputGradient:
    """Loss ‖F(c) − z̄‖² and its gradient with respect to c, without autograd.

    Co-optimization only needs ∂loss/∂c with F frozen: one forward pass that keeps the
    pre-activations and one backward pass of matrix-vector products. Written out, it costs
    a fraction of autograd's bookkeeping per step, which is most of a step's time for a
    single 256-d code. ``tests/mapper`` checks it against autograd.
    """

    def __init__(self, mapper: CLIP2Shape):
        with torch.no_grad():
            self.w_in, self.b_in = mapper.inp.weight.detach().clone(), mapper.inp.bias.detach().clone()
            hidden = [cast(nn.Linear, m) for m in mapper.hidden]  # a ModuleList of Linear layers
            self.hidden = [(m.weight.detach().clone(), m.bias.detach().clone()) for m in hidden]
            self.w_out, self.b_out = mapper.out.weight.detach().clone(), mapper.out.bias.detach().clone()
        self.slope = mapper.cfg.negative_slope

    @torch.inference_mode()
    def __call__(self, c: torch.Tensor, target: torch.Tensor) -> tuple[float, torch.Tensor]:
        """(loss, gradient) for one code ``c`` (m,) and target (n,)."""
        slope = self.slope
        pre = torch.addmv(self.b_in, self.w_in, c)
        masks = [pre > 0]
        h = torch.where(masks[0], pre, pre * slope)
        for w, b in self.hidden:
            pre = torch.addmv(b, w, h)
            mask = pre > 0
            masks.append(mask)
            h = h + torch.where(mask, pre, pre * slope)
        residual = torch.addmv(self.b_out, self.w_out, h) - target
        loss = float(residual.dot(residual))
        g = self.w_out.T.mv(2 * residual)  # ∂loss/∂h_last
        for (w, _), mask in zip(reversed(self.hidden), reversed(masks[1:]), strict=True):
            g = g + w.T.mv(torch.where(mask, g, g * slope))
        g = self.w_in.T.mv(torch.where(masks[0], g, g * slope))
        return loss, g

    @torch.inference_mode()
    def batch(self, c: torch.Tensor, target: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(losses (B,), gradients (B, m)) for codes ``c`` (B, m) and targets (B, n), row by row
        what ``__call__`` gives for each (the rows do not interact)."""
        slope = self.slope
        pre = torch.addmm(self.b_in, c, self.w_in.T)
        masks = [pre > 0]
        h = torch.where(masks[0], pre, pre * slope)
        for w, b in self.hidden:
            pre = torch.addmm(b, h, w.T)
            mask = pre > 0
            masks.append(mask)
            h = h + torch.where(mask, pre, pre * slope)
        residual = torch.addmm(self.b_out, h, self.w_out.T) - target
        g = (2 * residual) @ self.w_out
        for (w, _), mask in zip(reversed(self.hidden), reversed(masks[1:]), strict=True):
            g = g + torch.where(mask, g, g * slope) @ w
        g = torch.where(masks[0], g, g * slope) @ self.w_in
        return (residual * residual).sum(1), g
