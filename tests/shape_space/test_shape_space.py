"""Shape space: training goes down and resumes exactly, meshing, bundles, shipped weights."""

from __future__ import annotations

import itertools
import json
import shutil

import numpy as np
import pytest
import torch
from tiny_shape_space import TINY

from core.bundle import BundleError, load_bundle
from core.shape_space import SHAPE_SPACE_DIR, ShapeSpace, decode_grid, export_bundle, load_shape_space
from core.shape_space.build import evaluate_shape_space
from core.shape_space.data import PointSampling, make_samples
from core.shape_space.metrics import PartRegions, iou
from core.shape_space.train import TrainConfig, train, training_shapes
from core.shapes import CATEGORIES, attributes, generate, sdf_grid, toggle
from core.shapes.dataset import build_dataset


@pytest.fixture(scope="module")
def tiny_samples():
    shapes = [generate("chair", s) for s in range(6)]
    return make_samples(shapes, 16, PointSampling(points_per_shape=1024), workers=1)


def _tiny_cfg(steps):
    return TrainConfig(steps=steps, batch=4, points=512, lr=3e-3, warmup=5, log_every=5, checkpoint_every=10, model=TINY)


def test_a_tiny_configuration_trains_and_its_loss_goes_down(tiny_samples, tmp_path):
    _, curve, _ = train(_tiny_cfg(60), tmp_path, samples=tiny_samples, progress=False)
    losses = [c["loss"] for c in curve]
    assert len(losses) == 12
    assert np.mean(losses[-3:]) < 0.7 * np.mean(losses[:2]), losses


def test_resumed_training_matches_an_uninterrupted_run(tiny_samples, tmp_path):
    straight, _, _ = train(_tiny_cfg(30), tmp_path / "a", samples=tiny_samples, progress=False)
    train(_tiny_cfg(30), tmp_path / "b", samples=tiny_samples, progress=False, until=17)
    resumed, curve, _ = train(_tiny_cfg(30), tmp_path / "b", samples=tiny_samples, progress=False)
    assert curve[-1]["step"] == 30
    for (k, a), (_, b) in zip(straight.state_dict().items(), resumed.state_dict().items(), strict=True):
        assert torch.equal(a, b), k


def test_a_time_budget_pauses_at_a_checkpoint_and_the_run_resumes_the_same(tiny_samples, tmp_path):
    import json

    straight, _, _ = train(_tiny_cfg(20), tmp_path / "a", samples=tiny_samples, progress=False)
    train(_tiny_cfg(20), tmp_path / "b", samples=tiny_samples, progress=False, budget_s=0.0)
    assert json.loads((tmp_path / "b" / "checkpoint.json").read_text())["step"] == 0
    train(_tiny_cfg(20), tmp_path / "b", samples=tiny_samples, progress=False, until=9)
    train(_tiny_cfg(20), tmp_path / "b", samples=tiny_samples, progress=False, budget_s=0.0)
    assert json.loads((tmp_path / "b" / "checkpoint.json").read_text())["step"] == 9
    resumed, _, _ = train(_tiny_cfg(20), tmp_path / "b", samples=tiny_samples, progress=False)
    for (k, a), (_, b) in zip(straight.state_dict().items(), resumed.state_dict().items(), strict=True):
        assert torch.equal(a, b), k


def test_a_replanned_run_anneals_from_where_it_was_and_a_fresh_run_with_the_plan_matches_it(tiny_samples, tmp_path):
    from dataclasses import replace

    from core.checkpoint import cosine_lr, planned_lr
    from core.shape_space.build import replanned

    # the learning rate: the old cosine up to the replan, then a cosine from there to final_lr at the new horizon
    lrs = [planned_lr(s, 20, 1e-3, 1e-5, 2, ((8, 40),)) for s in range(21)]
    assert lrs[:8] == [cosine_lr(s, 40, 1e-3, 1e-5, 2) for s in range(8)]
    assert lrs[8] == pytest.approx(cosine_lr(8, 40, 1e-3, 1e-5, 2)) and lrs[20] == pytest.approx(1e-5)
    assert all(a >= b for a, b in itertools.pairwise(lrs[8:]))  # annealing, no jump
    assert planned_lr(3, 30, 1e-3, 1e-5, 2) == cosine_lr(3, 30, 1e-3, 1e-5, 2)

    run = tmp_path / "run"
    (run / "config.json").parent.mkdir()
    train(_tiny_cfg(40), run, samples=tiny_samples, progress=False, until=10)
    (run / "config.json").write_text(json.dumps(_tiny_cfg(40).to_json()))
    cfg = replanned(_tiny_cfg(20), run)  # the horizon shortened at step 10
    assert cfg.replans == ((10, 40),) and cfg.steps == 20
    resumed, curve, _ = train(cfg, run, samples=tiny_samples, progress=False)
    fresh, _, _ = train(replace(_tiny_cfg(20), replans=((10, 40),)), tmp_path / "fresh", samples=tiny_samples, progress=False)
    assert curve[-1]["step"] == 20
    for (k, a), (_, b) in zip(fresh.state_dict().items(), resumed.state_dict().items(), strict=True):
        assert torch.equal(a, b), k
    (run / "config.json").write_text(json.dumps(cfg.to_json()))
    assert replanned(_tiny_cfg(20), run).replans == ((10, 40),)  # kept when resumed again
    with pytest.raises(ValueError, match="at step 20 already"):
        replanned(_tiny_cfg(15), run)


def test_bf16_steps_compute_the_same_loss_as_float32_where_the_hardware_has_bf16(tiny_samples):
    from dataclasses import replace

    from core.shape_space.train import batch_at, bf16_native, loss_fn

    cfg = _tiny_cfg(10)
    torch.manual_seed(0)
    net = ShapeSpace(TINY)
    batch = batch_at(cfg, tiny_samples, 0)
    with torch.no_grad():
        full = loss_fn(replace(cfg, precision="fp32"), net, *batch, 0)[0]
        mixed = loss_fn(cfg, net, *batch, 0)[0]
    assert mixed.dtype == torch.float32
    if not bf16_native(torch.device("cpu")):
        assert mixed.item() == full.item()  # autocast stays off where bf16 would be emulated
        pytest.skip("this CPU has no native bf16: the trainer runs float32")
    assert mixed.item() != full.item()  # bf16 really ran
    assert abs(mixed.item() - full.item()) < 0.02 * full.item()


class SphereDecoder:
    """Stands in for D_S: the exact SDF of a sphere, so meshing can be checked exactly."""

    radius = 0.3

    def volume(self, z):
        return torch.zeros(1, 1, 2, 2, 2)

    def query(self, volume, points):
        self.calls = getattr(self, "calls", 0) + points.shape[1]
        return points.norm(dim=-1) - self.radius


def test_coarse_to_fine_grid_is_exact_near_the_surface_and_cheaper():
    dec = SphereDecoder()
    grid, stats = decode_grid(dec, torch.zeros(1, 4), 129)
    ax = np.linspace(-0.5, 0.5, 129)
    exact = np.sqrt(ax[:, None, None] ** 2 + ax[None, :, None] ** 2 + ax[None, None, :] ** 2) - 0.3
    near = np.abs(exact) < 1.0 / 128
    np.testing.assert_allclose(grid[near], exact[near], atol=1e-5)
    assert np.array_equal(grid < 0, exact < 0)
    assert stats["levels"] == [17, 33, 65, 129]
    assert stats["evaluated"] < 0.25 * 129**3
    with pytest.raises(ValueError, match="doubling"):
        decode_grid(dec, torch.zeros(1, 4), 100)


def _bundle(tmp_path):
    net = ShapeSpace(TINY)
    return export_bundle(net, tmp_path / "bundle", {"category": "chair"}), net


def test_bundle_round_trip_is_exact_to_fp16(tmp_path):
    folder, net = _bundle(tmp_path)
    space = load_shape_space(folder)
    for k, v in net.decoder.state_dict().items():
        torch.testing.assert_close(space.net.decoder.state_dict()[k], v.half().float())
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["kind"] == "shape_space" and manifest["weights_dtype"] == "float16"
    assert all(len(f["sha256"]) == 64 for f in manifest["files"].values())


def test_tampered_bundles_are_refused(tmp_path):
    folder, _ = _bundle(tmp_path)
    weights = folder / "decoder.safetensors"
    data = bytearray(weights.read_bytes())
    data[-1] ^= 1
    weights.write_bytes(bytes(data))
    with pytest.raises(BundleError, match="SHA-256"):
        load_shape_space(folder)

    folder, _ = _bundle(tmp_path / "2")
    manifest = json.loads((folder / "manifest.json").read_text())
    first = next(iter(manifest["files"]["encoder.safetensors"]["tensors"]))
    manifest["files"]["encoder.safetensors"]["tensors"][first]["shape"] = [1, 2, 3]
    (folder / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(BundleError, match="shape"):
        load_bundle(folder)

    folder, _ = _bundle(tmp_path / "3")
    (folder / "encoder.safetensors").unlink()
    with pytest.raises(BundleError, match="missing"):
        load_shape_space(folder)

    folder, _ = _bundle(tmp_path / "4")
    (folder / "extra.pkl").write_bytes(b"\x80\x04K\x01.")
    with pytest.raises(BundleError, match="not safetensors"):
        load_shape_space(folder)

    with pytest.raises(BundleError, match=r"manifest\.json is missing"):
        load_shape_space(tmp_path / "nowhere")

    folder, _ = _bundle(tmp_path / "5")
    manifest = json.loads((folder / "manifest.json").read_text())
    manifest["kind"] = "mapper"
    (folder / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(BundleError, match="not a 'shape_space'"):
        load_shape_space(folder)


SHIPPED = [c for c in CATEGORIES if (SHAPE_SPACE_DIR / c / "manifest.json").exists()]
# The issue asks for a mean IoU above 0.85 on these 20 shapes; every category's weights reach it
# (chair 0.91, table 0.89, airplane 0.93, car 0.97; means on 200 in docs/shape_space.md). The
# second assertion ties the weights to the metrics their manifest reports.
ISSUE_BAR = 0.85


def test_the_chair_shape_space_ships():
    assert "chair" in SHIPPED


@pytest.mark.parametrize("category", SHIPPED)
def test_shipped_weights_reconstruct_held_out_shapes(category):
    space = load_shape_space(category)
    assert space.manifest["metrics"]["shapes"] >= 200
    test = build_dataset(
        category, space.manifest["dataset"]["n"], seed=space.manifest["dataset"]["seed"], use_cache=False
    ).shapes("test")[:20]
    ious = [iou(space.decode_grid(space.encode_shape(s), 65), sdf_grid(s, 65)) for s in test]
    assert np.mean(ious) > ISSUE_BAR, ious
    assert abs(np.mean(ious) - space.manifest["metrics"]["iou_mean"]) < 0.05, (
        "the manifest's metrics do not describe these weights"
    )
    mesh = space.extract_mesh(space.encode_shape(test[0]), "preview")
    assert len(mesh.faces) > 500 and mesh.is_watertight


def test_the_part_region_test_tells_a_reconstruction_with_the_part_from_one_without():
    shape = next(s for s in (generate("chair", k) for k in range(50)) if s.attributes["armrests"])
    regions = PartRegions(shape, 65)
    without = sdf_grid(toggle(shape, "armrests"), 65) < 0
    with_part, without_part = regions.region_scores(regions.inside, "armrests")
    assert with_part > without_part
    with_part, without_part = regions.region_scores(without, "armrests")
    assert not with_part > without_part


def test_evaluating_again_rewrites_the_metrics_and_keeps_the_weights(tmp_path):
    folder = tmp_path / "chair"
    shutil.copytree(SHAPE_SPACE_DIR / "chair", folder)
    weights = {p.name: p.read_bytes() for p in folder.glob("*.safetensors")}
    manifest = evaluate_shape_space("chair", folder=folder, eval_shapes=3, progress=False)
    metrics = manifest["metrics"]
    assert metrics["shapes"] == 3 and 0.5 < metrics["iou_mean"] <= 1.0
    assert set(metrics["part_shown_fraction"]) == set(attributes("chair"))
    shown = [v for v in metrics["part_shown_fraction"].values() if v is not None]
    assert shown and all(0.0 <= v <= 1.0 for v in shown)
    assert {p.name: p.read_bytes() for p in folder.glob("*.safetensors")} == weights
    assert load_shape_space(folder).manifest["metrics"] == metrics


def test_more_training_sets_add_shapes_and_never_touch_the_held_out_split():
    one = TrainConfig(category="chair", n_shapes=40)
    two = TrainConfig(category="chair", n_shapes=40, train_sets=2)
    first, both = training_shapes(one), training_shapes(two)
    assert len(both) == 2 * len(first) and [s.seed for s in both[: len(first)]] == [s.seed for s in first]
    held_out = {s.seed for s in build_dataset("chair", 40, seed=0).shapes("test")}
    assert len({s.seed for s in both}) == len(both) and not held_out & {s.seed for s in both}


def test_samples_spread_over_primitives_reach_thin_parts():
    from core.shape_space.data import _sample_points

    shape = generate("table", 3, {"stretchers": True})
    bars = [p for p in shape.primitives if p.part == "stretcher"]

    def near_bars(sampling):
        pts = _sample_points(shape, sampling, seed=5)
        d = np.min([p.sdf(pts) for p in bars], axis=0)
        return float(np.mean(np.abs(d) < 0.01))

    by_area, even = near_bars(PointSampling()), near_bars(PointSampling(per_primitive=0.35))
    assert even > 1.3 * by_area, (by_area, even)


def test_recipes_name_their_world_and_model():
    from core.shape_space.train import RECIPES, recipe_config
    from core.shapes import GENERATOR_VERSION, STYLED_WORLD

    assert recipe_config("shipped", "car") == TrainConfig(category="car")
    sharp = recipe_config("sharp", "table")
    assert sharp.world == STYLED_WORLD != GENERATOR_VERSION
    assert sharp.steps > TrainConfig().steps and sharp.sampling.per_primitive > 0
    assert set(RECIPES) >= {"shipped", "sharp"}
    with pytest.raises(ValueError, match="unknown shape-space recipe"):
        recipe_config("blurry", "table")
