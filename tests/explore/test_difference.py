"""The difference colours' geometry: what a result gained and what of its input it lost."""

from __future__ import annotations

import numpy as np
import trimesh

from core.explore.difference import DIFFERENCE_TOLERANCE, difference, far_from, surface_points
from core.shapes import generate, sdf_grid, toggle
from core.shapes.mesh import grid_to_mesh


def _seat_and_bar() -> tuple[trimesh.Trimesh, trimesh.Trimesh]:
    seat = trimesh.creation.box(extents=(0.6, 0.1, 0.6))
    bar = trimesh.creation.box(extents=(0.1, 0.4, 0.1))
    bar.apply_translation((0.0, 0.25, 0.0))
    return seat, trimesh.util.concatenate([seat, bar])


def test_a_part_added_is_marked_on_the_result_only():
    seat, with_bar = _seat_and_bar()
    d = difference(seat, with_bar)
    tops = np.asarray(with_bar.vertices)[:, 1] > 0.3  # the bar's far end
    assert d.added[tops].all() and not d.added[~tops].any()
    assert not d.removed.any()


def test_a_part_removed_is_marked_on_the_input_only():
    seat, with_bar = _seat_and_bar()
    d = difference(with_bar, seat)
    assert d.removed[np.asarray(with_bar.vertices)[:, 1] > 0.3].all() and not d.added.any()


def test_the_same_surface_with_other_vertices_has_no_difference():
    mesh = grid_to_mesh(sdf_grid(generate("chair", 3), 65))
    finer = mesh.subdivide()  # the same surface, four times the triangles
    shifted = mesh.copy()
    shifted.apply_translation((DIFFERENCE_TOLERANCE / 3, 0.0, 0.0))  # well within the tolerance
    for other in (finer, shifted):
        d = difference(mesh, other)
        assert d.added_fraction < 0.01 and d.removed_fraction < 0.01


def test_a_toggled_attribute_changes_only_near_its_part():
    shape = generate("chair", 5)
    other = toggle(shape, "armrests")
    a, b = grid_to_mesh(sdf_grid(shape, 65)), grid_to_mesh(sdf_grid(other, 65))
    d = difference(a, b) if not shape.has("armrests") else difference(b, a)
    assert 0.02 < d.added_fraction < 0.4


def test_far_from_is_exact_at_the_tolerance_and_sampling_is_seeded():
    surface = np.zeros((1, 3))
    points = np.array([[DIFFERENCE_TOLERANCE * 0.99, 0, 0], [DIFFERENCE_TOLERANCE * 1.01, 0, 0]])
    assert far_from(points, surface).tolist() == [False, True]
    mesh = trimesh.creation.icosphere(2)
    assert np.array_equal(surface_points(mesh, 500), surface_points(mesh, 500))
    assert far_from(points, np.zeros((0, 3))).all() and far_from(np.zeros((0, 3)), surface).shape == (0,)
