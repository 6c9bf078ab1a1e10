"""Scrubbing α (core.explore.scrub): the lattice, the order of the decode ahead, blends, closing,
and on the shipped chair bundle a blended frame against the exact decode."""

from __future__ import annotations

import numpy as np
import pytest

from core.explore import BUNDLES_DIR, DirectionSpec, load_explorer
from core.explore.scrub import FRAME_STEPS, SPACING, FrameLattice, TrajectoryGrids, blend_grids, lattice
from core.shape_space.metrics import iou
from core.shapes import toggle


def _grid(value: float, shape=(5, 5, 5)) -> np.ndarray:
    return np.full(shape, value, np.float32)


def test_the_lattice_covers_the_range_ends_included():
    a = lattice(-1.5, 1.5, 0.125)
    assert len(a) == 25 and a[0] == -1.5 and a[-1] == 1.5
    assert np.allclose(np.diff(a), 0.125)
    b = lattice(0.0, 1.0, 0.3)  # a range that is no multiple of the spacing still ends on hi
    assert np.allclose(b, [0.0, 0.3, 0.6, 0.9, 1.0])
    for lo, hi, s in ((1.0, 1.0, 0.1), (0.0, np.inf, 0.1), (0.0, 1.0, 0.0)):
        with pytest.raises(ValueError):
            lattice(lo, hi, s)


def test_the_decode_ahead_goes_outward_from_the_hand():
    grids = TrajectoryGrids(0.0, 1.0, 0.25)
    order = []
    while (a := grids.next_alpha(0.6)) is not None:
        order.append(a)
        assert grids.put(a, _grid(a))
    assert order == [0.5, 0.75, 0.25, 1.0, 0.0]  # nearest 0.6 first, a tie to the lower
    assert grids.complete() and grids.nbytes() == 5 * _grid(0).nbytes


def test_a_blend_needs_both_neighbours_and_is_exact_on_the_lattice():
    grids = TrajectoryGrids(0.0, 1.0, 0.5)
    assert grids.blend(0.25) is None  # nothing decoded yet
    grids.put(0.0, _grid(-1.0))
    assert grids.blend(0.25) is None and grids.blend(0.0) is not None
    grids.put(0.5, _grid(1.0))
    assert np.allclose(grids.blend(0.25), 0.0) and np.allclose(grids.blend(0.125), -0.5)
    assert np.array_equal(grids.blend(0.5), _grid(1.0))  # a lattice point is its own grid
    assert grids.blend(0.75) is None and grids.blend(1.5) is None and grids.blend(float("nan")) is None
    assert not grids.put(0.3, _grid(0.0))  # not a lattice point
    with pytest.raises(ValueError):
        grids.put(1.0, _grid(0.0, (3, 3, 3)))
    assert np.allclose(blend_grids(_grid(2.0), _grid(4.0), 0.25), 2.5)


def test_closed_grids_neither_take_nor_give():
    grids = TrajectoryGrids(0.0, 1.0, 0.5)
    for a in (0.0, 0.5, 1.0):
        grids.put(a, _grid(a - 0.7))
    grids.close()
    assert grids.closed and grids.decoded() == 0
    assert grids.next_alpha(0.5) is None and grids.blend(0.25) is None and grids.mesh(0.25) is None
    assert not grids.put(0.5, _grid(0.0))


def test_frames_are_meshed_ahead_only_between_decoded_grids_nearest_the_hand_first():
    grids = TrajectoryGrids(0.0, 1.0, 0.5)
    frames = FrameLattice(grids, steps=4)
    assert np.allclose(frames.alphas, np.arange(9) / 8) and FrameLattice(grids).step == 0.5 / FRAME_STEPS
    assert frames.next_alpha(0.3) is None  # no grid decoded: nothing to blend
    grids.put(0.0, _grid(0.0))
    assert frames.next_alpha(0.3) == 0.0  # a decoded lattice point blends with itself
    grids.put(0.5, _grid(0.5))
    order = []
    while (a := frames.next_alpha(0.3)) is not None:
        order.append(a)
        assert frames.put(a, f"mesh {a}")  # type: ignore[arg-type]  # any object stands for a mesh
    assert order == [0.25, 0.375, 0.125, 0.5, 0.0]  # within [0, 0.5] only, outward from 0.3
    assert not frames.complete() and frames.meshed() == 5
    assert not frames.put(0.3, "off the lattice")  # type: ignore[arg-type]
    grids.put(1.0, _grid(1.0))
    assert frames.next_alpha(0.5, within=0.2) == 0.625 and frames.next_alpha(0.0, within=0.2) is None


def test_the_frame_nearest_the_hand_is_found_and_none_when_closed():
    grids = TrajectoryGrids(0.0, 1.0, 0.5)
    frames = FrameLattice(grids, steps=4)
    for a in (0.0, 0.5):
        grids.put(a, _grid(a))
    assert frames.put(0.25, "quarter")  # type: ignore[arg-type]
    assert frames.nearest(0.26) == (0.25, "quarter")  # within half a frame step (1/16)
    assert frames.nearest(0.18) is None  # nearer 0.125, not meshed
    assert frames.nearest(1.2) is None and frames.nearest(float("nan")) is None
    grids.close()
    assert frames.closed and frames.nearest(0.25) is None and frames.next_alpha(0.25) is None
    assert not frames.put(0.125, "late")  # type: ignore[arg-type]


def test_frames_stop_at_their_memory_budget_nearest_the_hand_kept():
    import trimesh

    grids = TrajectoryGrids(0.0, 1.0, 0.5)
    for a in (0.0, 0.5, 1.0):
        grids.put(a, _grid(a))
    box = trimesh.creation.box()
    frames = FrameLattice(grids, steps=4, budget=3 * 2 * (box.vertices.nbytes + box.faces.nbytes + box.vertex_normals.nbytes))
    order = []
    while (a := frames.next_alpha(0.5)) is not None:
        order.append(a)
        frames.put(a, box)
    assert order == [0.5, 0.375, 0.625] and frames.full()  # three frames' worth, outward from the hand


def _frame(blended: bool):
    import trimesh

    mesh = trimesh.creation.box()
    mesh.metadata["blended"] = blended
    return mesh


def test_exact_frames_between_lattice_points_come_nearest_the_hand_and_replace_blends():
    grids = TrajectoryGrids(0.0, 1.0, 0.5)
    for a in (0.0, 0.5, 1.0):
        grids.put(a, _grid(a), {"pieces_dropped": int(a == 0.5)})
    assert grids.meta(0.5) == {"pieces_dropped": 1} and grids.meta(0.25) is None
    # a frame on a lattice point is its exact grid, and says what the decode said
    assert grids.frame_meta(0.5) == {"pieces_dropped": 1, "blended": False} and grids.frame_meta(0.25) == {"blended": True}
    frames = FrameLattice(grids, steps=4)
    order = []
    while (a := frames.next_exact(0.6)) is not None:
        order.append(a)
        assert frames.put(a, _frame(blended=False))
    assert order == [0.625, 0.75, 0.375, 0.875, 0.25, 0.125]  # between lattice points, outward from the hand
    assert frames.exact() == 6 and not frames.exact_complete()
    for a in (0.0, 0.5, 1.0):  # the lattice points' frames are exact as they are meshed
        assert frames.put(a, _frame(blended=grids.frame_meta(a)["blended"]))
    assert frames.exact_complete() and frames.complete()
    exact = frames.exact_at(0.25)
    assert exact is not None and not frames.put(0.25, _frame(blended=True))  # a blend never replaces it
    assert frames.exact_at(0.25) is exact and frames.exact_at(0.3) is None


def test_an_exact_frame_replaces_the_blend_in_the_budget():
    grids = TrajectoryGrids(0.0, 1.0, 0.5)
    for a in (0.0, 0.5):
        grids.put(a, _grid(a))
    frames = FrameLattice(grids, steps=4)
    blend = _frame(blended=True)
    assert frames.put(0.25, blend) and frames.exact_at(0.25) is None and frames.nearest(0.25) == (0.25, blend)
    one = frames.nbytes()
    exact = _frame(blended=False)
    assert frames.put(0.25, exact) and frames.exact_at(0.25) is exact and frames.nearest(0.25) == (0.25, exact)
    assert frames.nbytes() == one and frames.meshed() == 1
    grids.close()
    assert frames.next_exact(0.25) is None and frames.exact_at(0.25) is None


@pytest.mark.skipif(not (BUNDLES_DIR / "chair" / "manifest.json").exists(), reason="no shipped bundles")
def test_a_blended_frame_is_close_to_the_exact_decode_on_the_shipped_chair():
    ex = load_explorer("chair")
    shape = ex.demo_shapes(3)[2]
    if shape.attributes["armrests"]:
        shape = toggle(shape, "armrests")
    start = ex.start(shape)
    direction = ex.direction(DirectionSpec("attribute", weights={"armrests": 1.0}), start)
    grids = TrajectoryGrids(*ex.alpha_range("attribute"))
    assert grids.spacing == SPACING
    lo = float(grids.alphas[np.searchsorted(grids.alphas, 0.9)])  # the lattice points around α ≈ 1
    for a in (lo, lo + SPACING):
        assert grids.put(a, ex.grid_at(start, direction, a, "preview"))
    mid = lo + SPACING / 2
    exact = ex.grid_at(start, direction, mid, "preview")
    blended = grids.blend(mid)
    assert blended is not None and blended.shape == exact.shape
    assert iou(blended, exact) >= 0.95
    # on a lattice point the frame is the exact decode's mesh
    frame = grids.mesh(lo)
    assert frame is not None and not frame.metadata["blended"]
    exact_mesh = ex.mesh_at(start, direction, lo, "preview")
    assert len(frame.faces) == len(exact_mesh.faces)
    assert np.allclose(frame.bounds, exact_mesh.bounds, atol=1e-6)
