"""The held-out pens and phrasings (core.bench.heldout): well formed, and kept out of training."""

from __future__ import annotations

import numpy as np
import pytest

from core.bench.heldout import PEN_EDITS, PENS, drawn_strokes, heldout_shapes, load_phrasings, redraw, summarise
from core.shapes import CATEGORIES, STYLED_WORLD, attributes, captions, generate, toggle
from core.sketch import render_sketch
from core.sketch.measure import ink_mask
from core.vl.prompts import attribute_prompt_pair, training_prompt_pairs


def test_sixty_phrasings_name_real_attributes_and_real_edits():
    phrasings = load_phrasings()
    assert set(phrasings) == set(CATEGORIES) and sum(map(len, phrasings.values())) == 60
    for category, rows in phrasings.items():
        names = set(attributes(category))
        for attribute, add, source, target in rows:
            assert attribute in names and isinstance(add, bool) and source and target and source != target
        assert len({(s, t) for _, _, s, t in rows}) == len(rows)  # no pair twice


def test_no_phrasing_is_a_training_prompt_or_caption():
    for category, rows in load_phrasings().items():
        seen: set[str] = set()
        for attribute in attributes(category):
            pos, neg = training_prompt_pairs(category, attribute)
            seen |= set(pos) | set(neg) | set(attribute_prompt_pair(category, attribute))
        for seed in range(60):
            for world in ("1.1.0", STYLED_WORLD):
                seen |= set(captions(generate(category, seed, world=world), 8))
        held = {t for _, _, _, t in rows}
        assert not held & seen, held & seen


@pytest.fixture(scope="module")
def chair_edit():
    shape = next(s for s in heldout_shapes("chair", 20) if not s.has("armrests"))
    return render_sketch(shape, category="chair"), render_sketch(toggle(shape, "armrests"), category="chair")


def test_each_pen_draws_only_the_edits_new_strokes(chair_edit):
    original, target = chair_edit
    new = drawn_strokes(original, target)
    assert new.sum() > 40
    near_new = np.zeros_like(new)
    ys, xs = np.nonzero(new)
    for dy in range(-5, 6):
        for dx in range(-5, 6):
            near_new[np.clip(ys + dy, 0, 255), np.clip(xs + dx, 0, 255)] = True
    inks = {}
    for name, pen in PENS.items():
        edited = redraw(original, target, pen, seed=3)
        added = ink_mask(edited) & ~ink_mask(original)
        assert added.any() and not (added & ~near_new).any(), name  # ink only where the edit draws
        assert np.array_equal(edited, redraw(original, target, pen, seed=3))  # deterministic by seed
        inks[name] = int(added.sum())
    assert inks["fine"] < inks["sketchy"] < inks["marker"]
    broken = redraw(original, target, PENS["broken"], seed=3)
    solid = redraw(original, target, type(PENS["broken"])(width=3), seed=3)
    missing = 1 - (ink_mask(broken) & ~ink_mask(original)).sum() / (ink_mask(solid) & ~ink_mask(original)).sum()
    assert 0.1 < missing < 0.45


def test_every_pen_edit_is_an_attribute_of_its_category():
    assert all(set(edits) <= set(attributes(c)) and len(edits) == 4 for c, edits in PEN_EDITS.items())


def test_the_summary_gives_the_bars_ratios():
    ph = [{"phrasing": {"success": s}, "template": {"success": t}} for s, t in ((True, True), (False, True), (True, False))]
    pens = [
        {"clean": {"success": True}, **{n: {"success": n != "fine"} for n in PENS}},
        {"clean": {"success": True}, **{n: {"success": True} for n in PENS}},
    ]
    out = summarise(ph, pens)
    assert out["phrasings"]["phrasing_success"] == pytest.approx(2 / 3) and out["phrasings"]["ratio"] == pytest.approx(1.0)
    assert out["pens"]["by_pen"]["fine"]["ratio"] == pytest.approx(0.5) and out["pens"]["by_pen"]["marker"]["ratio"] == 1.0
