"""The categories a shape's layout allows (core.shapes.layout)."""

from __future__ import annotations

import numpy as np
import pytest

from core.shapes import CATEGORIES, generate, sdf_grid
from core.shapes.layout import RESOLUTION, Layout, allowed_categories, layout, stool_like


@pytest.mark.parametrize("category", CATEGORIES)
def test_every_procedural_shape_is_allowed_its_own_category(category):
    for seed in range(8000, 8012):
        shape = layout(sdf_grid(generate(category, seed), RESOLUTION))
        assert shape is not None and category in allowed_categories(shape), (category, seed, shape)


def test_a_thin_top_is_still_a_level_at_the_guess_resolution():
    # a slab thinner than the node spacing has no node inside it; it still counts
    g = np.full((RESOLUTION,) * 3, 1.0, np.float32)
    y = np.linspace(-0.5, 0.5, RESOLUTION)
    top = 0.35
    g[8:40, :, 8:40] = np.abs(y - top)[None, :, None] - 0.004  # 0.8 % thick, under a spacing of 2.1 %
    g[8:11, : int(np.searchsorted(y, top)), 8:11] = -0.01  # one leg
    shape = layout(g)
    assert shape is not None and shape.top == 1.0
    assert allowed_categories(shape) == ("table",)


def test_the_rules_read_as_the_categories_are_built():
    table = Layout(height=0.7, width=0.6, top=1.0, footprint=1.0)
    stool = Layout(height=1.3, width=1.0, top=1.0, footprint=0.5)
    chair = Layout(height=1.8, width=0.9, top=0.1, footprint=0.9)
    car = Layout(height=0.35, width=0.45, top=0.4, footprint=0.95)
    airplane = Layout(height=0.25, width=0.8, top=0.1, footprint=0.3)
    assert allowed_categories(table) == ("table",) and not stool_like(table)
    assert stool_like(stool) and allowed_categories(stool) == ("chair",)
    assert allowed_categories(chair) == ("chair",)
    assert allowed_categories(car) == ("car",)
    assert allowed_categories(airplane) == ("airplane", "car")


def test_an_empty_grid_has_no_layout():
    assert layout(np.ones((16, 16, 16), np.float32)) is None
