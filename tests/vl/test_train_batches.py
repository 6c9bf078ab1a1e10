"""The sketch tower's training batches: a toggled pair's member with the part drawn over the other's sketch."""

from __future__ import annotations

import dataclasses

import numpy as np

from core.vl.train import Pool, VLTrainConfig, batch_at, drawn_over


def _pool(pairs: int = 6, size: int = 16) -> Pool:
    """``pairs`` anchors (rows 0..pairs-1) and their partners (the rest), each a distinct stroke;
    even partners gained attribute 0, odd ones lost it."""
    n = 2 * pairs
    clean = np.full((n, size, size), 255, np.uint8)
    for i in range(n):
        clean[i, i % size, :] = 0  # row i's own line
    attrs = np.zeros((n, 2), np.float32)
    for k in range(pairs):
        with_part = pairs + k if k % 2 == 0 else k
        attrs[with_part, 0] = 1.0
    return Pool(
        clean=clean,
        hand=255 - (255 - clean) // 2,  # grey ink: tells the hand variant apart
        category=np.zeros(n, np.int64),
        attrs=attrs,
        attr_mask=np.ones((n, 2), bool),
        partner=np.concatenate([np.arange(pairs) + pairs, -np.ones(pairs, np.int64)]),
        toggled=np.concatenate([-np.ones(pairs, np.int64), np.zeros(pairs, np.int64)]),
        caption_ids=np.zeros((n, 1), np.int64),
        anchors=np.arange(pairs),
    )


def test_the_member_with_the_part_is_drawn_over_the_other_ones_clean_sketch():
    pool = _pool()
    idx = np.concatenate([pool.anchors, pool.partner[pool.anchors]])
    imgs = pool.hand[idx]
    chosen = np.array([True, True, False, True, False, False])
    out = drawn_over(pool, idx, imgs, chosen)
    half = len(chosen)
    for k in range(half):
        with_row, without_row = (half + k, k) if k % 2 == 0 else (k, half + k)
        if chosen[k]:
            assert (out[with_row] == np.minimum(pool.clean[idx[without_row]], imgs[with_row])).all()
            assert (out[with_row] == 0).sum() > 0 and (out[with_row] < 255).sum() > (imgs[with_row] < 255).sum()
            assert (out[without_row] == imgs[without_row]).all()  # the sketch without the part is as drawn
        else:
            assert (out[[k, half + k]] == imgs[[k, half + k]]).all()
    assert (imgs == pool.hand[idx]).all()  # the batch given is not changed in place


def test_without_drawing_over_the_batches_are_as_before_and_with_it_deterministic():
    pool = _pool()
    base = VLTrainConfig(batch_pairs=4)
    over = dataclasses.replace(base, over_prob=1.0)
    for step in range(3):
        idx0, ink0, cap0 = batch_at(base, pool, step)
        idx1, ink1, cap1 = batch_at(over, pool, step)
        assert (idx0 == idx1).all() and (cap0 == cap1).all()  # the same draws: the drawing over comes last
        assert (ink1 >= ink0).all() and (ink1 > ink0).any()  # ink only added, on the members with the part
        again = batch_at(over, pool, step)[1]
        assert bool((again == ink1).all())
