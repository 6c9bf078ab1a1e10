"""render_sketches: both cores, input order, the same pixels as one by one, warnings kept."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from sketch_standins import STANDINS, sphere_sdf

from core.sketch import EmptySketchWarning, augmentation_views, render, render_sketch, render_sketches


def test_batch_matches_one_by_one_in_order(monkeypatch):
    monkeypatch.setattr(render, "POOL_MIN_JOBS", 0)  # use the process pool even for a small batch
    objs = [STANDINS[c]() for c in ("chair", "table", "airplane", "car")] * 2 + [sphere_sdf(32)]
    cats = ["chair", "table", "airplane", "car"] * 2 + [None]
    views = [augmentation_views(c, 3, seed=i)[-1] for i, c in enumerate(cats)]
    with pytest.warns(EmptySketchWarning, match="sketch 9"):
        batch = render_sketches([*objs, trimesh.Trimesh()], [*views, None], workers=2)
    assert batch.shape == (10, 256, 256) and batch.dtype == np.uint8
    for i, (obj, view) in enumerate(zip(objs, views, strict=True)):
        assert batch[i].tobytes() == render_sketch(obj, view).tobytes(), f"sketch {i} differs"
    assert (batch[9] == 255).all()


def test_serial_path_and_view_count_check():
    objs = [STANDINS["chair"](), STANDINS["table"](), trimesh.Trimesh()]
    with pytest.warns(EmptySketchWarning, match="sketch 2"):
        out = render_sketches(objs, workers=2, category=None)  # small batch: no pool
    assert out[0].tobytes() == render_sketch(objs[0]).tobytes()
    with pytest.raises(ValueError, match="views"):
        render_sketches(objs, [None])
