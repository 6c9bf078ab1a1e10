"""The demo shapes' co-optimized codes shipped in the bundles (core.explore.demo_starts)."""

from __future__ import annotations

import dataclasses
import json
import shutil

import numpy as np
import pytest
import torch

from core.bundle import BundleError, add_bundle_file, load_bundle
from core.explore import BUNDLES_DIR, load_explorer
from core.explore.config import DEFAULT_CONFIG
from core.explore.demo_starts import STEM, DemoStarts, co_optimization_settings, compute
from core.shapes import CATEGORIES, generate

pytestmark = pytest.mark.skipif(not (BUNDLES_DIR / "chair" / "manifest.json").exists(), reason="no shipped bundles")


@pytest.fixture(scope="module")
def chair():
    return load_explorer("chair")


def test_every_bundle_ships_its_demos_starts_under_the_engines_settings():
    # a change of the co-optimization settings, E_I, E_S or the renderer makes the shipped codes
    # miss (a start then co-optimizes as before): this says when they must be written again
    for category in CATEGORIES:
        ex = load_explorer(category)
        records = ex.bundle_manifest.demo_shapes
        assert ex.manifest[STEM]["settings"] == co_optimization_settings(DEFAULT_CONFIG)
        starts = ex._starter._demo_starts
        assert starts is not None and len(starts.keys) == len(records) == 24
        for i in (0, 11, 23):
            shape = ex.demo_shapes(24)[i]
            c, z = ex._starter.shape_codes(shape)
            found = starts.lookup(records[i], c, z, ex.cfg)
            assert found is not None, f"{category} demo {i}: its codes no longer match the shipped start"


def test_a_demo_starts_from_the_shipped_codes_as_it_would_co_optimize(chair):
    shape = chair.demo_shapes(1)[0]
    shipped = chair.start(shape)
    fresh = load_explorer("chair", cfg=dataclasses.replace(DEFAULT_CONFIG, shipped_demo_starts=False)).start(shape)
    assert shipped.shipped_codes and not fresh.shipped_codes
    np.testing.assert_array_equal(shipped.clip_code_opt, fresh.clip_code_opt)
    assert shipped.loss_curve == pytest.approx(fresh.loss_curve, rel=1e-6) and shipped.iterations == fresh.iterations
    assert shipped.fit["start_iou"] == fresh.fit["start_iou"] and shipped.confidence == fresh.confidence


def test_other_shapes_and_other_settings_co_optimize(chair):
    other = generate("chair", 99_999)  # no demo
    assert not chair.start(other).shipped_codes
    records = chair.bundle_manifest.demo_shapes
    starts = chair._starter._demo_starts
    c, z = chair._starter.shape_codes(chair.demo_shapes(1)[0])
    assert starts.lookup(records[0], c, z, chair.cfg) is not None
    assert starts.lookup(records[0], c + 0.01 * np.abs(c).max(), z, chair.cfg) is None  # another E_I or renderer
    assert starts.lookup(records[0], c, z * 1.01, chair.cfg) is None  # another E_S
    assert starts.lookup(records[0], c, z, dataclasses.replace(chair.cfg, co_opt_lr=1e-4)) is None
    assert starts.lookup(records[1], c, z, chair.cfg) is None  # another demo's codes


def test_starts_written_into_a_bundle_load_back_and_tampering_is_refused(tmp_path):
    folder = tmp_path / "chair"
    shutil.copytree(BUNDLES_DIR / "chair", folder)
    records = [{"seed": i} for i in range(3)]
    curves = {0: [3.0, 2.0], 1: [5.0, 4.0, 3.5, 3.0], 2: [1.0]}
    tensors, entry = compute(
        records,
        lambda r: (np.full(4, r["seed"], np.float32), np.full(2, -r["seed"], np.float32)),
        lambda c, z: (c * 2, curves[int(c[0])]),
        DEFAULT_CONFIG,
    )
    assert tuple(tensors["curves"].shape) == (3, 4) and bool(torch.isnan(tensors["curves"][2, 1:]).all())
    add_bundle_file(folder, STEM, tensors, **{STEM: entry})
    manifest, loaded = load_bundle(folder)
    starts = DemoStarts.from_bundle(records, loaded[STEM], manifest[STEM])
    assert starts is not None and starts.curves == tuple(tuple(curves[i]) for i in range(3))
    c_opt, curve = starts.lookup({"seed": 1}, np.ones(4), -np.ones(2), DEFAULT_CONFIG)
    np.testing.assert_array_equal(c_opt, np.full(4, 2.0))
    assert curve == curves[1]
    assert DemoStarts.from_bundle(records[:2], loaded[STEM], manifest[STEM]) is None  # rows for other demos
    written = json.loads((folder / "manifest.json").read_text())["files"][f"{STEM}.safetensors"]
    assert written["tensors"]["curves"]["shape"] == [3, 4]
    path = folder / f"{STEM}.safetensors"
    data = bytearray(path.read_bytes())
    data[-1] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(BundleError, match="SHA-256"):
        load_bundle(folder)
