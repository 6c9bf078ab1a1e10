"""The tiny shape-space architecture the tests build (seconds to train, no shipped weights)."""

from __future__ import annotations

from core.shape_space import ShapeSpaceConfig

TINY = ShapeSpaceConfig(
    code_dim=32,
    input_resolution=16,
    encoder_channels=(8, 16, 16),
    volume_channels=(32, 16),
    feature_channels=8,
    fourier_octaves=3,
    mlp_width=32,
)
