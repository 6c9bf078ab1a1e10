"""Camera conventions: y up, front +z, azimuth towards +x, cube-fitted framing; views by seed."""

from __future__ import annotations

import numpy as np
import pytest

from core.sketch import CANONICAL_VIEWS, View, augmentation_views, canonical_view


def test_basis_is_right_handed_and_orthonormal():
    for view in [View(), View(123.0, -30.0, 7.0), *CANONICAL_VIEWS.values()]:
        b = view.basis()
        assert np.allclose(b @ b.T, np.eye(3))
        assert np.allclose(np.cross(b[0], b[1]), b[2])


def test_front_view_conventions():
    view = View(azimuth_deg=0, elevation_deg=0)
    x, y, depth = view.project(np.array([[0.3, 0, 0], [0, 0.3, 0], [0, 0, 0.3], [0, 0, 0]]), 256)
    assert x[0] > 128 and abs(y[0] - 128) < 1e-9  # +x is to the right
    assert y[1] < 128  # +y is up (rows grow downwards)
    assert depth[2] < depth[3]  # +z (the front) is nearer the camera
    assert (x[3], y[3]) == (128.0, 128.0)


def test_azimuth_turns_towards_plus_x_and_elevation_looks_down():
    side = View(azimuth_deg=90, elevation_deg=0)
    _, _, depth = side.project(np.array([[0.3, 0, 0], [-0.3, 0, 0]]), 256)
    assert depth[0] < depth[1]  # the camera is on +x
    high = View(azimuth_deg=0, elevation_deg=30)
    _, _, depth = high.project(np.array([[0, 0.3, 0], [0, -0.3, 0]]), 256)
    assert depth[0] < depth[1]  # looking down: the top is nearer


def test_unit_cube_fills_the_frame_less_the_margin():
    view = View(azimuth_deg=35, elevation_deg=20)
    corners = np.array([[i, j, k] for i in (-0.5, 0.5) for j in (-0.5, 0.5) for k in (-0.5, 0.5)])
    x, y, _ = view.project(corners, 200)
    extent = max(np.abs(x - 100).max(), np.abs(y - 100).max())
    assert extent == pytest.approx(100 * (1 - view.margin))


def test_canonical_views_are_three_quarter_views_from_above():
    assert set(CANONICAL_VIEWS) == {"chair", "table", "airplane", "car"}
    for view in CANONICAL_VIEWS.values():
        assert 30 <= view.azimuth_deg <= 60
        assert 15 <= view.elevation_deg <= 30
    assert canonical_view(None) == View()
    with pytest.raises(ValueError, match="sofa"):
        canonical_view("sofa")
    with pytest.raises(TypeError):
        canonical_view(3)


def test_augmentation_views_are_deterministic_and_start_canonical():
    a = augmentation_views("chair", 8, seed=3)
    b = augmentation_views("chair", 8, seed=3)
    c = augmentation_views("chair", 8, seed=4)
    assert a == b and a != c
    assert a[0] == canonical_view("chair")
    assert len({v.azimuth_deg for v in a}) == 8
    for v in a:
        assert abs(v.azimuth_deg - 35) <= 15 and 5 <= v.elevation_deg <= 40
    assert augmentation_views("car", 0, seed=1) == []


def test_view_validation():
    with pytest.raises(ValueError):
        View(elevation_deg=90)
    with pytest.raises(ValueError):
        View(zoom=0)
    with pytest.raises(ValueError):
        View(azimuth_deg=float("nan"))


def test_project_box_covers_its_corners():
    view = canonical_view("chair")
    x0, y0, x1, y1 = view.project_box([-0.1, -0.1, -0.1], [0.1, 0.2, 0.1], 256)
    assert x0 < 128 < x1 and y0 < 128 < y1
