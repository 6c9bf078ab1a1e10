"""Local sketch edits: the region a drawing changed, its voxels, and the engine decoding only there."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from core.explore import BUNDLES_DIR, load_explorer
from core.explore.explorer import ExploreConfig
from core.explore.local import edit_region, region_weights
from core.shape_space.metrics import iou
from core.shapes import toggle
from core.sketch import render_sketch
from core.sketch.views import View, canonical_view


def _paper(size: int = 64) -> np.ndarray:
    return np.ones((size, size), np.float32)


def test_the_region_is_the_changed_strokes_widened_and_what_they_enclose():
    before = _paper()
    after = before.copy()
    after[10:31, 10] = after[10:31, 30] = 0.0  # a square outline drawn in
    after[10, 10:31] = after[30, 10:31] = 0.0
    region = edit_region(before, after, pad=0)
    assert region[20, 20]  # inside the outline: enclosed paper
    assert region[10, 15] and not region[5, 5] and not region[40, 40]
    assert region.sum() == 21 * 21
    wide = edit_region(before, after, pad=3)
    assert wide[7, 20] and not wide[5, 20] and wide.sum() > region.sum()
    # an open stroke encloses nothing; nothing changed, nothing in the region
    line = before.copy()
    line[20, 5:40] = 0.0
    assert edit_region(before, line, pad=0).sum() == 35
    assert not edit_region(after, after, pad=4).any()


def test_an_edit_of_another_size_is_compared_at_the_sketchs_size():
    before = _paper(64)
    after = np.ones((128, 128), np.float32)
    after[40:80, 40:80] = 0.0  # a filled block, twice the size
    region = edit_region(before, after, pad=0)
    assert region.shape == (64, 64) and region[30, 30] and not region[5, 5]


def test_voxels_take_the_region_they_are_seen_through():
    view = canonical_view("table")
    side, size = 9, 64
    axis = np.linspace(-0.5, 0.5, side)
    x, y, _ = view.project(np.array([[axis[4], axis[4], axis[4]]]), size)  # the cube's centre node
    region = np.zeros((size, size), bool)
    region[int(y[0]), int(x[0])] = True
    m = region_weights(region, view, side)
    assert m.shape == (side,) * 3 and m[4, 4, 4] == 1.0
    # every voxel with that pixel on its ray, and only those: a short line of voxels through the centre
    assert 1 <= m.sum() <= side
    # a view that frames the whole cube sees every voxel; the table's closer one crops a few corners
    assert region_weights(np.ones((size, size), bool), View(azimuth_deg=35.0, elevation_deg=22.0), side).min() == 1.0
    assert 0.9 < region_weights(np.ones((size, size), bool), view, side).mean() < 1.0
    assert region_weights(np.zeros((size, size), bool), view, side).max() == 0.0


needs_bundles = pytest.mark.skipif(not (BUNDLES_DIR / "table" / "manifest.json").exists(), reason="no shipped bundles")


@pytest.fixture(scope="module")
def table():
    return load_explorer("table")


@pytest.fixture(scope="module")
def edit(table):
    shape = next(s for s in table.demo_shapes(24) if not s.attributes["shelf"])
    start = table.start(shape)
    edited = render_sketch(toggle(shape, "shelf"), size=table.cfg.sketch_size, category="table")
    return start, edited, table.sketch_direction(start, edited)


@needs_bundles
def test_a_sketch_edit_changes_the_shape_only_where_the_drawing_changed(table, edit):
    """The local decode itself, in the whole-shape setting (composed results: tests/explore/test_compose.py)."""
    start, _, d = edit
    assert d.region is not None and 0.02 < d.region_fraction < 0.6
    side = d.region.shape[0]  # a full grid of that many nodes puts one on every feature voxel
    unedited = table.space.decode_grid(table.map(start.clip_code_opt), side)
    table.whole_shape = True
    try:
        # at α = 0 the local decode is the start's own reconstruction
        np.testing.assert_allclose(table.grid_at(start, d, 0.0, side), unedited, atol=1e-5)
        local = table.grid_at(start, d, 1.0, side)
    finally:
        table.whole_shape = False
    # a grid node reads the 8 feature voxels around it: where all of them are outside the region it is untouched
    m = d.region
    touched = np.zeros_like(m, bool)
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                touched[: side - dx, : side - dy, : side - dz] |= m[dx:, dy:, dz:] > 0
                touched[dx:, dy:, dz:] |= m[: side - dx, : side - dy, : side - dz] > 0
    outside = ~touched
    assert outside.mean() > 0.3
    np.testing.assert_allclose(local[outside], unedited[outside], atol=1e-4)
    assert np.abs(local - unedited)[~outside].max() > 1e-3  # and inside it the edit does change the shape
    # so it keeps more of the input than the paper's decode everywhere at the same α
    everywhere = table.space.decode_grid(table.map(table.code_at(start, d, 1.0)), side)
    assert iou(local, unedited) > iou(everywhere, unedited)


@needs_bundles
def test_local_edits_run_through_candidates_auto_alpha_and_the_cache(table, edit):
    start, edited, d = edit
    auto = table.auto_alpha(start, d, edited, n=4)
    assert len(auto.candidates) == 4 and np.isfinite(auto.distances[auto.index])
    assert table.mesh_at(start, d, auto.alpha) is auto.candidates[auto.index].mesh  # one cache for both
    assert len(table.mesh_at(start, d, 1.0, "final").faces) > 100
    # the paper's decode everywhere is the same direction without its region
    plain = dataclasses.replace(d, region=None)
    assert plain.region_fraction == 1.0 and table.mesh_at(start, plain, 1.0) is not table.mesh_at(start, d, 1.0)


@needs_bundles
def test_local_edits_can_be_turned_off():
    ex = load_explorer("table", cfg=ExploreConfig(local_sketch_edits=False))
    shape = ex.demo_shapes(1)[0]
    start = ex.start(shape)
    edited = render_sketch(toggle(shape, "stretchers"), size=ex.cfg.sketch_size, category="table")
    assert ex.sketch_direction(start, edited).region is None
