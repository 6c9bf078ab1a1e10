"""The styled world: every style of every category builds, fits the cube, and toggles every attribute.

Each category declares its categorical styles (``generator(c).styles``); these tests visit
every option of every style on a few records and hold it to the 1.1 world's contracts.
"""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import ShapeError
from core.shapes import (
    CATEGORIES,
    DEFAULT_TRUNCATION,
    STYLED_WORLD,
    attributes,
    changed_primitives,
    generate,
    generator,
    grid_points,
    part_region,
    sdf_grid,
    toggle,
    toggled_attributes,
    with_style,
)

SEEDS = range(2)
RES = 40


def _style_cases():
    for category in CATEGORIES:
        for name, options in generator(category).styles.items():
            for option in options:
                yield category, name, option


def _bounds(shape):
    lo = np.min([p.aabb()[0] for p in shape.primitives], axis=0)
    hi = np.max([p.aabb()[1] for p in shape.primitives], axis=0)
    return lo, hi


@pytest.mark.parametrize("category,name,option", list(_style_cases()))
def test_every_style_fits_the_cube_and_toggles_every_attribute(category, name, option):
    gen = generator(category)
    step = 1.0 / (RES - 1)
    pts = grid_points(RES)
    for seed in SEEDS:
        shape = with_style(generate(category, seed, world=STYLED_WORLD), **{name: option})
        lo, hi = _bounds(shape)
        assert np.all(lo >= -0.5) and np.all(hi <= 0.5), (seed, lo, hi)
        base = sdf_grid(shape, RES)
        assert (base < 0).mean() > 0.002, "the shape is there"
        for attribute in attributes(category):
            other = toggle(shape, attribute)
            flipped = toggled_attributes(shape, other)
            allowed = frozenset().union(*(gen.parts[a] for a in flipped))
            changed = changed_primitives(shape, other)
            assert changed, f"{name}={option}: toggling {attribute} changed nothing"
            assert {p.part for p in changed} <= allowed, f"{name}={option}: {attribute} changed other parts"
            lo, hi = _bounds(other)
            assert np.all(lo >= -0.5) and np.all(hi <= 0.5), (seed, attribute, lo, hi)
            grown = part_region(shape, attribute, margin=DEFAULT_TRUNCATION + 1.5 * step)
            inside = np.all((pts >= grown[0]) & (pts <= grown[1]), axis=-1)
            after = sdf_grid(other, RES)
            assert np.array_equal(base[~inside], after[~inside]), f"{name}={option}: {attribute} changed the SDF elsewhere"


@pytest.mark.parametrize("category", CATEGORIES)
def test_the_styled_world_draws_every_style(category):
    seen: dict[str, set] = {name: set() for name in generator(category).styles}
    for seed in range(200):
        params = generate(category, seed, world=STYLED_WORLD).params
        for name in seen:
            seen[name].add(params[name])
    assert seen == {name: set(options) for name, options in generator(category).styles.items()}


def test_an_unknown_style_is_refused_with_one_line():
    with pytest.raises(ShapeError, match="unknown chair style"):
        with_style(generate("chair", 0, world=STYLED_WORLD), leg_profile="wobbly")
