"""Results keep the input's own geometry: the change composed onto the input's SDF.

The array functions of core.explore.compose on made-up grids, then the shipped chair engine:
at α = 0 the result is the input, outside the changed region nothing changes, every mode and
a real mesh go through it, and the whole-shape setting still gives the paper's decode.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from core.errors import ExploreError
from core.explore import BUNDLES_DIR, load_explorer
from core.explore.compose import (
    ComposeConfig,
    Pair,
    change_cores,
    change_weights,
    change_weights_of,
    compose,
    compose_pairs,
    drop_loose_pieces,
    loose_pieces,
    resample_weights,
)
from core.explore.contract import DirectionSpec
from core.explore.fitting import DEFAULT_FIT, FitConfig, adam_step, fit_volume, sample_nodes, still_falling
from core.shapes import sdf_grid, toggle
from core.shapes.world import grid_points
from core.sketch import render_sketch

R = 65
H = 1.0 / (R - 1)


def _box(lo, hi, res: int = R) -> np.ndarray:
    """The exact SDF of an axis-aligned box on a res³ grid over the unit cube."""
    p = grid_points(res)
    c, e = (np.add(lo, hi) / 2), (np.subtract(hi, lo) / 2)
    q = np.abs(p - c) - e
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    return (outside + np.minimum(q.max(-1), 0.0)).astype(np.float32)


SEAT = _box((-0.3, -0.05, -0.3), (0.3, 0.05, 0.3))
ARM = _box((0.3, 0.05, -0.2), (0.36, 0.2, 0.2))
WITH_ARM = np.minimum(SEAT, ARM)


# --- the array functions ---------------------------------------------------------------------


def test_no_change_composes_to_the_input_exactly():
    s_in = SEAT + 0.003 * np.sin(grid_points(R)[..., 0] * 40).astype(np.float32)  # an input with its own detail
    w = change_weights(SEAT, SEAT)
    assert not w.any()
    assert np.array_equal(compose(s_in, SEAT, SEAT, w), s_in)


def test_a_drift_of_a_voxel_is_not_a_change_but_a_part_is():
    drifted = SEAT - 0.8 * H  # the whole surface slides out by 0.8 voxel
    assert not change_cores(SEAT, drifted, ComposeConfig()).any()
    cores = change_cores(SEAT, WITH_ARM, ComposeConfig())
    assert cores.any() and np.all(ARM[cores] < 0)  # the cores are in the armrest


def test_an_added_part_joins_the_input_and_nothing_else_moves():
    s_in = SEAT + 0.002  # the input differs a little from the decoded start everywhere
    w = change_weights(SEAT, WITH_ARM)
    out = compose(s_in, SEAT, WITH_ARM, w)
    arm_core = ARM < -H
    assert np.all(out[arm_core] < 0)  # the part is there
    assert np.array_equal(out[w == 0], s_in[w == 0])  # elsewhere the input, to the bit
    assert loose_pieces(out) == 0  # attached: one piece


def test_a_removed_part_goes_from_the_input():
    w = change_weights(WITH_ARM, SEAT)
    out = compose(WITH_ARM, WITH_ARM, SEAT, w)
    assert np.all(out[ARM < -H] > 0)
    assert np.all(out[SEAT < -2 * H] < 0)  # the seat stays


def test_two_pairs_gain_from_one_and_lose_from_both():
    # the start's own pair shows the thin armrest the fitted pair lost; the fitted pair takes the input's
    # own back away (its base lies on the input there), the start's pair a crumb of the seat
    back = _box((-0.3, 0.05, -0.3), (0.3, 0.4, -0.24))
    s_in = np.minimum(SEAT, back)
    start = Pair(SEAT, WITH_ARM, "both")
    fitted = Pair(s_in, SEAT, "loss")
    w = change_weights_of([start, fitted])
    assert np.all(w >= change_weights(SEAT, WITH_ARM) - 1e-6)  # the union of their regions
    assert np.all(w >= change_weights(s_in, SEAT, keep="loss") - 1e-6)
    out = compose_pairs(s_in, [start, fitted], w)
    assert np.all(out[ARM < -H] < 0)  # gained from the start's pair
    assert np.all(out[back < -2 * H] > 0)  # lost by the fitted pair
    assert np.all(out[SEAT < -2 * H] < 0)  # the seat stays
    # one pair is compose() itself
    one = change_weights(SEAT, WITH_ARM)
    assert np.array_equal(
        compose_pairs(SEAT, [Pair(SEAT, WITH_ARM, "gain")], one), compose(SEAT, SEAT, WITH_ARM, one, keep="gain")
    )


def test_the_part_prior_keeps_changes_where_they_are_allowed():
    allowed = np.zeros((R,) * 3, bool)
    assert not change_weights(SEAT, WITH_ARM, allowed=allowed).any()
    allowed[:] = True
    assert change_weights(SEAT, WITH_ARM, allowed=allowed).any()


def test_weights_resample_between_nested_grids():
    w = change_weights(SEAT, WITH_ARM)
    fine = resample_weights(w, 129)
    assert fine.shape == (129,) * 3
    np.testing.assert_allclose(fine[::2, ::2, ::2], w, atol=1e-6)


def test_loose_debris_of_the_change_is_dropped_but_the_inputs_pieces_stay():
    crumb = _box((-0.02, 0.3, -0.02), (0.02, 0.33, 0.02))  # a small floating piece
    grid = np.minimum(SEAT, crumb)
    w = np.zeros_like(grid)
    kept, n = drop_loose_pieces(grid, w, 0.005)
    assert n == 0 and np.array_equal(kept, grid)  # outside the change: the input's own
    w[crumb < 0.05] = 1.0
    dropped, n = drop_loose_pieces(grid, w, 0.005)
    assert n == 1 and loose_pieces(dropped) == 0 and np.array_equal(dropped[SEAT < 0], grid[SEAT < 0])
    # a small piece the input has is the input's, even where the change touches it
    kept, n = drop_loose_pieces(grid, w, 0.005, input_grid=grid)
    assert n == 0 and np.array_equal(kept, grid)


def test_a_new_piece_that_joins_nothing_is_dropped_whatever_its_size():
    shelf = _box((-0.25, -0.4, -0.25), (0.25, -0.35, 0.25))  # a big sheet under the seat, touching nothing
    grid = np.minimum(SEAT, shelf)
    w = np.zeros_like(grid)
    w[shelf < 0.05] = 1.0
    kept, n = drop_loose_pieces(grid, w, 0.005, input_grid=SEAT)
    assert n == 0 and np.array_equal(kept, grid)  # over 0.5 %: not debris
    dropped, n = drop_loose_pieces(grid, w, 0.005, input_grid=SEAT, detached=True)
    assert n == 1 and np.array_equal(dropped < 0, SEAT < 0)
    # the same sheet where the input has it is the input's own; attached to the seat it is one piece
    assert drop_loose_pieces(grid, w, 0.005, input_grid=grid, detached=True)[1] == 0
    leg = _box((-0.02, -0.4, -0.02), (0.02, 0.0, 0.02))
    attached = np.minimum(grid, leg)
    assert drop_loose_pieces(attached, w, 0.005, input_grid=SEAT, detached=True)[1] == 0
    # a part a voxel and a half off the input (its struts thinner than a voxel) is near enough
    spoiler = _box((-0.2, 0.05 + 1.5 * H, -0.2), (0.2, 0.05 + 3.5 * H, 0.2))
    near = np.minimum(SEAT, spoiler)
    w2 = np.where(spoiler < 0.05, 1.0, 0.0).astype(np.float32)
    assert drop_loose_pieces(near, w2, 0.005, input_grid=SEAT, detached=True)[1] == 0
    assert drop_loose_pieces(near, w2, 0.005, input_grid=SEAT, detached=True, attach_voxels=0)[1] == 1


def test_node_samples_are_deterministic_and_near_the_surface():
    cfg = FitConfig(near_points=500, far_points=100)
    a, b = sample_nodes(SEAT, cfg), sample_nodes(SEAT, cfg)
    assert np.array_equal(a, b) and len(a) == 600
    near = np.abs(SEAT[tuple(a[:500].T)]) < cfg.near_voxels * H
    assert near.all()


# --- the shipped engine --------------------------------------------------------------------

needs_bundles = pytest.mark.skipif(not (BUNDLES_DIR / "chair" / "manifest.json").exists(), reason="no shipped bundles")


@pytest.fixture(scope="module")
def chair():
    return load_explorer("chair")


@pytest.fixture(scope="module")
def shape(chair):
    s = chair.demo_shapes(2)[1]
    return toggle(s, "armrests") if s.attributes["armrests"] else s


@pytest.fixture(scope="module")
def started(chair, shape):
    return chair.start(shape)


def _directions(chair, started, shape):
    edited = render_sketch(toggle(shape, "stretchers"), size=chair.cfg.sketch_size, category="chair")
    return {
        "attribute": chair.direction(DirectionSpec("attribute", weights={"armrests": 1.0}), started),
        "text": chair.direction(DirectionSpec("text", target="a chair with armrests"), started),
        "sketch": chair.direction(DirectionSpec("sketch", sketch=edited), started),
    }


@needs_bundles
def test_fitting_brings_the_start_onto_the_input(chair, started):
    fit = started.fit
    assert fit["start_iou"] > fit["reconstruction_iou"]  # the fitted start lies closer on the input
    assert fit["start_iou"] > 0.9
    assert started.confidence.start_iou == pytest.approx(fit["start_iou"])


@needs_bundles
def test_fitting_is_deterministic(chair, started):
    field = started.input_field
    grid = field.input_grid(R)
    a, _ = fit_volume(chair.space.net.decoder, field.start_volume, grid, FitConfig(steps=5))
    b, _ = fit_volume(chair.space.net.decoder, field.start_volume, grid, FitConfig(steps=5))
    assert np.array_equal(a.numpy(), b.numpy())


def test_the_fits_adam_step_is_torchs_bit_for_bit():
    gen = torch.Generator().manual_seed(0)
    ours = torch.randn(300, 16, generator=gen)
    theirs = ours.clone().requires_grad_(True)
    opt = torch.optim.Adam([theirs], lr=0.1)
    moments = (torch.zeros_like(ours), torch.zeros_like(ours))
    for step in range(1, 26):
        grad = torch.randn(300, 16, generator=gen) * (1.0 + step)
        adam_step(ours, grad, *moments, step, 0.1)
        theirs.grad = grad.clone()
        opt.step()
        assert torch.equal(ours, theirs.detach()), step


def test_the_fits_trilinear_gradient_is_autograds():
    from core.explore.fitting import _Corners, _Trilinear

    gen = torch.Generator().manual_seed(0)
    rows, points, channels = 40, 500, 16
    ids = torch.randint(0, rows, (points, 8), generator=gen)
    ids[0] = torch.arange(8)  # the first point reads eight rows in a row
    ids[1, 0] = rows - 1  # and the last row is read (its gradient checked below)
    weights = torch.rand(points, 8, generator=gen)
    features = torch.randn(rows, channels, generator=gen)
    upstream = torch.randn(points, channels, generator=gen)
    ours = features.clone().requires_grad_(True)
    _Trilinear.apply(ours, _Corners.of(ids, weights, rows)).mul(upstream).sum().backward()
    theirs = features.clone().requires_grad_(True)
    F.embedding_bag(ids, theirs, mode="sum", per_sample_weights=weights).mul(upstream).sum().backward()
    assert ours.grad is not None and theirs.grad is not None
    assert torch.allclose(ours.grad, theirs.grad, atol=1e-5, rtol=1e-5)
    assert ours.grad[rows - 1].abs().sum() > 0


def test_the_fit_goes_on_only_while_its_loss_still_falls_fast():
    assert not still_falling([1.0] * 20, 20, 0.4)  # not enough steps yet to tell
    assert still_falling([1.0] + [0.8] * 19 + [0.5], 20, 0.4)  # halved over the last 20 steps
    assert not still_falling([1.0] + [0.8] * 19 + [0.7], 20, 0.4)  # fell by 30 %: flattened


@needs_bundles
def test_a_procedural_start_stops_at_its_steps_and_an_input_far_away_goes_on(chair, started):
    assert started.fit["fit"]["steps"] == DEFAULT_FIT.steps  # in the world the models learned: flat by then
    field = started.input_field
    far = sdf_grid(toggle(toggle(started.source, "armrests"), "stretchers"), R) - 0.03  # thicker, other parts
    _, info = fit_volume(chair.space.net.decoder, field.start_volume, far, DEFAULT_FIT)
    _, short_info = fit_volume(chair.space.net.decoder, field.start_volume, far, replace(DEFAULT_FIT, max_steps=0))
    assert short_info["steps"] == DEFAULT_FIT.steps
    assert DEFAULT_FIT.steps < info["steps"] <= DEFAULT_FIT.max_steps
    assert info["loss_last"] < short_info["loss_last"]


@needs_bundles
def test_at_alpha_zero_every_mode_gives_the_input(chair, started, shape):
    exact = sdf_grid(shape, R)
    for mode, d in _directions(chair, started, shape).items():
        grid, info = chair.result_at(started, d, 0.0, R)
        assert np.array_equal(grid, exact), mode
        assert info["changed"] == 0.0
    fine, _ = chair.result_at(started, _directions(chair, started, shape)["attribute"], 0.0, "final")
    assert np.array_equal(fine, sdf_grid(shape, 129))


@needs_bundles
def test_outside_the_changed_region_nothing_changes(chair, started, shape):
    exact = sdf_grid(shape, R)
    for mode, d in _directions(chair, started, shape).items():
        alpha = chair.default_alpha(mode)
        grid, info = chair.result_at(started, d, alpha, R)
        outside = info["weights"] == 0
        assert np.array_equal(grid[outside], exact[outside]), mode
        assert np.array_equal(chair.grid_at(started, d, alpha, R), grid), mode  # grid_at is the same result
        assert 0.0 < info["changed"] < 0.5, mode  # it changes something, and not everything
    # the armrests are added where armrests go, attached: the part prior keeps other regions as they are
    d = _directions(chair, started, shape)["attribute"]
    mesh = chair.mesh_at(started, d, chair.default_alpha("attribute"), "preview")
    assert len(mesh.split(only_watertight=False)) == 1


@needs_bundles
def test_the_starts_own_pair_is_taken_only_where_the_start_agrees_with_the_input(chair, started, shape):
    d = _directions(chair, started, shape)["attribute"]
    a = chair.default_alpha("attribute")
    field = started.input_field
    allowed = chair._trajectory.part_region(("armrests",))
    agreement = field.start_agreement(allowed, R)
    assert 0.0 <= agreement <= 1.0 and field.start_agreement(allowed, R) == agreement  # cached, the same
    assert field.start_agreement(np.zeros((R,) * 3, bool), R) == 1.0  # nothing to disagree on
    cfg = chair.cfg
    try:
        for threshold, pairs in ((0.0, "start"), (2.0, "fitted")):  # adding armrests only gains: one pair
            chair._trajectory.cfg = replace(cfg, composition=replace(cfg.composition, pair_agreement=threshold))
            _, info = chair.result_at(started, d, a, R)
            assert info["pairs"] == pairs and info["keeps"] == "gain"
        removal = chair.attribute_direction({"armrests": -1.0})  # a removal: the losses of both pairs
        chair._trajectory.cfg = replace(cfg, composition=replace(cfg.composition, pair_agreement=0.0))
        assert chair.result_at(started, removal, a, R)[1]["pairs"] == "start+fitted"
    finally:
        chair._trajectory.cfg = cfg


@needs_bundles
def test_export_resolution_keeps_the_previews_region(chair, started, shape):
    d = _directions(chair, started, shape)["attribute"]
    a = chair.default_alpha("attribute")
    coarse, info = chair.result_at(started, d, a, R)
    fine, fine_info = chair.result_at(started, d, a, "final")
    np.testing.assert_allclose(fine_info["weights"][::2, ::2, ::2], info["weights"], atol=1e-6)
    assert np.mean((fine[::2, ::2, ::2] < 0) == (coarse < 0)) > 0.995


@needs_bundles
def test_the_whole_shape_setting_gives_the_papers_decode(chair, started, shape):
    d = _directions(chair, started, shape)["attribute"]
    a = chair.default_alpha("attribute")
    chair.whole_shape = True
    try:
        whole = chair.grid_at(started, d, a, R)
        mesh = chair.mesh_at(started, d, a, "preview")
        with pytest.raises(ExploreError):
            chair.result_at(started, d, a, R)
    finally:
        chair.whole_shape = False
    np.testing.assert_array_equal(whole, chair.space.decode_grid(chair.map(chair.code_at(started, d, a)), R))
    assert len(mesh.faces) > 0
    assert not np.array_equal(chair.grid_at(started, d, a, R), whole)


REALSHAPES = Path(__file__).resolve().parents[2].parent / "shared" / "realshapes"


@needs_bundles
@pytest.mark.skipif(not REALSHAPES.is_dir(), reason="no ../shared/realshapes")
def test_a_real_mesh_goes_through_every_mode_keeping_its_own_geometry(chair):
    from core.shapes.mesh import load_mesh

    mesh = load_mesh(REALSHAPES / "chair" / "furniture__chair_ivar_0668.obj", up="auto")
    st = chair.start(mesh)
    assert st.fit["start_iou"] > st.fit["reconstruction_iou"] + 0.2  # fitted, not replaced
    s_in = st.input_field.input_grid(R)
    edited = st.sketch.copy()
    edited[60:70, 40:200] = 0  # a bar drawn across
    specs = {
        "attribute": DirectionSpec("attribute", weights={"armrests": -1.0 if st.present["armrests"] else 1.0}),
        "text": DirectionSpec("text", target="a chair with armrests"),
        "sketch": DirectionSpec("sketch", sketch=edited),
    }
    for mode, spec in specs.items():
        d = chair.direction(spec, st)
        grid, info = chair.result_at(st, d, chair.default_alpha(mode), R)
        outside = info["weights"] == 0
        assert np.array_equal(grid[outside], s_in[outside]), mode
        assert outside.mean() > 0.5, mode
        assert len(chair.mesh_at(st, d, chair.default_alpha(mode)).faces) > 0, mode
