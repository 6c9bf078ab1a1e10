"""render_sketch: deterministic, strokes where the shape is, one line width, safe on bad input."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh
from sketch_standins import STANDINS, box_chair, sphere_sdf

from core.sketch import (
    EmptySketchWarning,
    SketchStyle,
    SketchWarning,
    View,
    canonical_view,
    ink_fraction,
    render_shaded,
    render_sketch,
    stroke_width,
)

REPO = Path(__file__).resolve().parents[2]


def test_same_input_gives_byte_identical_sketches():
    a = render_sketch(box_chair(), category="chair")
    b = render_sketch(box_chair(), category="chair")
    assert a.dtype == np.uint8 and a.shape == (256, 256)
    assert a.tobytes() == b.tobytes()


def test_identical_in_another_process():
    code = (
        "import hashlib, sys; sys.path.insert(0, 'tests/sketch');"
        "from sketch_standins import box_chair; from core.sketch import render_sketch;"
        "print(hashlib.sha256(render_sketch(box_chair(), category='chair').tobytes()).hexdigest())"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-800:]
    here = hashlib.sha256(render_sketch(box_chair(), category="chair").tobytes()).hexdigest()
    assert out.stdout.strip() == here


def test_output_is_binary_ink_on_paper():
    img = render_sketch(box_chair(), category="chair")
    assert set(np.unique(img)) == {0, 255}
    assert img[0].min() == 255 and img[:, 0].min() == 255  # paper around the object


@pytest.mark.parametrize("category", sorted(STANDINS))
def test_every_category_view_draws_strokes(category):
    img = render_sketch(STANDINS[category](), category=category)
    assert 0.01 <= ink_fraction(img) <= 0.25
    assert 1.5 <= stroke_width(img) <= 2.5


def test_line_width_follows_the_style():
    thin = render_sketch(box_chair(), category="chair", style=SketchStyle(line_width_px=2.0))
    thick = render_sketch(box_chair(), category="chair", style=SketchStyle(line_width_px=3.0))
    assert 1.5 <= stroke_width(thin) <= 2.5
    assert stroke_width(thick) > stroke_width(thin) + 0.5


def test_line_width_scales_with_image_size():
    big = render_sketch(box_chair(), category="chair", size=512)
    assert big.shape == (512, 512)
    assert 3.0 <= stroke_width(big) <= 5.0


def test_silhouette_follows_the_object():
    # A box's outline lies on the boundary of its filled shaded picture.
    box = trimesh.creation.box(extents=(0.6, 0.5, 0.4))
    sketch = render_sketch(box) < 128
    shaded = render_shaded(box)
    filled = np.abs(shaded.astype(int) - shaded[0, 0].astype(int)).sum(axis=2) > 0
    ys, xs = np.nonzero(sketch)
    fy, fx = np.nonzero(filled)
    assert abs(ys.min() - fy.min()) <= 2 and abs(ys.max() - fy.max()) <= 2
    assert abs(xs.min() - fx.min()) <= 2 and abs(xs.max() - fx.max()) <= 2


def test_mesh_loaded_from_a_file(tmp_path):
    path = tmp_path / "chair.obj"
    box_chair().export(path)
    loaded = trimesh.load(path)
    img = render_sketch(loaded, category="chair")
    direct = render_sketch(box_chair(), category="chair")
    assert 0.01 <= ink_fraction(img) <= 0.25
    assert np.mean(img != direct) < 0.01  # same drawing up to vertex rounding in the file


def test_scene_and_vertex_face_pair_are_accepted():
    chair = box_chair()
    scene = trimesh.Scene([chair])
    a = render_sketch(scene, category="chair")
    b = render_sketch((chair.vertices, chair.faces), category="chair")
    c = render_sketch(chair, category="chair")
    assert a.tobytes() == c.tobytes()
    assert np.mean(b != c) < 0.005  # a bare pair is not trusted to be closed: no culling


def test_sdf_grid_draws_like_its_mesh():
    grid = sphere_sdf(48, 0.35)
    from_grid = render_sketch(grid)
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.35)
    from_mesh = render_sketch(sphere)
    assert 0.005 <= ink_fraction(from_grid) <= 0.1
    # Same circle: the outline pixels agree to within a pixel or two.
    ys, xs = np.nonzero(from_grid < 128)
    ym, xm = np.nonzero(from_mesh < 128)
    assert abs(xs.min() - xm.min()) <= 2 and abs(ys.max() - ym.max()) <= 2


def test_centimetre_mesh_is_fitted_into_the_unit_cube():
    chair = box_chair()
    big = chair.copy()
    big.apply_scale(100.0)
    img = render_sketch(big, category="chair")
    assert 0.01 <= ink_fraction(img) <= 0.25
    kept = render_sketch(big, category="chair", normalize=False)  # honest: mostly off-image
    assert ink_fraction(kept) < ink_fraction(img) or ink_fraction(kept) > 0.25


def test_default_view_is_the_categorys():
    chair = box_chair()
    assert render_sketch(chair, category="chair").tobytes() == render_sketch(chair, canonical_view("chair")).tobytes()


def test_empty_mesh_gives_blank_and_warning():
    with pytest.warns(EmptySketchWarning, match="no faces"):
        img = render_sketch(trimesh.Trimesh())
    assert img.shape == (256, 256) and (img == 255).all()


def test_all_outside_sdf_gives_blank_and_warning():
    with pytest.warns(EmptySketchWarning, match="no inside"):
        img = render_sketch(np.ones((16, 16, 16), np.float32))
    assert (img == 255).all()


def test_nan_vertices():
    chair = box_chair()
    bad = chair.vertices.copy()
    bad[:] = np.nan
    with pytest.warns(EmptySketchWarning, match="non-finite"):
        img = render_sketch((bad, chair.faces))
    assert (img == 255).all()
    some = chair.vertices.copy()
    some[0] = np.nan
    with pytest.warns(SketchWarning, match="dropped"):
        img = render_sketch((some, chair.faces), category="chair")
    assert ink_fraction(img) > 0.01


def test_out_of_view_gives_blank_and_warning():
    box = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    box.apply_translation((0.45, 0.0, 0.0))
    with pytest.warns(EmptySketchWarning, match="out of view"):
        img = render_sketch(box, View(azimuth_deg=0, elevation_deg=0, zoom=8.0), normalize=False)
    assert (img == 255).all()


def test_nan_in_sdf_grid_is_outside():
    grid = sphere_sdf(24)
    grid[0, 0, 0] = np.nan
    with pytest.warns(SketchWarning, match="non-finite"):
        img = render_sketch(grid)
    assert ink_fraction(img) > 0.005


@pytest.mark.parametrize("bad", ["chair.obj", 3.0, [1, 2, 3], np.zeros((4, 4))])
def test_wrong_types_raise_type_error(bad):
    with pytest.raises(TypeError, match="render_sketch takes"):
        render_sketch(bad)


def test_wrong_argument_types():
    with pytest.raises(TypeError, match="view"):
        render_sketch(box_chair(), view="front")
    with pytest.raises(TypeError, match="style"):
        render_sketch(box_chair(), style={"line_width_px": 2})
    with pytest.raises(TypeError, match="size"):
        render_sketch(box_chair(), size=256.0)
    with pytest.raises(TypeError, match="floating-point"):
        render_sketch(np.zeros((8, 8, 3), np.uint8))
    with pytest.raises(ValueError, match="canonical view"):
        render_sketch(box_chair(), category="sofa")


def test_shaded_picture():
    img = render_shaded(box_chair(), category="chair", size=128)
    assert img.shape == (128, 128, 3) and img.dtype == np.uint8
    assert tuple(img[0, 0]) == (246, 246, 243)
    assert (np.abs(img.astype(int) - img[0, 0].astype(int)).sum(axis=2) > 30).mean() > 0.05
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert render_shaded(box_chair(), category="chair", size=128).tobytes() == img.tobytes()


def test_allocator_tuning_can_be_turned_off():
    code = "from core.sketch.memory import keep_freed_memory; print(keep_freed_memory())"
    env = dict(os.environ, CLIPXPLORE_KEEP_MALLOC="1")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, env=env, timeout=60)
    assert out.stdout.strip() == "False", out.stderr[-500:]
