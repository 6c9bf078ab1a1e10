"""Sketches of the procedural world: every category drawn, and a part edit changes only its region."""

from __future__ import annotations

import numpy as np
import pytest
from sketch_standins import shapes_or_skip

from core.sketch import canonical_view, ink_fraction, render_sketch, render_sketches, stroke_width

CATEGORIES = ("chair", "table", "airplane", "car")
REGION_MARGIN_PX = 4  # the part's projected box, grown by the stroke width and a little


def _region(view, lo, hi, size: int) -> np.ndarray:
    x0, y0, x1, y1 = view.project_box(lo, hi, size)
    region = np.zeros((size, size), bool)
    m = REGION_MARGIN_PX
    region[max(int(y0) - m, 0) : int(np.ceil(y1)) + m, max(int(x0) - m, 0) : int(np.ceil(x1)) + m] = True
    return region


@pytest.mark.parametrize("category", CATEGORIES)
def test_generated_shapes_sketch_in_their_canonical_view(category):
    shapes = shapes_or_skip()
    shape = shapes.generate(category, 0)
    img = render_sketch(shape)
    assert img.tobytes() == render_sketch(shape, canonical_view(category)).tobytes()
    assert img.tobytes() == render_sketch(shape).tobytes()
    assert 0.01 <= ink_fraction(img) <= 0.25
    assert 1.5 <= stroke_width(img) <= 2.5


def test_many_shapes_stay_in_the_ink_band():
    shapes = shapes_or_skip()
    objs = [shapes.generate(c, seed) for c in CATEGORIES for seed in range(1, 5)]
    imgs = render_sketches(objs, workers=1)
    for shape, img in zip(objs, imgs, strict=True):
        assert 0.01 <= ink_fraction(img) <= 0.25, f"{shape.category} seed {shape.seed}"


def test_toggling_armrests_changes_the_armrest_region_and_nowhere_else():
    shapes = shapes_or_skip()
    view = canonical_view("chair")
    checked = 0
    for seed in range(8):
        chair = shapes.generate("chair", seed)
        other = shapes.toggle(chair, "armrests")
        with_arms = chair if chair.attributes["armrests"] else other
        diff = (render_sketch(chair) < 128) ^ (render_sketch(other) < 128)
        region = _region(view, *shapes.part_region(with_arms, "armrests"), 256)
        assert diff[region].sum() > 200, f"seed {seed}: armrests barely change the sketch"
        assert diff[~region].sum() <= 0.02 * diff.sum(), f"seed {seed}: changes outside the armrest region"
        checked += 1
        if checked == 3:
            break
    assert checked == 3


def test_sdf_grid_of_a_shape_looks_like_its_mesh():
    shapes = shapes_or_skip()
    if not hasattr(shapes, "sdf_grid"):
        pytest.skip("core.shapes.sdf_grid is not available yet")
    chair = shapes.generate("chair", 2)
    from_grid = render_sketch(shapes.sdf_grid(chair, 64), category="chair") < 128
    from_mesh = render_sketch(chair) < 128
    # Marching cubes at 64^3 rounds edges, so compare blurred ink maps, not pixels.
    import cv2

    blur = lambda m: cv2.GaussianBlur(m.astype(np.float32), (0, 0), 3)  # noqa: E731
    a, b = blur(from_grid), blur(from_mesh)
    assert np.corrcoef(a.ravel(), b.ravel())[0, 1] > 0.6


@pytest.mark.parametrize("category", CATEGORIES)
def test_every_part_shows_in_the_canonical_sketch_and_only_in_its_region(category):
    """The VL model learns parts from these sketches: each must be visible where it is."""
    shapes = shapes_or_skip()
    view = canonical_view(category)
    for attribute in shapes.attributes(category):
        for seed in range(4):
            shape = shapes.generate(category, seed)
            other = shapes.toggle(shape, attribute)
            diff = (render_sketch(shape) < 128) ^ (render_sketch(other) < 128)
            assert diff.sum() >= 50, f"{category} seed {seed}: {attribute} barely shows ({diff.sum()} px)"
            if len(shapes.toggled_attributes(shape, other)) == 1:
                region = _region(view, *shapes.part_region(shape, attribute), 256)
                assert diff[~region].sum() <= 0.05 * diff.sum(), (
                    f"{category} seed {seed}: {attribute} changes the sketch elsewhere"
                )
