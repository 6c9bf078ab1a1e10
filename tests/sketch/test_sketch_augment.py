"""The hand-drawn augmentation: deterministic by seed, visibly different, same line width."""

from __future__ import annotations

import numpy as np
import pytest
from sketch_standins import box_chair, box_table

from core.sketch import hand_drawn, ink_fraction, render_sketch, stroke_width
from core.sketch.augment import SEED_SALT


@pytest.fixture(scope="module")
def sketches():
    return [render_sketch(box_chair(), category="chair"), render_sketch(box_table(), category="table")]


def test_deterministic_by_seed(sketches):
    a = hand_drawn(sketches[0], 7)
    assert a.tobytes() == hand_drawn(sketches[0], 7).tobytes()
    assert a.tobytes() == hand_drawn(sketches[0], np.random.default_rng([7, SEED_SALT])).tobytes()
    assert a.tobytes() != hand_drawn(sketches[0], 8).tobytes()


def test_changes_the_image_but_keeps_the_drawing(sketches):
    for sketch in sketches:
        out = hand_drawn(sketch, 1)
        assert out.shape == sketch.shape and out.dtype == np.uint8
        assert set(np.unique(out)) <= {0, 255}
        changed = np.mean((out < 128) != (sketch < 128))
        assert changed > 0.005
        assert 0.5 < ink_fraction(out) / ink_fraction(sketch) < 1.5


def test_keeps_the_style_width_on_average(sketches):
    widths = [stroke_width(hand_drawn(s, seed)) for s in sketches for seed in range(4)]
    assert 1.5 <= float(np.mean(widths)) <= 2.5


def test_strength(sketches):
    s = sketches[0]
    assert hand_drawn(s, 3, strength=0).tobytes() == s.tobytes()
    mild = np.mean((hand_drawn(s, 3, strength=0.3) < 128) != (s < 128))
    wild = np.mean((hand_drawn(s, 3, strength=2.0) < 128) != (s < 128))
    assert wild > mild
    with pytest.raises(ValueError):
        hand_drawn(s, 3, strength=-1)


def test_bad_inputs(sketches):
    with pytest.raises(TypeError):
        hand_drawn(sketches[0], "seed")
    with pytest.raises(ValueError):
        hand_drawn(np.zeros((4, 4, 3), np.uint8), 0)
    blank = np.full((64, 64), 255, np.uint8)
    assert hand_drawn(blank, 0).tobytes() == blank.tobytes()
