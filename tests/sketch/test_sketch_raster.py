"""The rasteriser: exact coverage, no cracks, true depth, culling safe, crease-aware normals."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy import ndimage

from core.sketch import View, corner_normals, rasterize
from core.sketch.raster import flat_normals, is_closed_oriented


def test_box_front_face_covers_its_exact_area():
    box = trimesh.creation.box(extents=(0.5, 0.4, 0.3))
    view = View(azimuth_deg=0, elevation_deg=0, margin=0.0)
    r = rasterize(box.vertices, box.faces, view, 200)
    ppu = view.pixels_per_unit(200)
    assert r.mask.sum() == pytest.approx(0.5 * ppu * 0.4 * ppu, rel=0.02)
    centre = r.normal[100, 100]
    assert np.allclose(centre, (0, 0, 1), atol=1e-6)  # camera coordinates, facing the viewer
    assert r.depth[100, 100] == pytest.approx(-0.15, abs=1e-5)


def test_no_cracks_between_triangles():
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=0.4)
    r = rasterize(sphere.vertices, sphere.faces, View(17, 23), 300)
    assert (ndimage.binary_fill_holes(r.mask) & ~r.mask).sum() == 0


def test_depth_matches_ray_casting():
    torus = trimesh.creation.torus(0.3, 0.1, major_sections=48, minor_sections=24)
    view = View(30, 25)
    r = rasterize(torus.vertices, torus.faces, view, 96)
    basis, scale = view.basis(), view.pixels_per_unit(96)
    ys, xs = np.nonzero(r.mask)
    pick = np.random.default_rng(0).choice(len(xs), 40, replace=False)
    origins = [
        ((x + 0.5 - 48) / scale) * basis[0] - ((y + 0.5 - 48) / scale) * basis[1] + 2 * basis[2]
        for y, x in zip(ys[pick], xs[pick], strict=True)
    ]
    locs, rays, _ = torus.ray.intersects_location(np.array(origins), np.tile(-basis[2], (len(origins), 1)))
    for i, (y, x) in enumerate(zip(ys[pick], xs[pick], strict=True)):
        hit = locs[rays == i]
        assert len(hit), "rasterised pixel with no ray hit"
        assert np.min(-(hit @ basis[2])) == pytest.approx(float(r.depth[y, x]), abs=2e-3)


def test_culling_back_faces_of_closed_meshes_changes_nothing():
    for mesh in (trimesh.creation.box(), trimesh.creation.cylinder(0.2, 0.6), trimesh.creation.torus(0.3, 0.1)):
        assert is_closed_oriented(mesh.faces, len(mesh.vertices))
        a = rasterize(mesh.vertices, mesh.faces, View(40, 30), 128)
        b = rasterize(mesh.vertices, mesh.faces, View(40, 30), 128, cull_back=True)
        assert (a.face == b.face).all()
    open_mesh = trimesh.Trimesh(np.eye(3), [[0, 1, 2]])
    assert not is_closed_oriented(open_mesh.faces, 3)


def test_winding_does_not_matter_without_culling():
    box = trimesh.creation.box()
    flipped = box.faces[:, ::-1]
    a = rasterize(box.vertices, box.faces, View(), 64)
    b = rasterize(box.vertices, flipped, View(), 64)
    assert (a.mask == b.mask).all() and np.allclose(a.normal, b.normal)


def test_crease_aware_normals():
    box = trimesh.creation.box()
    n = corner_normals(box.vertices, box.faces, 30.0)
    face_n = box.face_normals
    assert np.allclose(n, face_n[:, None, :], atol=1e-9)  # a box stays flat
    cyl = trimesh.creation.cylinder(radius=0.2, height=0.6, sections=24)
    n = corner_normals(cyl.vertices, cyl.faces, 30.0)
    side = np.abs(cyl.face_normals[:, 2]) < 0.5
    assert np.abs(n[side][:, :, 2]).max() < 1e-6  # side corners stay horizontal (not bent by the caps)
    per_corner_spread = np.linalg.norm(n[side] - cyl.face_normals[side][:, None], axis=2).max()
    assert per_corner_spread > 0.05  # ...and are smoothed across facets
    cap = ~side
    assert np.allclose(np.abs(n[cap][:, :, 2]), 1.0)  # caps flat


def test_flat_normals_and_bad_faces_are_skipped():
    verts = np.array([[0, 0, 0], [0.3, 0, 0], [0, 0.3, 0], [np.nan, 0, 0]], float)
    faces = np.array([[0, 1, 2], [0, 1, 3], [0, 0, 1]])
    r = rasterize(verts, faces, View(0, 0), 64, flat_normals(verts, faces))
    assert set(np.unique(r.face)) == {-1, 0}
    assert rasterize(np.zeros((0, 3)), np.zeros((0, 3), int), View(), 32).mask.sum() == 0
