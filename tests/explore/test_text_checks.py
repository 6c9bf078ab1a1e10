"""The text mode's default source and its one-line notes on a prompt (core.explore.text_checks)."""

from __future__ import annotations

import pytest

from core.explore.text_checks import default_source, other_category_named, parts_asked, prompt_warnings
from core.shapes import CATEGORIES


@pytest.mark.parametrize("category", CATEGORIES)
def test_the_default_source_is_the_neutral_phrase(category):
    assert default_source(category) in (f"a {category}", f"an {category}")


def test_a_target_naming_another_category_is_noted():
    assert other_category_named("chair", "a sports car") == "car"
    assert other_category_named("table", "a jet with four engines") == "airplane"
    assert other_category_named("chair", "a car seat") is None  # names its own category too
    assert other_category_named("car", "a convertible") is None
    notes = prompt_warnings("chair", "a red sports car", {})
    assert len(notes) == 1 and "a car" in notes[0] and "a chair" in notes[0]


def test_asking_for_a_part_the_shape_has_is_noted_and_a_negation_is_not():
    present = {"armrests": True, "stretchers": False}
    assert parts_asked("chair", "a chair with armrests") == ["armrests"]
    assert parts_asked("chair", "a chair without armrests") == []
    assert parts_asked("chair", "a chair with no armrests") == []
    notes = prompt_warnings("chair", "a chair with armrests", present)
    assert len(notes) == 1 and "already has armrests" in notes[0]
    assert prompt_warnings("chair", "a chair with stretchers between the legs", present) == []
    assert prompt_warnings("chair", "a chair without armrests", present) == []


def test_plain_prompts_get_no_notes():
    assert prompt_warnings("table", "a table with a drawer", {"drawer": False}) == []
    assert prompt_warnings("airplane", "an airplane with swept wings", {}) == []
