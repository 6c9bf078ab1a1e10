"""The shape space's networks: E_S (3D CNN, TSDF grid -> shape code z) and D_S (z -> SDF field).

D_S decodes z into a coarse 3D feature volume with transposed convolutions, then a small
MLP reads the SDF at any point from trilinearly interpolated features plus a Fourier
encoding of the point (convolutional-occupancy style), so meshes can be extracted at any
resolution and thin parts can sit between feature-volume nodes.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import torch
import torch.nn as nn
import torch.nn.functional as F


@dataclass(frozen=True)
class ShapeSpaceConfig:
    """Hyper-parameters of E_S and D_S (one object, recorded in the bundle's manifest)."""

    code_dim: int = 256  # the paper's semantic shape code is 256-dimensional
    input_resolution: int = 32  # TSDF grid seen by E_S
    truncation: float = 0.1  # TSDF truncation of the input and clamp of the targets
    encoder_channels: tuple[int, ...] = (16, 32, 64, 128)
    volume_channels: tuple[int, ...] = (128, 64, 32)  # 4³ -> 8³ -> 16³ -> 32³
    feature_channels: int = 16
    # the 32³ layer's kernel: 4 overlaps neighbouring nodes (a smooth upsampling; 2 copies one
    # 16³ node into a 2³ block). Under bf16 a step costs the same, and on tables 4 reached
    # IoU 0.655 where 2 reached 0.622 after 1,500 steps. Bundles record theirs.
    last_kernel: int = 4
    fourier_octaves: int = 6
    mlp_width: int = 64
    mlp_layers: int = 2

    @property
    def volume_resolution(self) -> int:
        return 4 * 2 ** len(self.volume_channels)

    def to_json(self) -> dict:
        return asdict(self)

    @staticmethod
    def from_json(data: dict) -> ShapeSpaceConfig:
        fields = dict(data)
        for key in ("encoder_channels", "volume_channels"):
            fields[key] = tuple(fields[key])
        return ShapeSpaceConfig(**fields)


class ShapeEncoder(nn.Module):
    """E_S: a (B, 1, R, R, R) TSDF grid (values / truncation, in [-1, 1]) -> (B, code_dim)."""

    def __init__(self, cfg: ShapeSpaceConfig):
        super().__init__()
        layers: list[nn.Module] = []
        c_in = 1
        for i, c in enumerate(cfg.encoder_channels):
            stride = 1 if i == 0 else 2
            layers += [nn.Conv3d(c_in, c, 3, stride, 1), nn.GroupNorm(min(8, c), c), nn.SiLU()]
            c_in = c
        self.conv = nn.Sequential(*layers)
        side = cfg.input_resolution // 2 ** (len(cfg.encoder_channels) - 1)
        self.fc = nn.Linear(c_in * side**3, cfg.code_dim)

    def forward(self, grid: torch.Tensor) -> torch.Tensor:
        return self.fc(self.conv(grid).flatten(1))


class ShapeDecoder(nn.Module):
    """D_S: shape code -> feature volume -> SDF at any points of the unit cube."""

    freqs: torch.Tensor  # a buffer: the Fourier features' angular frequencies

    def __init__(self, cfg: ShapeSpaceConfig):
        super().__init__()
        self.cfg = cfg
        c0 = cfg.volume_channels[0]
        self.fc = nn.Linear(cfg.code_dim, c0 * 4**3)
        ups: list[nn.Module] = []
        chans = [*cfg.volume_channels, cfg.feature_channels]
        for i in range(len(cfg.volume_channels)):
            last = i == len(cfg.volume_channels) - 1
            k = cfg.last_kernel if last else 4
            ups.append(nn.ConvTranspose3d(chans[i], chans[i + 1], k, 2, (k - 2) // 2))
            if i < len(cfg.volume_channels) - 1:
                ups.append(nn.SiLU())
        self.up = nn.Sequential(*ups)
        self.register_buffer("freqs", (2.0 ** torch.arange(cfg.fourier_octaves, dtype=torch.float32)) * math.pi, persistent=False)
        width = cfg.mlp_width
        mlp: list[nn.Module] = [nn.Linear(cfg.feature_channels + 3 + 6 * cfg.fourier_octaves, width), nn.SiLU()]
        for _ in range(cfg.mlp_layers - 1):
            mlp += [nn.Linear(width, width), nn.SiLU()]
        mlp.append(nn.Linear(width, 1))
        self.mlp = nn.Sequential(*mlp)

    def volume(self, z: torch.Tensor) -> torch.Tensor:
        """(B, code_dim) -> (B, C, V, V, V) feature volume over the unit cube, indexed [x, y, z]."""
        c0 = self.cfg.volume_channels[0]
        return self.up(self.fc(z).view(-1, c0, 4, 4, 4))

    def query(self, volume: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
        """SDF at (B, N, 3) points in [-0.5, 0.5]^3 -> (B, N)."""
        b, n, _ = points.shape
        # grid_sample wants (x, y, z) -> (W, H, D) order: our volume is [x, y, z] = [D, H, W]
        grid = (2.0 * points).flip(-1).view(b, n, 1, 1, 3)
        feats = F.grid_sample(volume, grid, mode="bilinear", align_corners=True).view(b, volume.shape[1], n).transpose(1, 2)
        angles = (points[..., None] * self.freqs).flatten(-2)
        x = torch.cat([feats, points, torch.sin(angles), torch.cos(angles)], dim=-1)
        return self.mlp(x).squeeze(-1)

    def forward(self, z: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
        return self.query(self.volume(z), points)


class ShapeSpace(nn.Module):
    """E_S and D_S together, with their config."""

    def __init__(self, cfg: ShapeSpaceConfig | None = None):
        super().__init__()
        self.cfg = cfg or ShapeSpaceConfig()
        self.encoder = ShapeEncoder(self.cfg)
        self.decoder = ShapeDecoder(self.cfg)

    def encode(self, tsdf: torch.Tensor) -> torch.Tensor:
        """E_S on (B, R, R, R) or (B, 1, R, R, R) TSDF grids in world units."""
        if tsdf.dim() == 4:
            tsdf = tsdf[:, None]
        return self.encoder(tsdf.clamp(-self.cfg.truncation, self.cfg.truncation) / self.cfg.truncation)
