"""CLIP2Shape F: architecture, training (loss goes down, resumes bit for bit)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from core.mapper import CLIP2Shape, MapperConfig
from core.mapper.train import MapperPairs, MapperTrainConfig, train_mapper


def test_architecture_is_the_papers():
    f = CLIP2Shape(MapperConfig(in_dim=32, out_dim=16, width=64, layers=8))
    linears = [m for m in f.modules() if isinstance(m, torch.nn.Linear)]
    assert len(linears) == 8
    assert any(isinstance(m, torch.nn.LeakyReLU) for m in f.modules())
    assert f(torch.zeros(3, 32)).shape == (3, 16)


def _pairs(n=256, m=32, k=16, seed=0) -> MapperPairs:
    rng = np.random.default_rng(seed)
    c = rng.standard_normal((n, m)).astype(np.float32)
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    w = rng.standard_normal((m, k)).astype(np.float32)
    return MapperPairs(c, np.tanh(c @ w).astype(np.float32))


def test_training_reduces_the_loss_and_resumes_bit_for_bit(tmp_path):
    torch.set_num_threads(1)
    cfg = MapperTrainConfig(
        mapper=MapperConfig(in_dim=32, out_dim=16, width=64),
        steps=120,
        batch=64,
        lr=1e-3,
        warmup=5,
        log_every=20,
        checkpoint_every=20,
    )
    pairs = _pairs()
    train_mapper(cfg, pairs, tmp_path / "a", progress=False, until=60)
    resumed, curve, _ = train_mapper(cfg, pairs, tmp_path / "a", progress=False)
    straight, curve_b, _ = train_mapper(cfg, pairs, tmp_path / "b", progress=False)
    assert curve[-1]["loss"] < 0.5 * curve[0]["loss"]
    assert [e["loss"] for e in curve] == [e["loss"] for e in curve_b]
    for a, b in zip(resumed.state_dict().values(), straight.state_dict().values(), strict=True):
        assert torch.equal(a, b)


def test_resuming_under_another_configuration_is_refused(tmp_path):
    from core.checkpoint import CheckpointMismatch

    torch.set_num_threads(1)
    cfg = MapperTrainConfig(mapper=MapperConfig(in_dim=32, out_dim=16, width=32), steps=10, batch=16, checkpoint_every=5)
    train_mapper(cfg, _pairs(), tmp_path, progress=False, until=5)
    other = MapperTrainConfig(mapper=cfg.mapper, steps=20, batch=16, checkpoint_every=5)
    with pytest.raises(CheckpointMismatch, match="another configuration"):
        train_mapper(other, _pairs(), tmp_path, progress=False)


def test_input_gradient_equals_autograd():
    from core.mapper.model import InputGradient

    torch.manual_seed(0)
    f = CLIP2Shape(MapperConfig(in_dim=32, out_dim=16, width=64)).eval()
    c, target = torch.randn(32), torch.randn(16)
    x = c.clone().requires_grad_(True)
    loss = (f(x[None])[0] - target).pow(2).sum()
    loss.backward()
    value, grad = InputGradient(f)(c, target)
    assert value == pytest.approx(float(loss.detach()), rel=1e-5)
    torch.testing.assert_close(grad, x.grad, rtol=1e-4, atol=1e-5)


def test_input_gradient_of_a_batch_is_each_rows_own():
    from core.mapper.model import InputGradient

    torch.manual_seed(1)
    f = CLIP2Shape(MapperConfig(in_dim=32, out_dim=16, width=64)).eval()
    grad_of = InputGradient(f)
    c, target = torch.randn(5, 32), torch.randn(5, 16)
    values, grads = grad_of.batch(c, target)
    assert values.shape == (5,) and grads.shape == (5, 32)
    for i in range(5):
        value, grad = grad_of(c[i], target[i])
        assert float(values[i]) == pytest.approx(value, rel=1e-5)
        torch.testing.assert_close(grads[i], grad, rtol=1e-4, atol=1e-5)
