"""A scrubbed frame's mesh (app.frames, VTK's flying edges) is the surface marching cubes gives."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from app.frames import frame_mesh
from core.shapes import generate, sdf_grid
from core.shapes.mesh import grid_mesh_with_normals


@pytest.mark.parametrize("category", ["chair", "airplane"])
def test_a_frame_mesh_is_the_marching_cubes_surface_wound_outward(category):
    grid = sdf_grid(generate(category, 3), 65).astype(np.float32)
    exact, frame = grid_mesh_with_normals(grid), frame_mesh(grid)
    assert len(frame.faces) == len(exact.faces)
    assert frame.volume == pytest.approx(exact.volume, rel=1e-3) and frame.volume > 0  # outward
    distance, _ = cKDTree(exact.vertices).query(frame.vertices)
    assert distance.max() < 1e-5  # the same edge-interpolated vertices
    # the normals point outward, as the faces do, as often as marching cubes' (a thin wing's
    # gradient, across both of its sides, points anywhere)
    assert _agreement(frame) >= _agreement(exact) - 0.01 and _agreement(frame) > 0.95


def _agreement(mesh) -> float:
    """The share of faces whose vertex normals point the way the face does."""
    return float(np.mean(np.einsum("ij,ij->i", mesh.face_normals, mesh.vertex_normals[mesh.faces].mean(axis=1)) > 0))


def test_a_grid_without_a_surface_gives_an_empty_mesh_and_a_bad_one_an_error():
    assert len(frame_mesh(np.ones((5, 5, 5), np.float32)).faces) == 0
    with pytest.raises(ValueError):
        frame_mesh(np.ones((5, 5), np.float32))
