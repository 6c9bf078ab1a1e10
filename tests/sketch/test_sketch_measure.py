"""Distances between drawings: the whole drawing's, and the edit's (judged where the edit acts)."""

from __future__ import annotations

import numpy as np
import pytest

from core.shapes import generate, toggle
from core.sketch import render_sketch
from core.sketch.measure import drawing_distance, drawn_and_erased, edit_distance


@pytest.fixture(scope="module")
def armrests():
    shape = generate("chair", 2)
    if shape.has("armrests"):
        shape = toggle(shape, "armrests")
    plain = render_sketch(shape, category="chair")
    with_arms = render_sketch(toggle(shape, "armrests"), category="chair")
    return plain, with_arms


def test_the_drawn_and_erased_is_the_drawn_part(armrests):
    plain, with_arms = armrests
    drawn, erased = drawn_and_erased(plain, with_arms)
    assert drawn.sum() > 50  # the arms' strokes
    assert drawn.sum() < 0.5 * (with_arms < 128).sum()  # not the whole chair
    back_drawn, back_erased = drawn_and_erased(with_arms, plain)  # the edit undone: the arms are what is erased
    assert np.array_equal(back_erased, drawn) and np.array_equal(back_drawn, erased)  # (and what they hid comes back)


def test_a_candidate_showing_the_drawn_part_is_nearer_than_one_without_it(armrests):
    plain, with_arms = armrests
    assert edit_distance(with_arms, with_arms, plain) < 1e-6
    assert edit_distance(plain, with_arms, plain) > 3.0 * max(edit_distance(with_arms, with_arms, plain), 0.5)


def test_an_erased_part_still_drawn_counts_against_a_candidate(armrests):
    plain, with_arms = armrests
    assert edit_distance(with_arms, plain, with_arms) > edit_distance(plain, plain, with_arms) + 1.0


def test_the_part_weighs_more_than_in_the_whole_drawing(armrests):
    """The drawn part is a small share of the ink: the whole drawing's distance barely sees it."""
    plain, with_arms = armrests
    whole = drawing_distance(plain, with_arms)
    assert edit_distance(plain, with_arms, plain) > 2.0 * whole


def test_without_a_visible_edit_it_is_the_whole_drawings_distance(armrests):
    plain, with_arms = armrests
    assert edit_distance(with_arms, plain, plain) == pytest.approx(drawing_distance(with_arms, plain))
    blank = np.full_like(plain, 255)
    assert edit_distance(blank, with_arms, plain) == float("inf")
