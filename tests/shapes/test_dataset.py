"""Datasets: splits, the balanced attribute sampler, the on-disk cache."""

from __future__ import annotations

import json

import numpy as np
import pytest

from core.errors import DatasetError
from core.shapes import CATEGORIES, attributes, sdf_grid
from core.shapes.dataset import build_dataset


@pytest.mark.parametrize("category", CATEGORIES)
def test_training_split_has_a_thousand_with_and_without_each_attribute(category, tmp_path):
    ds = build_dataset(category, 3125, seed=0, cache_dir=tmp_path)
    assert len(ds.shapes("train")) >= 2500
    counts = ds.attribute_counts("train")
    for a in attributes(category):
        assert counts[a]["with"] >= 1000 and counts[a]["without"] >= 1000, (a, counts[a])
    assert ds.manifest["attribute_counts_train"] == counts


def test_splits_are_disjoint_and_deterministic(tmp_path):
    a = build_dataset("car", 60, seed=3, cache_dir=tmp_path / "a")
    b = build_dataset("car", 60, seed=3, cache_dir=tmp_path / "b")
    assert a.manifest["records_sha256"] == b.manifest["records_sha256"]
    seeds = [set(s.seed for s in a.shapes(split)) for split in ("train", "val", "test")]
    assert not (seeds[0] & seeds[1] or seeds[0] & seeds[2] or seeds[1] & seeds[2])
    assert [len(s) for s in seeds] == [48, 6, 6]
    c = build_dataset("car", 60, seed=4, use_cache=False)
    assert c.manifest["records_sha256"] != a.manifest["records_sha256"]


def test_cache_round_trip_and_manifest(tmp_path):
    ds = build_dataset("table", 30, seed=1, cache_dir=tmp_path)
    manifest = json.loads((ds.path / "manifest.json").read_text())
    assert manifest["generator_version"] and manifest["n"] == 30
    again = build_dataset("table", 30, seed=1, cache_dir=tmp_path)
    assert [s.key() for s in again.shapes("test")] == [s.key() for s in ds.shapes("test")]
    grids = ds.sdf_grids("val", resolution=24, workers=1)
    assert grids.shape == (3, 24, 24, 24) and grids.dtype == np.float16
    np.testing.assert_allclose(grids[0], sdf_grid(ds.shapes("val")[0], 24), atol=2e-3)
    cached = again.sdf_grids("val", resolution=24)
    assert np.array_equal(np.asarray(cached), grids)
    # a damaged cache is rebuilt, not trusted
    (ds.path / "records.jsonl").write_text("garbage\n")
    rebuilt = build_dataset("table", 30, seed=1, cache_dir=tmp_path)
    assert rebuilt.manifest["records_sha256"] == ds.manifest["records_sha256"]


def test_parallel_grids_match_serial(tmp_path):
    ds = build_dataset("chair", 100, seed=2, use_cache=False)
    shapes = ds.shapes("test")
    from core.shapes.dataset import compute_grids

    assert np.array_equal(compute_grids(shapes, 20, workers=2), compute_grids(shapes, 20, workers=1))


def test_impossible_requests_are_refused():
    with pytest.raises(DatasetError, match="ask for n"):
        build_dataset("chair", 100, min_per_attribute=1000, use_cache=False)
    with pytest.raises(DatasetError, match="at least 3"):
        build_dataset("chair", 2, use_cache=False)
