"""The exploration engine on the shipped bundles: every mode end to end, errors, bundle checks."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from core.bundle import BundleError
from core.errors import ExploreError
from core.explore import BUNDLES_DIR, load_explorer
from core.shapes import CATEGORIES, generate, toggle
from core.sketch import render_sketch

pytestmark = pytest.mark.skipif(not (BUNDLES_DIR / "chair" / "manifest.json").exists(), reason="no shipped bundles")


@pytest.fixture(scope="module")
def chair():
    return load_explorer("chair")


@pytest.fixture(scope="module")
def started(chair):
    shape = chair.demo_shapes(1)[0]
    if shape.attributes["armrests"]:
        shape = toggle(shape, "armrests")
    return chair.start(shape)


def test_every_category_has_a_verified_bundle():
    for c in CATEGORIES:
        ex = load_explorer(c)
        assert ex.category == c and len(ex.attributes) >= 7
        assert len(ex.demo_shapes(24)) == 24
        m = ex.manifest["metrics"]
        assert m["iou_co_optimized"] >= m["iou_mapped"]


def test_start_co_optimizes_towards_the_shape_code(chair, started):
    assert started.sketch.shape == (256, 256) and started.sketch.dtype == np.uint8
    assert started.loss_curve[-1] < started.loss_curve[0]
    assert np.linalg.norm(chair.map(started.clip_code_opt) - started.shape_code) < np.linalg.norm(
        chair.map(started.clip_code) - started.shape_code
    )
    assert len(started.reconstruction.faces) > 100
    assert started.description.startswith("a chair")


def test_co_optimization_stops_once_the_loss_stalls(chair, started):
    curve, cfg = started.loss_curve, chair.cfg
    n, w, keep = len(curve), cfg.co_opt_window, 1.0 - cfg.co_opt_min_gain
    assert w < n < cfg.co_opt_iterations and started.iterations == n
    # it stopped because the loss fell by less than the gain over the last window ...
    assert min(curve) > keep * min(curve[: n - w])
    # ... and not before: up to then every window brought at least that much
    assert all(min(curve[: it + 1]) <= keep * min(curve[: it - w + 1]) for it in range(w, n - 1))
    # the fit stopping there keeps the paper's bar (IoU of D_S(F(c̃)) ≥ 0.95 × that of D_S(z̄))
    assert started.fit["reconstruction_iou"] >= 0.95 * started.fit["encoder_iou"]


def test_batched_co_optimization_is_each_starts_own(chair, started):
    # the build co-optimizes the training shapes' codes together; each row must be what its own
    # start gives: the same stop and the same code
    from core.explore.explorer import co_optimize_batch

    other = chair.start(chair.demo_shapes(3)[2])
    codes = np.stack([started.clip_code, other.clip_code])
    targets = np.stack([started.shape_code, other.shape_code])
    c_opt, iterations = co_optimize_batch(chair.mapper, codes, targets, chair.cfg)
    assert abs(int(iterations[0]) - started.iterations) <= 5 and abs(int(iterations[1]) - other.iterations) <= 5
    np.testing.assert_allclose(c_opt[0], started.clip_code_opt, atol=2e-3)
    np.testing.assert_allclose(c_opt[1], other.clip_code_opt, atol=2e-3)


def test_start_reports_progress_and_can_be_cancelled(chair):
    import threading

    from core.errors import ExploreCancelled

    seen = []
    cancel = threading.Event()

    def progress(i, total, loss):
        seen.append(i)
        if i >= 100:
            cancel.set()

    with pytest.raises(ExploreCancelled):
        chair.start(generate("chair", 5), progress=progress, cancel=cancel)
    assert seen and seen[0] == 50


def test_attribute_mode_moves_the_shape(chair, started):
    d = chair.attribute_direction({"armrests": 1.0})
    assert d.mode == "attribute" and d.norm > 0
    a0 = chair.mesh_at(started, d, 0.0)
    a1 = chair.mesh_at(started, d, chair.default_alpha("attribute"))
    assert len(a1.faces) > 100
    assert abs(a1.volume - a0.volume) > 1e-4 or a1.bounds.tolist() != a0.bounds.tolist()
    both = chair.attribute_direction({"armrests": 1.0, "tall_back": 0.5})
    assert not np.allclose(both.vector, d.vector)


def test_attribute_directions_are_the_toggle_pairs_with_the_svm_kept_beside(chair, started):
    assert chair.attribute_bases == ("svm", "pairs") and chair.manifest["attribute_directions"] == "toggle_pairs"
    assert chair.attribute_basis == chair.manifest["alphas"]["attribute"]["basis"]  # the calibration's choice
    pairs, svm = chair.attribute_direction("stretchers", basis="pairs"), chair.attribute_direction("stretchers", basis="svm")
    basis, gain = chair.attribute_calibration("stretchers", True)  # the calibration's choice for adding them
    np.testing.assert_allclose(
        chair.attribute_direction("stretchers").vector, gain * {"pairs": pairs, "svm": svm}[basis].vector, rtol=1e-6
    )
    cos = float(pairs.vector @ svm.vector) / (pairs.norm * svm.norm)
    assert 0.8 < cos < 0.9999  # close to the SVM's normal, not the same
    k = chair.attributes.index("stretchers")
    assert pairs.norm == pytest.approx(chair.manifest["metrics"]["pairs"]["stretchers"]["class_gap"], rel=1e-3)
    # the SVM read-out: a step of one class gap along the SVM's direction moves a code one gap
    steps = chair.svm_positions(np.stack([started.clip_code, started.clip_code + svm.vector]))
    assert steps.shape == (2, len(chair.attributes))
    assert steps[1, k] - steps[0, k] == pytest.approx(1.0, rel=1e-3)
    with pytest.raises(ExploreError, match="no 'pca' attribute directions"):
        chair.attribute_direction("stretchers", basis="pca")


def test_text_mode(chair, started):
    d = chair.text_direction("a chair with armrests", start=started)
    assert d.mode == "text" and d.norm == pytest.approx(chair.text_scale, rel=1e-4)
    assert d.label == "“a chair” → “a chair with armrests”"  # the neutral source, not the description
    assert len(chair.mesh_at(started, d, 1.0).faces) > 100


def test_a_text_direction_keeps_to_the_sketch_codes_main_axes():
    import dataclasses

    from core.explore.explorer import ExploreConfig

    ex = load_explorer("chair", cfg=ExploreConfig(text_axes=8))
    plain = load_explorer("chair", cfg=dataclasses.replace(ExploreConfig(), text_axes=0))
    d = ex.text_direction("a chair with armrests", "a chair without armrests").vector
    raw = plain.text_direction("a chair with armrests", "a chair without armrests").vector
    codes = ex._train_codes - ex._train_codes.mean(0)
    top = np.linalg.svd(codes, full_matrices=False)[2][:8]
    assert np.linalg.norm(top @ d) == pytest.approx(np.linalg.norm(d), rel=1e-4)  # all of it in those axes
    assert np.linalg.norm(top @ raw) < 0.95 * np.linalg.norm(raw)  # which the plain difference is not (88% of it)
    assert np.linalg.norm(d) == pytest.approx(np.linalg.norm(raw), rel=1e-4)  # the same length
    assert float(d @ raw) > 0.3 * float(raw @ raw)  # and it still points the same way


def test_sketch_mode_and_auto_alpha(chair, started):
    edited = render_sketch(toggle(started.source, "armrests"))
    d = chair.sketch_direction(started, edited)
    auto = chair.auto_alpha(started, d, edited, n=6)
    assert len(auto.candidates) == 6 and auto.alpha == auto.candidates[auto.index].alpha
    # by default the largest α of those whose drawing shows the edit nearly as well as the best
    # (edit_distance within the plateau); the whole drawing's or the paper's E_I pick on request
    least = min(auto.edit_distances)
    assert auto.measure == "edit" and auto.edit_distances[auto.index] <= least + chair.cfg.auto_alpha_plateau * least
    assert all(e > least + chair.cfg.auto_alpha_plateau * least for e in auto.edit_distances[auto.index + 1 :])
    drawing = chair.auto_alpha(started, d, edited, n=6, measure="drawing")
    assert drawing.measure == "drawing" and drawing.distances[drawing.index] <= min(drawing.distances) * 1.1 + 1e-9
    paper = chair.auto_alpha(started, d, edited, n=6, measure="vl")
    assert paper.measure == "vl" and paper.similarities[paper.index] == max(paper.similarities)
    assert paper.similarities == auto.similarities and paper.distances == auto.distances
    with pytest.raises(ExploreError, match="edit, drawing, vl"):
        chair.auto_alpha(started, d, edited, n=2, measure="pixels")


def test_drawing_distance_is_zero_for_the_same_strokes_and_grows_with_a_missing_part(started):
    from core.sketch import drawing_distance

    sketch = started.sketch
    edited = render_sketch(toggle(started.source, "armrests"))
    assert drawing_distance(sketch, sketch) == 0.0
    shifted = np.roll(sketch, 3, axis=1)
    assert 0.0 < drawing_distance(sketch, shifted) <= 3.0
    assert drawing_distance(sketch, edited) > drawing_distance(sketch, shifted) / 3
    assert drawing_distance(sketch, np.full_like(sketch, 255)) == float("inf")


def test_candidates_span_the_trajectory(chair, started):
    d = chair.attribute_direction("armrests")
    cands = chair.candidates(started, d, 4)
    alphas = [c.alpha for c in cands]
    assert alphas == sorted(alphas) and alphas[-1] == pytest.approx(chair.alpha_range("attribute")[1])


def test_decode_cache_returns_the_same_mesh(chair, started):
    d = chair.attribute_direction("armrests")
    assert chair.mesh_at(started, d, 0.7) is chair.mesh_at(started, d, 0.7)


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda ex, st: ex.attribute_direction({"wings": 1.0}), "no attribute"),
        (lambda ex, st: ex.attribute_direction({}), "at least one"),
        (lambda ex, st: ex.text_direction("a chair", "a chair"), "same"),
        (lambda ex, st: ex.text_direction("", "a chair"), "target"),
        (lambda ex, st: ex.sketch_direction(st, np.full((256, 256), 255, np.uint8)), "empty"),
        (lambda ex, st: ex.sketch_direction(st, st.sketch), "same"),
        (lambda ex, st: ex.start(generate("car", 1)), "car"),
        (lambda ex, st: ex.mesh_at(st, ex.attribute_direction("armrests"), float("nan")), "not a number"),
        (lambda ex, st: ex.map(np.full(ex.vl.dim, np.nan)), "NaN"),
    ],
)
def test_errors_for_users(chair, started, call, message):
    with pytest.raises(ExploreError, match=message):
        call(chair, started)


def test_corrupted_or_mismatched_bundle_is_refused(tmp_path, chair):
    folder = tmp_path / "chair"
    shutil.copytree(BUNDLES_DIR / "chair", folder)
    mapper = folder / "mapper.safetensors"
    data = bytearray(mapper.read_bytes())
    data[-10] ^= 0xFF
    mapper.write_bytes(bytes(data))
    with pytest.raises(BundleError, match=r"SHA-256|sha256|changed|damaged"):
        load_explorer("chair", folder=folder)
    shutil.rmtree(folder)
    shutil.copytree(BUNDLES_DIR / "chair", folder)
    manifest = json.loads((folder / "manifest.json").read_text())
    manifest["vl"]["content_hash"] = "0" * 64
    (folder / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(BundleError, match="vision-language"):
        load_explorer("chair", folder=folder)
    manifest = json.loads((BUNDLES_DIR / "chair" / "manifest.json").read_text())
    manifest["alphas"]["attribute"]["basis"] = "pca"
    (folder / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(BundleError, match="'pca' attribute directions"):
        load_explorer("chair", folder=folder)
    with pytest.raises(BundleError, match="for 'chair'"):
        load_explorer("table", folder=BUNDLES_DIR / "chair")
    with pytest.raises(BundleError, match="build"):
        load_explorer("chair", folder=tmp_path / "nothing")


def test_a_mesh_category_is_guessed_among_those_its_layout_allows(chair):
    from core.shapes.mesh import shape_mesh

    table = shape_mesh(generate("table", 3), 96)
    guesses = chair.guess_mesh_category(table)
    assert max(guesses, key=guesses.get) == "table" and abs(sum(guesses.values()) - 1) < 1e-6
    assert guesses["chair"] == 0.0 and guesses["car"] == 0.0  # a top over its footprint: no back, no roof
    sketch = chair.render_sketch(table)
    only_cars = chair._starter.guess_category(sketch, allowed=("car",))
    assert only_cars["car"] == 1.0
    assert chair._starter.guess_category(sketch, allowed=()) == chair.guess_category(sketch)  # none allowed: the sketch alone


def test_many_starts_at_once_are_each_its_own(chair):
    # start_many co-optimizes its shapes together: each start is what its own start gives (to
    # rounding), a demo shape's c̃ still the bundle's
    shapes = [generate("chair", 1001), generate("chair", 1002), chair.demo_shapes(1)[0]]
    many = chair.start_many(shapes)
    assert [m.source for m in many] == shapes
    for shape, got in zip(shapes[:2], many[:2], strict=True):
        alone = chair.start(shape)
        assert not got.shipped_codes and abs(got.iterations - alone.iterations) <= 5
        assert len(got.loss_curve) == got.iterations
        np.testing.assert_allclose(got.clip_code_opt, alone.clip_code_opt, atol=2e-3)
        assert got.fit["start_iou"] == pytest.approx(alone.fit["start_iou"], abs=0.01)
    assert many[2].shipped_codes and np.array_equal(many[2].clip_code_opt, chair.start(shapes[2]).clip_code_opt)
    assert chair.start_many([]) == []
