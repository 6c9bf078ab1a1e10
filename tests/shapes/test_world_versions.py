"""The 1.1 world stays bit for bit what the shipped models learned; the styled world adds styles.

``world_1_1_digest.json`` holds, per category, the SHA-256 of the 1.1 records' primitives and
values of their SDF grids at fixed places (:func:`digests`). Rewrite it (``python tests/shapes/test_world_versions.py``) only
together with retrained shipped models.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from core.errors import ShapeError
from core.shapes import CATEGORIES, GENERATOR_VERSION, STYLED_WORLD, attributes, generate, generator, sdf_grid
from core.shapes.dataset import build_dataset

DIGEST = Path(__file__).with_name("world_1_1_digest.json")
SEEDS = range(12)
GRID_SEEDS = range(3)
GRID_SAMPLES = 256
GRID_TOLERANCE = 1e-5


def _variants(category: str) -> list[dict[str, bool] | None]:
    names = attributes(category)
    return [None, {a: False for a in names}, *({a: True} for a in names)]


def digests(category: str) -> dict[str, object]:
    """The SHA-256 of the 1.1 records' primitives (exact), and values of their SDF grids at fixed
    places: the last bits of an SDF differ from one CPU to another (numpy's SIMD paths for the
    rotations' trigonometry: a chair's and an airplane's grids hashed apart on an AMD EPYC), so
    the grids are compared to ``GRID_TOLERANCE``, far under any change of a shape."""
    prims = hashlib.sha256()
    for seed in SEEDS:
        for variant in _variants(category):
            try:
                shape = generate(category, seed, variant)
            except ShapeError:
                continue
            prims.update(json.dumps([repr(p.key()) for p in shape.primitives]).encode())
    grids = np.stack([sdf_grid(generate(category, seed), 24) for seed in GRID_SEEDS]).ravel()
    where = np.random.default_rng(0).choice(grids.size, GRID_SAMPLES, replace=False)
    values = [*grids[where], grids.mean(), np.abs(grids).mean()]
    return {"primitives": prims.hexdigest(), "grid_values": [round(float(v), 7) for v in values]}


@pytest.mark.parametrize("category", CATEGORIES)
def test_the_default_world_is_the_one_the_shipped_models_learned(category):
    got, want = digests(category), json.loads(DIGEST.read_text())[GENERATOR_VERSION][category]
    assert got["primitives"] == want["primitives"]
    np.testing.assert_allclose(got["grid_values"], want["grid_values"], rtol=0, atol=GRID_TOLERANCE)


@pytest.mark.parametrize("category", CATEGORIES)
def test_a_styled_record_is_its_1_1_twin_plus_styles(category):
    styles = generator(category).styles
    assert styles, f"the styled world has no {category} styles"
    for seed in range(6):
        old, new = generate(category, seed), generate(category, seed, world=STYLED_WORLD)
        assert new.attributes == old.attributes and new.seed == old.seed
        assert set(styles) <= set(new.params), "every style parameter is drawn"
        kept = set(old.params) - set(styles)
        assert {k: new.params[k] for k in kept} == {k: old.params[k] for k in kept}
        assert generate(category, seed, world=STYLED_WORLD).to_json() == new.to_json()


def test_an_unknown_world_is_refused_with_one_line():
    with pytest.raises(ShapeError, match="unknown shape world"):
        generate("chair", 0, world="9.9")


def test_datasets_of_the_two_worlds_are_kept_apart(tmp_path):
    a = build_dataset("chair", 30, cache_dir=tmp_path)
    b = build_dataset("chair", 30, cache_dir=tmp_path, world=STYLED_WORLD)
    assert a.path != b.path
    assert a.manifest["generator_version"] == GENERATOR_VERSION and b.manifest["generator_version"] == STYLED_WORLD
    again = build_dataset("chair", 30, cache_dir=tmp_path, world=STYLED_WORLD)
    assert [s.to_json() for s in again.shapes("train")] == [s.to_json() for s in b.shapes("train")]


if __name__ == "__main__":  # rewrite the digest file (only with retrained shipped models)
    data = json.loads(DIGEST.read_text()) if DIGEST.exists() else {}
    data[GENERATOR_VERSION] = {c: digests(c) for c in CATEGORIES}
    DIGEST.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    sys.exit(0)
