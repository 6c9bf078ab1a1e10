"""The bundle pipeline's pieces that run without retraining anything."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from core.bundle import update_manifest
from core.explore import BUNDLES_DIR
from core.explore.build import calibrate_bundle, co_optimized_rows, edit_pair_rows, evaluate_bundle, pair_directions
from core.explore.bundle import BundleError
from core.explore.evaluate import CALIBRATION_TOLERANCE, pick_alpha, pick_attribute_alphas, pick_basis
from core.explore.explorer import load_explorer
from core.shapes.dataset import build_dataset


def test_a_bundle_is_evaluated_before_it_has_metrics_of_its_own():
    # evaluate_bundle runs the engine on held-out shapes before the bundle (and so its
    # metrics, which the confidence figure reads) exists; it once refused to start
    ex = load_explorer("chair")
    shape = build_dataset("chair", 5000, seed=0).shapes("test")[0]
    metrics = evaluate_bundle("chair", ex.vl, ex.space, ex.mapper, [shape], ex._train_codes)
    assert metrics["eval_shapes"] == 1
    assert 0.5 < metrics["iou_encoder"] <= 1.0
    assert metrics["iou_co_optimized"] > metrics["iou_mapped"] - 0.05
    assert 0 < metrics["co_opt_iterations_mean"] <= 2000
    assert np.isfinite(metrics["start_seconds_median"])


def test_the_default_alpha_is_the_smallest_within_the_tolerance_of_the_best():
    scores = {0.5: 0.36, 1.0: 0.69, 1.25: 0.70, 1.5: 0.70}
    assert pick_alpha(scores, tolerance=0.02) == 1.0
    assert pick_alpha(scores, tolerance=0.0) == 1.25
    assert pick_alpha({1.0: 0.2, 1.5: 0.6}, tolerance=0.02) == 1.5


def test_the_attribute_basis_is_the_better_one_and_ties_go_to_the_smaller_alpha():
    svm = {1.0: 0.78, 1.25: 0.817}
    assert pick_basis({"svm": svm, "pairs": {1.0: 0.70, 1.25: 0.72}}) == "svm"
    assert pick_basis({"svm": svm, "pairs": {1.0: 0.816, 1.25: 0.80}}) == "pairs"  # a tie: α 1.0 against 1.25
    assert pick_basis({"svm": {1.0: 0.8}, "pairs": {1.0: 0.79}}) == "pairs"  # a tie at the same α
    assert pick_basis({"svm": {1.0: 0.8}, "pairs": {1.0: 0.79}}, tolerance=0.0) == "svm"
    assert pick_basis({"svm": svm}) == "svm"


def test_each_attribute_gets_its_own_basis_and_alpha_and_a_gain_over_the_modes():
    def grid(a, b, c):
        return {1.0: a, 1.5: b, 2.0: c}

    flat = {"svm": grid(0.0, 0.0, 0.0)}
    rows = (
        [("shelf", True, {**flat, "pairs": grid(0.0, 0.5, 1.0)})] * 3
        + [("shelf", True, {**flat, "pairs": grid(0.0, 1.0, 0.9)})]
        + [("shelf", False, {"pairs": grid(1.0, 0.5, 0.0), "svm": grid(1.0, 1.0, 1.0)})] * 4
        + [("legs", True, {"pairs": grid(0.2, 0.2, 0.2), "svm": grid(0.2, 0.9, 0.9)})] * 4
        + [("drawer", True, {"pairs": grid(1.0, 1.0, 1.0), "svm": grid(0.0, 0.0, 0.0)})] * 2
    )
    out = pick_attribute_alphas(rows, mode_alpha=1.0, mode_basis="pairs", min_cases=4)
    shelf = out["shelf"]["add"]
    assert (shelf["basis"], shelf["alpha"], shelf["gain"]) == ("pairs", 2.0, 2.0)  # mean 0.975 against 0.625
    assert shelf["cases"] == 4 and shelf["by_alpha"]["1.5"] == pytest.approx(0.625) and shelf["best_by_basis"]["svm"] == 0.0
    assert (out["shelf"]["remove"]["basis"], out["shelf"]["remove"]["alpha"]) == ("pairs", 1.0)  # a tie: the mode's basis
    assert (out["legs"]["add"]["basis"], out["legs"]["add"]["alpha"]) == ("svm", 1.5)  # the other basis, its smaller α
    assert out["legs"]["add"]["by_alpha"]["1.5"] == pytest.approx(0.9)
    assert (out["drawer"]["add"]["basis"], out["drawer"]["add"]["alpha"], out["drawer"]["add"]["cases"]) == (
        "pairs",
        1.0,
        2,
    )  # too few
    halved = pick_attribute_alphas(rows, mode_alpha=1.0, mode_basis="pairs", min_cases=4, tolerance=0.5)
    assert halved["shelf"]["add"]["alpha"] == 1.5  # within the tolerance of the best, the smaller
    few = pick_attribute_alphas(rows, mode_alpha=1.5, mode_basis="svm", min_cases=1)["drawer"]["add"]
    assert few["basis"] == "pairs" and few["gain"] == pytest.approx(1 / 1.5)


def test_an_attributes_basis_and_gain_apply_to_its_own_sign_unless_a_basis_is_forced(tmp_path):
    folder = tmp_path / "chair"
    shutil.copytree(BUNDLES_DIR / "chair", folder)
    attr = json.loads((folder / "manifest.json").read_text())["alphas"]["attribute"]
    ex = load_explorer("chair", folder=folder)
    a, b = ex.attributes[:2]
    mode, other = ex.attribute_basis, next(x for x in ex.attribute_bases if x != ex.attribute_basis)
    raw = {
        (x, w, basis): ex.attribute_direction({x: w}, basis=basis).vector
        for x in (a, b)
        for w in (1.0, -1.0)
        for basis in (mode, other)
    }
    attr = {**attr, "by_attribute": {a: {"add": {"basis": other, "gain": 2.0}, "remove": {"basis": mode, "gain": 0.5}}}}
    alphas = {**ex.manifest["alphas"], "attribute": attr}
    update_manifest(folder, alphas=alphas)
    ex = load_explorer("chair", folder=folder)
    assert ex.attribute_calibration(a, True) == (other, 2.0) and ex.attribute_calibration(a, False) == (mode, 0.5)
    assert ex.attribute_calibration(b, True) == (mode, 1.0)  # none calibrated: the mode's basis, no gain
    np.testing.assert_allclose(ex.attribute_direction(a).vector, 2.0 * raw[a, 1.0, other], rtol=1e-6)
    np.testing.assert_allclose(ex.attribute_direction({a: -1.0}).vector, 0.5 * raw[a, -1.0, mode], rtol=1e-6)
    np.testing.assert_allclose(
        ex.attribute_direction({a: 1.0, b: -1.0}).vector, 2.0 * raw[a, 1.0, other] + raw[b, -1.0, mode], rtol=1e-5, atol=1e-7
    )
    for basis in (mode, other):  # a forced basis is uncalibrated
        np.testing.assert_allclose(ex.attribute_direction(a, basis=basis).vector, raw[a, 1.0, basis])
    for bad in (
        {a: {"add": {"gain": float("nan")}}},
        {a: {"add": {"gain": -1.0}}},
        {"wings": {"add": {"gain": 1.0}}},
        {a: {"sideways": {"gain": 1.0}}},
        {a: {"add": {}}},
        {a: "2"},
        {a: {"add": {"gain": 1.0, "basis": "pca"}}},
    ):
        update_manifest(folder, alphas={**alphas, "attribute": {**attr, "by_attribute": bad}})
        with pytest.raises(BundleError, match=r"calibrated gain.*--calibrate-only"):
            load_explorer("chair", folder=folder)


@pytest.mark.slow
def test_calibration_writes_alphas_the_engine_then_uses(tmp_path):
    folder = tmp_path / "chair"
    shutil.copytree(BUNDLES_DIR / "chair", folder)
    before = {p.name: p.read_bytes() for p in folder.glob("*.safetensors")}
    manifest = calibrate_bundle("chair", folder=folder, n=1)
    assert set(manifest["alphas"]) == {"attribute", "text"}
    for entry in manifest["alphas"].values():
        assert entry["split"] == "val" and entry["cases"] == 2
        assert str(entry["alpha"]) in entry["by_alpha"]
        scores = [v["score"] for v in entry["by_alpha"].values()]
        assert all(0.0 <= s <= 1.0 for s in scores)
    attr = manifest["alphas"]["attribute"]
    assert set(attr["by_basis"]) == {"svm", "pairs"}  # both bases scored, the better one kept
    assert (
        attr["by_basis"][attr["basis"]]["best_score"]
        >= max(v["best_score"] for v in attr["by_basis"].values()) - CALIBRATION_TOLERANCE
    )
    assert attr["by_alpha"] == attr["by_basis"][attr["basis"]]["by_alpha"]
    assert attr["alpha"] <= 1.5  # the mode's α is one the slider reaches
    for a, signs in attr["by_attribute"].items():  # one add and one remove case: too few for an α of its own
        assert a in manifest["directions"]
        assert all(v["gain"] == 1.0 and v["cases"] == 1 and v["basis"] == attr["basis"] for v in signs.values())
    ex = load_explorer("chair", folder=folder)
    assert ex.attribute_basis == attr["basis"]
    assert ex.default_alpha("attribute") == manifest["alphas"]["attribute"]["alpha"]
    assert ex.default_alpha("text") == manifest["alphas"]["text"]["alpha"]
    assert ex.default_alpha("sketch") == 1.0  # not calibrated: the sketch mode picks α itself
    # the weights (and so their hashes in the manifest) are untouched
    assert {p.name: p.read_bytes() for p in folder.glob("*.safetensors")} == before


def test_toggle_pair_directions_find_the_attributes_own_effect_where_unpaired_codes_are_confounded():
    # codes: the attribute adds v; among the unpaired shapes it mostly goes with another kind of
    # shape, a large move along u; inside a pair (S, toggle(S, A)) only the attribute differs
    rng = np.random.default_rng(0)
    m, n, extra = 16, 200, 1000
    v, u = np.eye(m)[0] * 0.3, np.eye(m)[1] * 2.0
    base = rng.normal(0, 0.05, (n + extra, m))
    kind = rng.random(n + extra) < 0.5
    base[n:] += kind[n:, None] * u
    has = rng.random(n + extra) < 0.5
    has[n:] = kind[n:] ^ (rng.random(extra) < 0.1)
    codes = np.concatenate([base + has[:, None] * v, base[:n] + (~has[:n])[:, None] * v]).astype(np.float32)
    labels = np.r_[has, ~has[:n]].astype(np.float32)[:, None]  # rows: anchors, unpaired, partners
    partner = np.r_[np.arange(n) + n + extra, np.full(extra, -1), np.arange(n)]
    toggled = np.r_[np.zeros(n), np.full(extra, -1), np.zeros(n)].astype(np.int64)
    normals, gaps, info = pair_directions([codes], labels, partner, toggled, ("a",))
    assert normals[0] @ (v / np.linalg.norm(v)) > 0.99
    assert gaps[0] == pytest.approx(0.3, rel=0.05)
    assert info["a"]["pairs"] == n
    # the class-mean difference of all codes mixes in u, what merely goes with the attribute
    y = labels[:, 0] > 0.5
    unpaired = codes[y].mean(0) - codes[~y].mean(0)
    assert abs(unpaired @ u) / (np.linalg.norm(unpaired) * np.linalg.norm(u)) > 0.5
    with pytest.raises(ValueError, match="no toggle pairs of b"):
        pair_directions([codes], np.c_[labels, labels], partner, toggled, ("a", "b"))


def _two_pairs():
    """Two toggle pairs of attribute 0: anchor 0 lacks it (its partner 2 has it), anchor 1 has it
    (3 does not); (z, labels, partner, toggled, Δ)."""
    z = np.array([[0.0], [1.0], [2.0], [3.0]], np.float32)
    labels = np.array([[0.0], [1.0], [1.0], [0.0]], np.float32)
    partner, toggled = np.array([2, 3, 0, 1]), np.zeros(4, np.int64)
    return z, labels, partner, toggled, np.array([[0.5, -0.5]], np.float32)


def test_edit_pair_rows_step_each_pair_toward_its_partner():
    codes = [np.arange(8, dtype=np.float32).reshape(4, 2), 10 + np.arange(8, dtype=np.float32).reshape(4, 2)]
    z, labels, partner, toggled, delta = _two_pairs()
    c, t = edit_pair_rows(codes, z, labels, partner, toggled, delta)
    assert c.shape == (8, 2) and t.shape == (8, 1)
    # clean sketches: c(0) + Δ → z(2), c(1) − Δ → z(3) (1 has it, 3 does not), then the way back
    np.testing.assert_array_equal(
        c[:4], [codes[0][0] + delta[0], codes[0][1] - delta[0], codes[0][2] - delta[0], codes[0][3] + delta[0]]
    )
    np.testing.assert_array_equal(t[:4, 0], [2.0, 3.0, 0.0, 1.0])
    np.testing.assert_array_equal(
        c[4:], [codes[1][0] + delta[0], codes[1][1] - delta[0], codes[1][2] - delta[0], codes[1][3] + delta[0]]
    )


def test_co_optimized_rows_step_from_the_co_optimized_codes():
    # c̃ differs from the clean sketch codes
    clean, hand = np.arange(8, dtype=np.float32).reshape(4, 2), 10 + np.arange(8, dtype=np.float32).reshape(4, 2)
    c_opt = clean + np.array([[0.1, 0.2], [0.3, 0.4], [0.5, 0.6], [0.7, 0.8]], np.float32)
    z, labels, partner, toggled, delta = _two_pairs()
    c, t = co_optimized_rows(c_opt, clean, [clean, hand], z, labels, partner, toggled, delta)
    assert c.shape == (4 + 2 * 4 + 4, 2) and t.shape == (16, 1)
    # every shape's own c̃ → z(S)
    np.testing.assert_array_equal(c[:4], c_opt)
    np.testing.assert_array_equal(t[:4, 0], [0.0, 1.0, 2.0, 3.0])
    # the sketch step: c̃(S) + c(S') − c(S) → z(S') with I' clean, then drawn by hand
    np.testing.assert_allclose(
        c[4:8],
        [
            c_opt[0] + clean[2] - clean[0],
            c_opt[1] + clean[3] - clean[1],
            c_opt[2] + clean[0] - clean[2],
            c_opt[3] + clean[1] - clean[3],
        ],
    )
    np.testing.assert_allclose(
        c[8:12],
        [
            c_opt[0] + hand[2] - clean[0],
            c_opt[1] + hand[3] - clean[1],
            c_opt[2] + hand[0] - clean[2],
            c_opt[3] + hand[1] - clean[3],
        ],
    )
    np.testing.assert_array_equal(t[4:12, 0], [2.0, 3.0, 0.0, 1.0] * 2)
    # the attribute step from c̃, toward the partner having A or not
    np.testing.assert_allclose(c[12:], [c_opt[0] + delta[0], c_opt[1] - delta[0], c_opt[2] - delta[0], c_opt[3] + delta[0]])
    np.testing.assert_array_equal(t[12:, 0], [2.0, 3.0, 0.0, 1.0])
