"""A start shown before its fit (Explorer.start(fit_later=True), then finish_start)."""

from __future__ import annotations

import numpy as np
import pytest

from core.explore import BUNDLES_DIR, load_explorer

pytestmark = pytest.mark.skipif(not (BUNDLES_DIR / "chair" / "manifest.json").exists(), reason="no shipped bundles")


@pytest.fixture(scope="module")
def chair():
    return load_explorer("chair")


def test_a_start_fitted_later_is_the_start_fitted_at_once(chair):
    shape = chair.demo_shapes(3)[2]
    now = chair.start(shape)
    later = chair.start(shape, fit_later=True)
    assert not later.input_field.fitted and "start_iou" not in later.fit
    # before the fit, the result at α = 0 is already the input's own grid
    np.testing.assert_array_equal(later.reconstruction.vertices, now.reconstruction.vertices)
    done = chair.finish_start(later)
    assert done.input_field is later.input_field and done.input_field.fitted
    assert done.fit == now.fit and done.confidence == now.confidence
    assert chair.finish_start(done) is done  # nothing left to do
    assert done.input_field.key == now.input_field.key  # the same fitted volume, bit for bit


def test_edits_asked_before_the_fit_are_those_of_the_fitted_start(chair):
    shape = chair.demo_shapes(3)[2]
    now = chair.start(shape)
    later = chair.start(shape, fit_later=True)
    alpha = chair.default_alpha("attribute")
    has = next(a for a in chair.attributes if shape.attributes[a])
    lacks = next(a for a in chair.attributes if not shape.attributes[a])
    for attribute, sign in ((lacks, 1.0), (has, -1.0)):  # an addition, then a removal (it reads the fit)
        direction = chair.attribute_direction({attribute: sign})
        np.testing.assert_array_equal(chair.grid_at(later, direction, alpha), chair.grid_at(now, direction, alpha))
    assert later.input_field.fitted  # run on first need
