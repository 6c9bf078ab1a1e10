"""Meshes: marching cubes, export/import round trips, mesh -> SDF, and bad files."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from core.errors import MeshLoadError
from core.shapes import generate, sdf_grid
from core.shapes.mesh import (
    export_mesh,
    grid_to_mesh,
    load_mesh,
    normalise_mesh,
    shape_mesh,
)
from core.shapes.mesh_sdf import MeshSDFConfig, mesh_to_sdf_grid


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float(((a < 0) & (b < 0)).sum() / max(((a < 0) | (b < 0)).sum(), 1))


@pytest.fixture(scope="module")
def chair_mesh() -> trimesh.Trimesh:
    return shape_mesh(generate("chair", 4), 96)


def test_marching_cubes_mesh_is_closed_and_outward(chair_mesh):
    assert chair_mesh.is_watertight
    assert chair_mesh.volume > 0
    assert np.all(chair_mesh.bounds[0] >= -0.5) and np.all(chair_mesh.bounds[1] <= 0.5)


def test_grid_without_surface_gives_an_empty_mesh():
    assert len(grid_to_mesh(np.ones((8, 8, 8), np.float32)).faces) == 0
    with pytest.raises(ValueError, match="3D array"):
        grid_to_mesh(np.ones((8, 8), np.float32))


@pytest.mark.parametrize("fmt", ["obj", "ply", "stl", "glb", "off"])
def test_export_and_import_round_trip(chair_mesh, tmp_path, fmt):
    path = export_mesh(chair_mesh, tmp_path / f"chair.{fmt}")
    loaded = load_mesh(path)
    assert len(loaded.faces) == len(chair_mesh.faces)
    # load_mesh re-normalises: the longest side becomes FIT_EXTENT, centred
    extent = chair_mesh.bounds[1] - chair_mesh.bounds[0]
    scale = 0.9 / extent.max()
    np.testing.assert_allclose(loaded.bounds[1] - loaded.bounds[0], extent * scale, atol=1e-5)
    np.testing.assert_allclose(loaded.bounds.mean(axis=0), 0, atol=1e-6)


@pytest.mark.parametrize("category", ["chair", "table", "airplane", "car"])
def test_mesh_to_sdf_matches_the_analytic_sdf(category):
    shape = generate(category, 1)
    exact = sdf_grid(shape, 64)
    from_mesh = mesh_to_sdf_grid(shape_mesh(shape, 128))
    assert _iou(exact, from_mesh) > 0.93
    near = np.abs(exact) < 0.05
    assert np.median(np.abs(exact - from_mesh)[near]) < 0.25 / 63


@pytest.mark.parametrize("res", [32, 129])
def test_sign_is_right_for_open_multi_part_meshes(res):
    """Two interpenetrating boxes, one with a small hole in its top and the other with
    inward normals, are still one solid; a wide-open tray stays open (on a grid the fill
    runs finer than, and on one it runs on)."""
    a = trimesh.creation.box(extents=(0.6, 0.2, 0.3))
    for _ in range(5):
        a = a.subdivide()
    top = np.nonzero(a.face_normals[:, 1] > 0.9)[0]
    keep = np.ones(len(a.faces), bool)
    keep[top[len(top) // 2]] = False  # one small triangle missing
    a = trimesh.Trimesh(a.vertices, a.faces[keep], process=False)
    assert not a.is_watertight
    b = trimesh.creation.box(extents=(0.2, 0.6, 0.3))
    b.invert()
    grid = mesh_to_sdf_grid(normalise_mesh(trimesh.util.concatenate([a, b])), MeshSDFConfig(resolution=res))
    ax = np.linspace(-0.5, 0.5, res)
    pts = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), -1).reshape(-1, 3)
    scale = 0.9 / 0.6
    inside = np.all(np.abs(pts) <= np.array([0.3, 0.1, 0.15]) * scale, axis=1) | np.all(
        np.abs(pts) <= np.array([0.1, 0.3, 0.15]) * scale, axis=1
    )
    assert np.mean((grid.reshape(-1) < 0) == inside) > 0.98
    # without its whole top, box a is a tray: its inside is reachable from outside
    tray = trimesh.creation.box(extents=(0.6, 0.2, 0.3))
    tray = trimesh.Trimesh(tray.vertices, tray.faces[tray.face_normals[:, 1] < 0.9], process=False)
    open_grid = mesh_to_sdf_grid(normalise_mesh(tray), MeshSDFConfig(resolution=res))
    tray_volume = 0.9 * 0.3 * 0.45
    assert (open_grid < 0).mean() < 0.6 * tray_volume  # thin walls, not a solid block
    centre = res // 2
    assert np.all(open_grid[centre - 2 : centre + 2, centre - 1 : centre + 2, centre - 2 : centre + 2] > 0)


def test_up_axis_option_turns_z_up_files_upright(chair_mesh, tmp_path):
    z_up = chair_mesh.copy()
    z_up.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))  # y -> z
    path = export_mesh(z_up, tmp_path / "zup.obj")
    upright = load_mesh(path, up="z")
    np.testing.assert_allclose(upright.bounds, load_mesh(export_mesh(chair_mesh, tmp_path / "yup.obj")).bounds, atol=1e-5)
    with pytest.raises(MeshLoadError, match="unknown up axis"):
        load_mesh(path, up="w")


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text) if isinstance(text, str) else p.write_bytes(text)
    return p


def test_bad_files_give_clear_errors(tmp_path):
    with pytest.raises(MeshLoadError, match="not found"):
        load_mesh(tmp_path / "nope.obj")
    with pytest.raises(MeshLoadError, match="unknown mesh format"):
        load_mesh(_write(tmp_path, "shape.xyz", "1 2 3\n"))
    with pytest.raises(MeshLoadError, match=r"no faces|no triangle mesh"):
        load_mesh(_write(tmp_path, "points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"))
    with pytest.raises(MeshLoadError, match="NaN or infinite"):
        load_mesh(_write(tmp_path, "nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n"))
    with pytest.raises(MeshLoadError, match="degenerate"):
        load_mesh(_write(tmp_path, "line.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n"))
    with pytest.raises(MeshLoadError, match="degenerate"):
        load_mesh(_write(tmp_path, "point.obj", "v 1 1 1\nv 1 1 1\nv 1 1 1\nf 1 2 3\n"))
    with pytest.raises(MeshLoadError, match="more than the 10 allowed"):
        load_mesh(export_mesh(trimesh.creation.icosphere(2), tmp_path / "ball.stl"), max_faces=10)
    with pytest.raises(MeshLoadError):
        load_mesh(_write(tmp_path, "garbage.stl", b"solid x\n\x00\xff\x13 garbage" * 50))
    with pytest.raises(MeshLoadError):
        load_mesh(_write(tmp_path, "garbage.glb", b"glTF\x02\x00\x00\x00" + b"\x00" * 40))
    with pytest.raises(MeshLoadError):
        load_mesh(_write(tmp_path, "empty.ply", ""))


def test_a_real_mesh_loads_and_has_a_sane_sdf(realshapes):
    mesh = load_mesh(realshapes / "chair" / "kaolin__armchair.obj")
    assert np.isclose((mesh.bounds[1] - mesh.bounds[0]).max(), 0.9)
    grid = mesh_to_sdf_grid(mesh, MeshSDFConfig(resolution=48))
    inside = (grid < 0).mean()
    assert 0.02 < inside < 0.5
    # the outside is connected to the border and the grid's border is outside
    assert np.all(grid[0] > 0) and np.all(grid[-1] > 0)


# --- 129³ (sign_oversample 1: a fill on the grid itself, exact distances to the triangles) ---


def test_fast_grid_helpers_are_the_scipy_operations():
    from scipy import ndimage

    from core.shapes.mesh_sdf import _dilate, _erode, _flood_fill_inside, _shell_distance

    rng = np.random.default_rng(0)
    sparse = rng.random((23, 19, 27)) < 0.01
    dense = rng.random((23, 19, 27)) < 0.7
    for k in (1, 2):
        assert np.array_equal(_dilate(sparse, k), ndimage.binary_dilation(sparse, iterations=k))
        assert np.array_equal(_erode(dense, k), ndimage.binary_erosion(dense, iterations=k, border_value=0))
    assert np.array_equal(
        _shell_distance(ndimage.distance_transform_edt(~sparse)), ndimage.distance_transform_edt(~_dilate(sparse))
    )
    # the fill of a box with a free layer around the closed voxels is the whole grid's fill there
    ax = np.linspace(-1, 1, 40)
    r = np.linalg.norm(np.stack(np.meshgrid(ax, ax, ax, indexing="ij")), axis=0)
    shells = (np.abs(r - 0.5) < 0.04) | (np.abs(r - 0.8) < 0.04)
    shells[20:, 17:23, 17:23] &= r[20:, 17:23, 17:23] < 0.65  # a hole in the outer sphere only
    surface = np.zeros((60, 60, 60), bool)
    surface[10:50, 12:52, 8:48] = shells & (rng.random(shells.shape) < 0.9)
    closed = ndimage.binary_dilation(surface)
    labels, _ = ndimage.label(~closed)
    border = np.unique(np.concatenate([labels[[0, -1]].ravel(), labels[:, [0, -1]].ravel(), labels[:, :, [0, -1]].ravel()]))
    reference = ndimage.binary_erosion(~np.isin(labels, border[border > 0]), border_value=0)
    assert reference[29, 31, 27] and not reference[29, 31, 40]  # the inner ball; between the spheres
    box = (slice(8, 52), slice(10, 54), slice(6, 50))  # two voxels of free space around the closed ones
    assert reference[box].sum() == reference.sum()
    assert np.array_equal(_flood_fill_inside(_dilate(surface[box]), 1), reference[box])


def test_triangle_distances_are_exact():
    from core.shapes.mesh_sdf import _triangle_distance2, _triangle_table

    rng = np.random.default_rng(1)
    tri = rng.random((400, 3, 3)) - 0.5
    tri[:20, 2] = tri[:20, 1]  # slivers: a repeated corner
    tri[20:40, 2] = 0.3 * tri[20:40, 0] + 0.7 * tri[20:40, 1]  # three corners on a line
    outward = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    outward /= np.maximum(np.linalg.norm(outward, axis=1, keepdims=True), 1e-300)
    outward[rng.random(len(tri)) < 0.5] *= -1  # outwards is either way round
    faces = rng.integers(0, len(tri), 5000)
    pts = tri[faces].mean(axis=1) + rng.normal(0, 0.2, (5000, 3))
    dist2, side = _triangle_distance2(pts.astype(np.float32), _triangle_table(tri, outward), faces)
    solid = faces >= 40
    nearest = trimesh.triangles.closest_point(tri[faces[solid]], pts[solid])
    np.testing.assert_allclose(np.sqrt(dist2[solid]), np.linalg.norm(pts[solid] - nearest, axis=1), atol=2e-6)
    np.testing.assert_allclose(side[solid], np.einsum("ij,ij->i", pts[solid] - nearest, outward[faces[solid]]), atol=2e-6)
    # a sliver or three corners on a line: the nearest of its edges (trimesh gets these wrong)
    a, b = tri[faces[~solid]], np.roll(tri[faces[~solid]], -1, axis=1)
    p = pts[~solid, None]
    t = np.clip(np.einsum("ijk,ijk->ij", p - a, b - a) / np.maximum(np.einsum("ijk,ijk->ij", b - a, b - a), 1e-300), 0, 1)
    edges = np.linalg.norm(p - a - t[..., None] * (b - a), axis=2).min(axis=1)
    np.testing.assert_allclose(np.sqrt(dist2[~solid]), edges, atol=2e-6)


@pytest.fixture(scope="module")
def procedural_chair():
    from core.shapes.dataset import build_dataset

    shape = build_dataset("chair", 50, seed=0, use_cache=False).shapes("test")[0]
    return shape, shape_mesh(shape, 128)


def test_129_grid_of_a_procedural_chair_is_its_sdf(procedural_chair):
    shape, mesh = procedural_chair
    grid = mesh_to_sdf_grid(mesh, MeshSDFConfig(resolution=129))
    exact = sdf_grid(shape, 129)
    assert grid.shape == (129, 129, 129) and grid.dtype == np.float32
    assert np.mean((grid < 0) == (exact < 0)) > 0.999
    near = np.abs(exact) < 0.02  # the marching-cubes mesh itself is off the shape by about 1e-4
    assert np.median(np.abs(grid - exact)[near]) < 3e-4
    # the 65³ grid (flood fill on 129³, as here) has the same sign at the nodes they share
    coarse = mesh_to_sdf_grid(mesh, MeshSDFConfig(resolution=65))
    assert np.mean((coarse < 0) == (grid[::2, ::2, ::2] < 0)) > 0.999


def _check_near_distances(mesh: trimesh.Trimesh, grid: np.ndarray, count: int = 300) -> None:
    """|grid| is the exact distance to the mesh at ``count`` grid points near its surface."""
    res = grid.shape[0]
    near = np.argwhere(np.abs(grid) < 0.02)
    pick = near[np.random.default_rng(0).choice(len(near), min(count, len(near)), replace=False)]
    pts = np.linspace(-0.5, 0.5, res)[pick]
    _, exact, _ = trimesh.proximity.closest_point(mesh, pts)
    assert np.max(np.abs(np.abs(grid[tuple(pick.T)]) - exact)) < 1.5e-3


@pytest.mark.parametrize(
    "rel",
    ["chair/furniture__chair_agam_0005.obj", "chair/furniture__chair_ivar_0668.obj", "table/furniture__table_benno_0141.obj"],
)
def test_129_grid_of_real_meshes(realshapes, rel):
    mesh = load_mesh(realshapes / rel, up="auto")
    exact_cfg = {"min_thickness_voxels": None}  # no thickening: the distances are the mesh's
    grid = mesh_to_sdf_grid(mesh, MeshSDFConfig(resolution=129, **exact_cfg))
    _check_near_distances(mesh, grid)
    coarse = mesh_to_sdf_grid(mesh, MeshSDFConfig(resolution=65, **exact_cfg))
    assert np.mean((coarse < 0) == (grid[::2, ::2, ::2] < 0)) > 0.998
    assert np.all(grid[0] > 0) and np.all(grid[-1] > 0) and np.all(grid[:, 0] > 0) and np.all(grid[:, :, -1] > 0)
    assert 0.005 < (grid < 0).mean() < 0.5


@pytest.mark.parametrize("up", ["y", "z", "-x"])
def test_a_loaded_mesh_maps_back_to_its_files_own_frame_and_units(up):
    from core.shapes.facing import turned_mesh
    from core.shapes.mesh import file_transform, normalise_mesh

    rng = np.random.default_rng(3)
    verts = rng.normal(size=(60, 3)) * [3.0, 1.0, 2.0] + [10.0, -4.0, 7.0]  # metres, far from the origin
    faces = np.array([[i, i + 1, i + 2] for i in range(58)])
    original = trimesh.Trimesh(verts, faces, process=False)
    loaded = normalise_mesh(original, up=up)
    assert np.abs(loaded.vertices).max() <= 0.5
    for k in range(4):  # and turned to face the front, as a start does
        explored = turned_mesh(loaded, k)
        back = trimesh.transform_points(explored.vertices, file_transform(explored))
        np.testing.assert_allclose(back, verts, atol=1e-9)
    assert file_transform(trimesh.creation.box()) is None  # no file behind it
