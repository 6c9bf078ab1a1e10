"""Real meshes no one here made (../shared/realshapes): they load upright, give sane SDF
grids, and one per category goes through the engine and every mode, and its edits (those of
scripts/bench/bench_realshapes.py) keep the input outside the region they change.

The meshes are read where they are, never copied into the project; the tests skip when
the folder is absent. The up axis truth (judged by eye, see the JSON's note) lives in
realshapes_up.json beside this file.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from core.explore.bundle import BUNDLES_DIR
from core.shapes.mesh import load_mesh
from core.shapes.mesh_sdf import MeshSDFConfig, mesh_to_sdf_grid

HERE = Path(__file__).resolve().parent
TRUTH = json.loads((HERE / "realshapes_up.json").read_text())["files"]
# one file per category through the engine: a stool-like chair and a desk with a drawer
# are as far from the procedural world as these files get; the armchair is Y up
ENGINE_FILES = (
    "chair/kaolin__armchair.obj",
    "table/furniture__desk_mikael_1064.obj",
    "car/gazebo_models__pickup.obj",
    "airplane/gazebo_models__cessna.obj",
)
MIN_UP_RIGHT = 38  # of 40 (measured 39: the swivel chair has lost its base)
# the category guessed for an opened file (the app's: the chair engine's zero-shot read of its sketch
# among the categories its layout allows, core.shapes.layout). The sketch alone got 34: the pickup and
# liden_0921 (a long low bench table) as a table and a car, the two agne bar stools, bernhard_0146 and
# the kaolin armchair as tables
MIN_CATEGORY_RIGHT = 40


def _files(realshapes: Path) -> list[str]:
    found = sorted(f"{p.parent.name}/{p.name}" for p in realshapes.glob("*/*.obj"))
    assert found, f"no meshes in {realshapes}"
    return found


def test_the_truth_covers_every_file(realshapes):
    assert set(_files(realshapes)) == set(TRUTH)


def test_every_file_loads_upright_with_the_automatic_up_axis(realshapes):
    right, wrong = 0, []
    for rel in _files(realshapes):
        mesh = load_mesh(realshapes / rel, up="auto")
        lo, hi = mesh.bounds
        assert np.isclose((hi - lo).max(), 0.9) and np.allclose((hi + lo) / 2, 0, atol=1e-6), rel  # scale, centring
        if mesh.metadata["up"] == TRUTH[rel]["up"]:
            right += 1
        else:
            wrong.append((rel, mesh.metadata["up"]))
    print(f"auto up axis right for {right}/{right + len(wrong)}; wrong: {wrong}")
    assert right >= MIN_UP_RIGHT, wrong


def test_the_up_axis_option_overrides_the_guess(realshapes):
    rel = "chair/kaolin__armchair.obj"
    as_z = load_mesh(realshapes / rel, up="z")
    assert as_z.metadata["up"] == "z"
    upright = load_mesh(realshapes / rel, up=TRUTH[rel]["up"])
    assert not np.allclose(as_z.extents, upright.extents)


def test_every_file_gives_a_valid_sdf_grid(realshapes):
    """Finite, outside at the border, a plausible inside share, and no part of a seat or
    a leg lost: the inside is at least what a shell one voxel thick around it would be."""
    res = 32
    for rel in _files(realshapes):
        grid = mesh_to_sdf_grid(load_mesh(realshapes / rel, up=TRUTH[rel]["up"]), MeshSDFConfig(resolution=res))
        assert grid.shape == (res, res, res) and np.all(np.isfinite(grid)), rel
        for face in (grid[0], grid[-1], grid[:, 0], grid[:, -1], grid[:, :, 0], grid[:, :, -1]):
            assert np.all(face > 0), rel
        inside = float((grid < 0).mean())
        assert 0.004 < inside < 0.5, (rel, inside)


@pytest.fixture(scope="module")
def explorers():
    import torch

    from core.explore import load_explorer

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    loaded = {}

    def get(category):
        if category not in loaded:
            loaded[category] = load_explorer(category)
        return loaded[category]

    yield get
    torch.set_num_threads(threads)


@pytest.mark.slow
def test_the_category_guessed_for_each_file(realshapes, explorers):
    ex = explorers("chair")  # the window guesses with the engine it has loaded
    wrong = []
    for rel in _files(realshapes):
        mesh = load_mesh(realshapes / rel, up=TRUTH[rel]["up"])
        guesses = ex.guess_mesh_category(mesh)
        assert set(guesses) == {"chair", "table", "airplane", "car"} and abs(sum(guesses.values()) - 1) < 1e-5
        best = max(guesses, key=lambda c: guesses[c])
        if best != TRUTH[rel]["category"]:
            wrong.append(f"{rel} as a {best}")
    right = len(_files(realshapes)) - len(wrong)
    assert right >= MIN_CATEGORY_RIGHT, f"{right} of 40 guessed right; wrong: {', '.join(wrong)}"


@pytest.mark.parametrize("rel", ENGINE_FILES)
def test_one_file_per_category_starts_and_explores_in_every_mode(realshapes, explorers, rel):
    from core.bench.realshapes import OUTSIDE_BAR, edit_specs, measure_edit, mode_specs

    category = rel.split("/")[0]
    if not (BUNDLES_DIR / category / "manifest.json").is_file():
        pytest.skip(f"the {category} bundle is not built")
    ex = explorers(category)
    start = ex.start(load_mesh(realshapes / rel, up="auto"))
    assert start.iterations > ex.cfg.co_opt_window and start.loss_curve[-1] < start.loss_curve[0]
    assert len(start.reconstruction.faces) > 100
    conf = start.confidence
    assert 0.0 <= conf.value <= 1.0 and conf.level in ("high", "medium", "low") and conf.message
    for mode, spec in mode_specs(ex, start).items():
        direction = ex.direction(spec, start)
        assert direction.mode == mode
        mesh = ex.mesh_at(start, direction, ex.default_alpha(mode), "preview")
        assert len(mesh.faces) > 0, (rel, mode)
    # the run's edits: the input is the result wherever the change does not reach
    for edit in edit_specs(ex, start):
        figures, _ = measure_edit(ex, start, edit, mesh=False)
        assert "error" not in figures, (rel, figures)
        assert figures["outside_iou"] >= OUTSIDE_BAR and figures["pieces"] >= 1, (rel, figures)
