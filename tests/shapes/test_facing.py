"""Facing from layout (core.shapes.facing): procedural shapes turned any way are turned
back, and the real meshes of ../shared/realshapes face as judged by eye (the "front" of
tests/reliability/realshapes_up.json; the tests skip where the folder is absent)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh

from core.shapes import CATEGORIES, generate, sdf_grid
from core.shapes.facing import SAME, alike, choose_turn, solid, turn_scores, turned
from core.shapes.mesh import load_mesh, shape_mesh
from core.shapes.mesh_sdf import MeshSDFConfig, mesh_to_sdf_grid

RES = 32
SEEDS = range(500, 504)
MARGIN = 0.1
TRUTH = json.loads((Path(__file__).resolve().parents[1] / "reliability" / "realshapes_up.json").read_text())["files"]
# files that need a turn or whose front is told by a panel: a few seconds (all 40: test_every_real_mesh_faces_front)
TURNED_FILES = (
    "airplane/gazebo_models__cessna.obj",
    "car/gazebo_models__pickup.obj",
    "car/gazebo_models__suv.obj",
    "chair/furniture__chair_bernhard_0146.obj",
    "chair/kaolin__armchair.obj",
    "table/furniture__desk_hannes_0529.obj",
    "table/furniture__table_expedit_0387.obj",
    "table/furniture__table_liden_0921.obj",
)


def _undo(k: int) -> int:
    """The turn that undoes k quarter turns."""
    return (4 - k) % 4


def _same_facing(grid: np.ndarray, k: int, canonical: np.ndarray) -> bool:
    """Whether ``grid`` turned by ``k`` is the canonical shape (or alike to it)."""
    return alike(solid(turned(grid, k)), solid(canonical)) >= SAME


def _box_grid(half: tuple[float, float, float], res: int = RES) -> np.ndarray:
    """SDF grid of an axis-aligned box with these half sides, centred in the unit cube."""
    ax = np.linspace(-0.5, 0.5, res)
    p = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), axis=-1)
    q = np.abs(p) - np.asarray(half)
    return np.linalg.norm(np.maximum(q, 0), axis=-1) + np.minimum(q.max(axis=-1), 0)


def _real_grid(realshapes: Path, rel: str) -> np.ndarray:
    mesh = load_mesh(realshapes / rel, up=TRUTH[rel]["up"])
    return mesh_to_sdf_grid(mesh, MeshSDFConfig(resolution=RES))


def _right_fronts(rel: str) -> set[int]:
    return {TRUTH[rel]["front"], *TRUTH[rel].get("front_also", [])}


def test_a_turn_is_counter_clockwise_from_above():
    """Turn 1 takes +x to -z (seen from above, +x on the right and +z towards you: up
    the page), as turning a mesh's vertices by 90 degrees about +y does."""
    grid = np.ones((RES, RES, RES))
    grid[-3, RES // 2, RES // 2] = -1.0  # a point at +x
    x, _, z = np.argwhere(turned(grid, 1) < 0)[0]
    assert (x, z) == (RES // 2, 2)
    turn = trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0])[:3, :3]
    assert np.allclose(turn @ [1.0, 0.0, 0.0], [0.0, 0.0, -1.0])


def test_turning_the_mesh_turns_its_grid_the_same_way():
    mesh = shape_mesh(generate("chair", 500), 48)
    turn = np.rint(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0])[:3, :3])
    cfg = MeshSDFConfig(resolution=24)
    grid = mesh_to_sdf_grid(mesh, cfg)
    of_turned = mesh_to_sdf_grid(trimesh.Trimesh(np.asarray(mesh.vertices) @ turn.T, mesh.faces, process=False), cfg)
    assert alike(solid(of_turned), solid(turned(grid, 1))) > 0.97
    assert alike(solid(of_turned), solid(turned(grid, 3))) < 0.9


@pytest.mark.parametrize("category", CATEGORIES)
def test_procedural_shapes_face_front_clearly(category):
    """The world's own shapes (turn 0) beat their quarter turns clearly; chairs and
    airplanes beat their half turn too (a table's half turn is the same table, a car's
    rear may be as high as its front)."""
    for seed in SEEDS:
        shape = generate(category, seed)
        scores = turn_scores(sdf_grid(shape, RES), category)
        if category == "table" and shape.params["top_d"] > 0.9 * shape.params["top_w"]:
            continue  # a square table has no long side
        assert scores[0] - max(scores[1], scores[3]) >= 0.2, (seed, scores)
        if category in ("chair", "airplane"):
            assert scores[0] - scores[2] >= 0.2, (seed, scores)


@pytest.mark.parametrize("category", CATEGORIES)
def test_procedural_shapes_turned_any_way_are_turned_back(category):
    for seed in SEEDS:
        canonical = sdf_grid(generate(category, seed), RES)
        for k in range(4):
            grid = np.ascontiguousarray(turned(canonical, k))
            best, doubt = choose_turn(turn_scores(grid, category), MARGIN, grid, category)
            case = (seed, k, best, doubt)
            if category in ("chair", "airplane"):
                assert best == _undo(k) and doubt is None, case
            elif category == "car":  # lengthwise always; front and back right or asked about
                assert best % 2 == _undo(k) % 2, case
                assert _undo(k) in (best, doubt), case
            else:  # the same table, or a doubt that offers it
                assert _same_facing(grid, best, canonical) or (doubt is not None and _same_facing(grid, doubt, canonical)), case


def test_a_clear_best_has_no_doubt_and_a_close_one_does():
    assert choose_turn([0.9, 0.2, 0.5, 0.2], MARGIN) == (0, None)
    assert choose_turn([0.2, 0.6, 0.2, 0.58], MARGIN) == (1, 3)
    assert choose_turn([0.5, 0.5, 0.5, 0.5], MARGIN) == (0, 1)  # ties go to the smaller turn


def test_turns_that_give_the_same_shape_are_no_doubt():
    slab = _box_grid((0.4, 0.2, 0.25))  # a block longer along x: its half turn is itself
    scores = turn_scores(slab, "table")
    assert scores[0] == pytest.approx(scores[2]) and scores[0] > scores[1] + 0.3
    assert choose_turn(scores, MARGIN) == (0, 2)
    assert choose_turn(scores, MARGIN, slab, "table") == (0, None)
    assert choose_turn([0.84, 0.15, 0.85, 0.15], MARGIN, slab, "table") == (0, None)  # of the same, the smaller turn
    cube = _box_grid((0.3, 0.3, 0.3))
    assert choose_turn(turn_scores(cube, "table"), MARGIN, cube, "table") == (0, None)


def test_a_car_turned_round_is_asked_about_however_alike_its_grid():
    block = _box_grid((0.2, 0.15, 0.4))  # a block longer along z, no end higher
    scores = turn_scores(block, "car")
    assert choose_turn(scores, MARGIN, block, "car") == (0, 2)


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="4 quarter turns"):
        choose_turn([0.5, 0.5, 0.5], MARGIN)
    with pytest.raises(ValueError, match="cube of at least"):
        turn_scores(np.ones((8, 8, 8)), "chair")
    with pytest.raises(ValueError, match="cube of at least"):
        turn_scores(np.ones((32, 32, 16)), "chair")
    with pytest.raises(ValueError, match="NaN"):
        turn_scores(np.full((16, 16, 16), np.nan), "chair")
    with pytest.raises(ValueError, match="no facing rules"):
        turn_scores(np.ones((16, 16, 16)), "lamp")
    assert turn_scores(np.ones((16, 16, 16)), "car") == [0.5] * 4  # empty: no opinion


def test_the_truth_gives_every_file_a_front():
    for rel, entry in TRUTH.items():
        assert entry["front"] in range(4) and entry["front_how"], rel
        assert set(entry.get("front_also", [])) <= set(range(4)) - {entry["front"]}, rel


def test_real_meshes_that_need_a_turn_get_it(realshapes):
    for rel in TURNED_FILES:
        grid = _real_grid(realshapes, rel)
        category = TRUTH[rel]["category"]
        best, doubt = choose_turn(turn_scores(grid, category), MARGIN, grid, category)
        assert best in _right_fronts(rel) and doubt is None, (rel, best, doubt)


@pytest.mark.slow
def test_every_real_mesh_faces_front(realshapes):
    """All 40 face as judged; the doubts (measured at 32^3: two desks whose panel sits
    near the middle, a square table with stretchers, a three-footed pedestal table, a
    square toy table with broken legs) offer another right turn or a turn of a shape that
    looks alike either way."""
    wrong, doubts = [], []
    for rel in TRUTH:
        grid = _real_grid(realshapes, rel)
        category = TRUTH[rel]["category"]
        best, doubt = choose_turn(turn_scores(grid, category), MARGIN, grid, category)
        if best not in _right_fronts(rel):
            wrong.append((rel, best))
        if doubt is not None:
            doubts.append((rel, best, doubt))
    print(f"facing right for {len(TRUTH) - len(wrong)}/{len(TRUTH)}; doubts: {doubts}")
    assert not wrong
    assert len(doubts) <= 6, doubts
