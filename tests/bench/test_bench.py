"""The benchmark's judges on known shapes, its measures, and `clipxplore bench` end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import linalg

from app.launcher import main
from core.bench.measures import FrechetReference
from core.bench.run import METHODS, MODES, BenchConfig, run_case, targets_met
from core.errors import ShapeError
from core.explore import BUNDLES_DIR
from core.explore.evaluate import cases
from core.explore.judge import JUDGE_RESOLUTION, CaseJudge
from core.shapes import CATEGORIES, attributes, generate, sdf_grid, toggle

needs_bundles = pytest.mark.skipif(not (BUNDLES_DIR / "chair" / "manifest.json").exists(), reason="no shipped bundles")


def _judgeable(shape, attribute) -> bool:
    try:
        CaseJudge(shape, attribute)
    except ShapeError:
        return False
    return True


def _without(category: str, attribute: str):
    """A shape lacking the attribute whose edit, both ways, shows at 64³."""
    for seed in range(200):
        s = generate(category, seed)
        t = toggle(s, attribute)
        if not s.attributes[attribute] and t.attributes[attribute] and _judgeable(s, attribute) and _judgeable(t, attribute):
            return s
    raise AssertionError(f"no {category} without {attribute} in 200 seeds")


def test_a_chair_given_armrests_is_judged_to_have_them():
    s = _without("chair", "armrests")
    judge = CaseJudge(s, "armrests")
    with_armrests = sdf_grid(toggle(s, "armrests"), JUDGE_RESOLUTION)
    assert judge.shows_edit(with_armrests)
    assert not judge.shows_edit(sdf_grid(s, JUDGE_RESOLUTION))
    scores = judge.judge(with_armrests)
    assert scores == {"success": True, "preservation": 1.0, "gt_iou": 1.0}


@pytest.mark.parametrize("category", CATEGORIES)
def test_the_judge_reads_every_attribute_of_exact_shapes(category):
    """toggle(S, A) shows the edit of A and keeps every other attribute; S itself shows no edit,
    in both directions (adding to a shape that lacks A, removing from its toggle)."""
    for a in attributes(category):
        s = _without(category, a)
        for src in (s, toggle(s, a)):
            judge = CaseJudge(src, a)
            t = sdf_grid(toggle(src, a), JUDGE_RESOLUTION)
            assert judge.shows_edit(t), a
            assert not judge.shows_edit(sdf_grid(src, JUDGE_RESOLUTION)), a
            assert judge.preservation(t) == 1.0, a


def test_an_edit_thinner_than_a_voxel_is_not_judged():
    """Some roof racks are sub-voxel at 64³: such a case is refused rather than judged by chance."""
    invisible = [
        (s, "roof_rack")
        for s in (generate("car", k) for k in range(60))
        if s.attributes["roof_rack"] and not _judgeable(s, "roof_rack")
    ]
    assert invisible, "expected at least one car whose roof rack no 64³ voxel sees"
    with pytest.raises(ShapeError, match="no voxel"):
        CaseJudge(*invisible[0])
    assert all(_judgeable(c.shape, c.attribute) for c in cases("car", 3, 3))


def test_a_shape_that_lost_another_part_is_not_preserved():
    s = _without("chair", "armrests")
    other = next(b for b in attributes("chair") if b != "armrests" and s.attributes[b] and toggle(s, b).attributes[b] is False)
    both = sdf_grid(toggle(toggle(s, "armrests"), other), JUDGE_RESOLUTION)
    judge = CaseJudge(s, "armrests")
    assert judge.shows_edit(both)
    assert judge.preservation(both) < 1.0


def test_frechet_distance_matches_scipy_and_is_zero_on_the_reference():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(300, 16))
    y = rng.normal(size=(120, 16)) * 1.3 + 0.2
    ref = FrechetReference(x, components=6)
    p, q = (x - ref.mean) @ ref.axes.T, (y - ref.mean) @ ref.axes.T
    c1, c2 = np.cov(p, rowvar=False), np.cov(q, rowvar=False)
    expected = np.sum((p.mean(0) - q.mean(0)) ** 2) + np.trace(c1 + c2 - 2 * linalg.sqrtm(c1 @ c2).real)
    assert ref.distance(y) == pytest.approx(expected, rel=1e-6)
    assert ref.distance(x) == pytest.approx(0.0, abs=1e-9)
    assert ref.distance(x[:3]) > 0  # few samples, singular covariance: still a finite number
    assert np.isfinite(ref.distance(x[:3]))


def test_ours_must_lead_the_baselines_but_not_the_ablation_or_the_unedited_reference():
    def scores(**by_method):
        return {m: {"success": 0.9, "preservation": 0.9, "gt_iou": v, "success_x_preservation": v} for m, v in by_method.items()}

    res = {
        "attribute": scores(ours=0.8, ours_other_basis=0.85, svm_shape_space=0.5, pairs_shape_space=0.7),
        "text": scores(ours=0.8, mapper_direct=0.4, no_coopt=0.6),
        "sketch": scores(ours=0.7, ours_vl_pick=0.6, edited_sketch_recon=0.5, no_coopt=0.55, no_edit=0.75),
    }
    t = targets_met({"chair": res})["chair"]
    assert set(t["attribute"]["ahead_of_baselines"]) == {"svm_shape_space", "pairs_shape_space"}
    assert set(t["sketch"]["ahead_of_baselines"]) == {"ours_vl_pick", "edited_sketch_recon", "no_coopt"}
    assert all(v["ahead"] for mode in MODES for v in t[mode]["ahead_of_baselines"].values())
    res["sketch"]["no_coopt"]["gt_iou"] = 0.71  # a baseline ahead of ours is reported
    assert not targets_met({"chair": res})["chair"]["sketch"]["ahead_of_baselines"]["no_coopt"]["ahead"]


@pytest.mark.slow
@needs_bundles
def test_a_case_is_deterministic():
    from core.bench.baselines import shape_space_svm
    from core.explore.explorer import ExploreConfig, load_explorer

    ex = load_explorer("chair", cfg=ExploreConfig(co_opt_iterations=40))
    svm = shape_space_svm(ex, per_class=40, limit=200)
    case = cases("chair", 1, 0)[0]
    cfg = BenchConfig(alphas=1, auto_n=2)
    a, b = run_case(ex, svm, case, cfg), run_case(ex, svm, case, cfg)
    for mode in MODES:
        for m in METHODS[mode]:
            assert a["results"][mode][m]["default"].scores.keys() == b["results"][mode][m]["default"].scores.keys()
            for k in ("success", "preservation", "gt_iou"):
                assert a["results"][mode][m]["default"].scores[k] == b["results"][mode][m]["default"].scores[k], (mode, m, k)
    assert a["recon"] == b["recon"]


@pytest.mark.slow
@needs_bundles
def test_bench_quick_writes_a_valid_bench_json_and_report(tmp_path, capsys):
    out = tmp_path / "bench"
    assert main(["bench", "--quick", "--categories", "chair", "--cases", "1", "--speed-repeats", "1", "--out", str(out)]) == 0
    bench = json.loads((out / "bench.json").read_text())
    assert bench["version"] == 1 and bench["quick"] is True
    chair = bench["categories"]["chair"]
    for mode in MODES:
        assert set(chair[mode]) == set(METHODS[mode])
        for m, r in chair[mode].items():
            assert r["n"] == 1
            for k in ("success", "preservation", "gt_iou"):
                assert 0.0 <= r[k] <= 1.0, (mode, m, k)
                assert 0.0 <= r["best_alpha"][k] <= 1.0
            assert r["best_alpha"]["success_x_preservation"] >= r["success_x_preservation"] - 1e-9 or mode == "sketch"
            if mode != "attribute":
                assert -1.0 <= r["clip_s"] <= 1.0
    assert set(chair["recon"]) == {"shape_space_iou", "mapper_iou", "coopt_iou"}
    assert chair["recon"]["coopt_iou"] > 0.5
    assert 0.0 <= chair["judge_accuracy"] <= 1.0
    auto = chair["auto_alpha"]  # automatic α against every fixed α of its candidates
    assert len(auto["fixed"]) == bench["config"]["auto_n"] and auto["success"] in (0.0, 1.0)
    assert auto["best_fixed_success"] == max(f["success"] for f in auto["fixed"])
    assert auto["met"] == (auto["success"] >= auto["best_fixed_success"])
    assert set(bench["speed_ms"]) >= {"start", "preview", "candidates_8", "auto_alpha"}
    # every figure took time; of a start's stages, a demo's co-optimization is a lookup of its shipped c̃ (about 0)
    speed = bench["speed_ms"]
    assert all(v > 0 for k, v in speed.items() if not k.startswith("start_")) and all(v >= 0 for v in speed.values())
    report = (out / "report.md").read_text()
    assert "## chair" in report and "## Targets" in report and " bars met." in report and "## Automatic α" in report
    for name in ("bars_attribute.png", "bars_text.png", "bars_sketch.png", "alpha_chair.png", "examples_chair.png"):
        assert (out / name).stat().st_size > 1000, name
        assert f"]({name})" in report
    assert "wrote" in capsys.readouterr().out


def test_the_automatic_alpha_row_compares_with_the_best_fixed_alpha():
    from core.bench.run import auto_alpha_summary

    rows = [
        {"alphas": [0.5, 1.0, 1.5], "success": [False, True, True], "index": 1},
        {"alphas": [0.5, 1.0, 1.5], "success": [False, False, True], "index": 1},
    ]
    s = auto_alpha_summary(rows)
    assert s["success"] == 0.5 and s["best_fixed_alpha"] == 1.5 and s["best_fixed_success"] == 1.0 and not s["met"]
    rows[1]["index"] = 2
    assert auto_alpha_summary(rows)["met"]


def test_bench_refuses_an_unknown_category(tmp_path, capsys):
    assert main(["bench", "--quick", "--categories", "sofa", "--out", str(tmp_path)]) == 2
    assert "unknown categories sofa" in capsys.readouterr().err
