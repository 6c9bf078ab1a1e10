"""Coarse-to-fine meshing: the grid query for ShapeDecoder is D_S itself, refinement picks
the nodes it always picked, and the shipped decoder's preview mesh is what a plain
``decoder.query`` over the same nodes gives."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from tiny_shape_space import TINY

from core.shape_space import SHAPE_SPACE_DIR, ShapeSpace, decode_grid, meshing
from core.shapes.mesh import grid_to_mesh
from core.threads import torch_threads


@pytest.fixture(scope="module")
def tiny_decoder():
    torch.manual_seed(3)
    net = ShapeSpace(TINY).eval()
    with torch.no_grad():  # a field that crosses zero inside the cube: a bias towards a sphere
        net.decoder.mlp[-1].bias.fill_(-0.05)
    return net.decoder


class PlainQuery:
    """The same decoder, seen only through ``volume`` and ``query`` (the generic path)."""

    def __init__(self, decoder) -> None:
        self._decoder = decoder
        self.calls: list[int] = []

    def volume(self, z):
        return self._decoder.volume(z)

    def query(self, volume, points):
        self.calls.append(points.shape[1])
        return self._decoder.query(volume, points)


@pytest.mark.parametrize("res", [9, 33, 65])
def test_the_grid_query_is_the_decoders_query(tiny_decoder, res):
    z = torch.randn(1, TINY.code_dim, generator=torch.Generator().manual_seed(res))
    with torch.inference_mode():
        volume = tiny_decoder.volume(z)
        assert meshing._GridQuery.fits(tiny_decoder, volume)
        coords = meshing._fine_axis(res)
        ijk = torch.randint(0, res, (3000, 3), generator=torch.Generator().manual_seed(1))
        ijk[:8] = torch.tensor(
            [
                [0, 0, 0],
                [res - 1] * 3,
                [0, res - 1, 0],
                [res - 1, 0, res - 1],
                [1, 2, 3],
                [res - 2] * 3,
                [0, 0, res - 1],
                [res // 2] * 3,
            ]
        )
        fast = meshing._GridQuery(tiny_decoder, volume, coords)(ijk)
        plain = tiny_decoder.query(volume, coords[ijk][None])[0]
    assert fast.shape == plain.shape
    np.testing.assert_allclose(fast.numpy(), plain.numpy(), atol=2e-6, rtol=0)


def test_a_decoder_without_the_shape_space_layout_is_queried_plainly(tiny_decoder):
    plain = PlainQuery(tiny_decoder)
    z = torch.randn(1, TINY.code_dim, generator=torch.Generator().manual_seed(0))
    with torch.inference_mode():
        assert not meshing._GridQuery.fits(plain, plain.volume(z))
        grid, stats = decode_grid(plain, z, 33, meshing.MeshingConfig(first=33, chunk=5000))
        direct, _ = decode_grid(tiny_decoder, z, 33, meshing.MeshingConfig(first=33))
    assert plain.calls == [5000] * 7 + [33**3 - 35000]  # in chunks of config.chunk
    np.testing.assert_allclose(grid, direct, atol=2e-6, rtol=0)
    assert stats == {"evaluated": 33**3, "levels": [33]}


def _refine_with_unique(decoder, volume, coarse, band):
    """The refinement step as it was first written (torch.unique over each active cell's
    27 nodes): the reference for which nodes get a decoder value."""
    rc = coarse.shape[0]
    rf = 2 * rc - 1
    fine = F.interpolate(coarse[None, None], size=(rf, rf, rf), mode="trilinear", align_corners=True)[0, 0]
    diag = np.sqrt(3.0) / (rc - 1)
    corners = torch.stack(
        [coarse[a : rc - 1 + a, b : rc - 1 + b, c : rc - 1 + c] for a in (0, 1) for b in (0, 1) for c in (0, 1)]
    )
    crossing = (corners.min(0).values < 0) & (corners.max(0).values > 0)
    active = crossing | (corners.abs().min(0).values < band * diag)
    cells = torch.nonzero(active)
    offsets = torch.stack(torch.meshgrid(*(torch.arange(3),) * 3, indexing="ij"), -1).reshape(-1, 3)
    idx = (2 * cells[:, None, :] + offsets[None]).reshape(-1, 3)
    flat = torch.unique(idx[:, 0] * rf * rf + idx[:, 1] * rf + idx[:, 2])
    ijk = torch.stack([flat // (rf * rf), (flat // rf) % rf, flat % rf], -1)
    pts = ijk.to(torch.float32) / (rf - 1) - 0.5
    fine.view(-1)[flat] = decoder.query(volume, pts[None])[0]
    return fine, len(flat)


def test_a_coarser_first_level_gives_the_same_surface_for_fewer_points():
    from core.shape_space.space import load_shape_space
    from core.shapes import generate

    if not (SHAPE_SPACE_DIR / "chair" / "manifest.json").is_file():
        pytest.skip("the chair shape space is not built")
    space = load_shape_space("chair")
    for seed in (3, 17):
        z = torch.as_tensor(space.encode_shape(generate("chair", seed))).reshape(1, -1)
        g17, s17 = decode_grid(space.net.decoder, z, 65, meshing.MeshingConfig(first=17))
        g33, s33 = decode_grid(space.net.decoder, z, 65, meshing.MeshingConfig(first=33))
        assert s17["levels"] == [17, 33, 65] and s33["levels"] == [33, 65]
        assert s17["evaluated"] < 0.9 * s33["evaluated"]
        assert np.array_equal(g17 < 0, g33 < 0)
        near = np.abs(g33) < 2.0 / 64  # within two fine cells of the surface: decoder values in both
        np.testing.assert_array_equal(g17[near], g33[near])


def test_a_decode_within_a_box_is_the_full_decode_inside_it():
    from core.shape_space.space import load_shape_space
    from core.shapes import generate

    if not (SHAPE_SPACE_DIR / "chair" / "manifest.json").is_file():
        pytest.skip("the chair shape space is not built")
    space = load_shape_space("chair")
    z = torch.as_tensor(space.encode_shape(generate("chair", 5))).reshape(1, -1)
    box = ((0.1, 0.6), (0.3, 0.9), (0.0, 0.5))  # per axis, across the cube
    for res in (65, 129):
        full, s_full = decode_grid(space.net.decoder, z, res)
        part, s_part = decode_grid(space.net.decoder, z, res, within=box)
        assert s_part["evaluated"] < s_full["evaluated"]
        inner = tuple(slice(int(np.ceil(lo * (res - 1))) + 1, int(hi * (res - 1))) for lo, hi in box)
        np.testing.assert_allclose(part[inner], full[inner], atol=1e-6)
        assert np.array_equal(part[inner] < 0, full[inner] < 0)


def test_smaller_resolutions_are_full_grids_and_others_are_refused(tiny_decoder):
    z = torch.zeros(1, TINY.code_dim)
    grid, stats = decode_grid(tiny_decoder, z, 32)
    assert grid.shape == (32, 32, 32) and stats == {"evaluated": 32**3, "levels": [32]}
    with pytest.raises(ValueError, match="33, 65, 129"):
        decode_grid(tiny_decoder, z, 100)


def test_refinement_evaluates_the_same_nodes_as_before(tiny_decoder):
    plain = PlainQuery(tiny_decoder)
    z = torch.randn(1, TINY.code_dim, generator=torch.Generator().manual_seed(5))
    # bit-equal values need one thread: with two, a 4,096-point chunk and the whole set of points
    # can be summed in different orders (it passed or failed by which test ran before it)
    with torch_threads(1), torch.inference_mode():
        volume = plain.volume(z)
        coarse = meshing._full(plain, volume, 17, 4096)
        new, n_new = meshing._refine(plain, volume, coarse, 1.0, 4096)
        old, n_old = _refine_with_unique(plain, volume, coarse, 1.0)
    assert 0 < n_new == n_old < 33**3
    assert torch.equal(new, old)


@pytest.mark.skipif(not (SHAPE_SPACE_DIR / "chair" / "manifest.json").is_file(), reason="the chair shape space is not built")
def test_the_shipped_decoders_preview_mesh_is_unchanged_by_the_grid_query():
    from core.shape_space.space import load_shape_space
    from core.shapes import generate

    space = load_shape_space("chair")
    z = torch.as_tensor(space.encode_shape(generate("chair", 11))).reshape(1, -1)
    fast_grid, fast_stats = decode_grid(space.net.decoder, z, 65)
    plain_grid, plain_stats = decode_grid(PlainQuery(space.net.decoder), z, 65)
    assert fast_stats == plain_stats
    np.testing.assert_allclose(fast_grid, plain_grid, atol=1e-5, rtol=0)
    a, b = grid_to_mesh(fast_grid), grid_to_mesh(plain_grid)
    assert len(a.faces) == len(b.faces) > 1000
    np.testing.assert_allclose(a.vertices, b.vertices, atol=1e-5)


@pytest.mark.skipif(not (SHAPE_SPACE_DIR / "chair" / "manifest.json").is_file(), reason="the chair shape space is not built")
def test_extracted_meshes_carry_outward_gradient_normals():
    import trimesh

    from core.shape_space.space import load_shape_space
    from core.shapes import generate

    space = load_shape_space("chair")
    z = space.encode_shape(generate("chair", 4))
    mesh = space.extract_mesh(z, "preview")
    plain = grid_to_mesh(space.decode_grid(z, "preview"))
    np.testing.assert_array_equal(mesh.vertices, plain.vertices)
    np.testing.assert_array_equal(mesh.faces, plain.faces)
    normals = np.asarray(mesh.vertex_normals)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-5)
    reference = trimesh.Trimesh(plain.vertices, plain.faces, process=False).vertex_normals  # angle-weighted face normals
    dots = (normals * reference).sum(1)
    assert dots.mean() > 0.98 and np.median(dots) > 0.99
    empty = meshing.grid_mesh_with_normals(np.ones((5, 5, 5), np.float32))
    assert len(empty.faces) == 0


@pytest.mark.parametrize("category", ["chair", "table", "airplane", "car"])
def test_the_preview_is_inside_where_a_dense_decode_is(category):
    # refinement skips cells whose corners are all over half a diagonal from the surface:
    # no voxel of a shipped decoder's shapes (thin legs and spars included) may change side
    from core.shape_space.space import load_shape_space
    from core.shapes import generate

    if not (SHAPE_SPACE_DIR / category / "manifest.json").is_file():
        pytest.skip(f"the {category} shape space is not built")
    space = load_shape_space(category)
    decoder = space.net.decoder
    for seed in (5, 23):
        z = torch.as_tensor(space.encode_shape(generate(category, seed))).reshape(1, -1)
        grid, stats = decode_grid(decoder, z, 65, space.meshing)
        with torch.inference_mode():
            volume = decoder.volume(z)
            dense = meshing._full(decoder, volume, 65, 8192, meshing.volume_rows(volume)).numpy()
        assert stats["evaluated"] < 0.5 * 65**3
        assert np.array_equal(grid < 0, dense < 0), f"{int(((grid < 0) != (dense < 0)).sum())} voxels changed side"
