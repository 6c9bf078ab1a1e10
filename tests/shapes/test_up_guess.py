"""The automatic up axis: furniture and vehicles stand the right way up in any of the six
orientations a file may hold them in; the guess is recorded on the loaded mesh."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from core.errors import MeshLoadError
from core.shapes import generate
from core.shapes.mesh import UP_AXES, _up_rotation, export_mesh, guess_up_axis, load_mesh, shape_mesh, up_axis_scores


def _as_file_would_hold(mesh: trimesh.Trimesh, up: str) -> trimesh.Trimesh:
    """The y-up mesh turned so that its up points along ``up`` (what load_mesh(up=up) undoes)."""
    return trimesh.Trimesh(np.asarray(mesh.vertices) @ _up_rotation(up), mesh.faces, process=False)


# share of (seed, orientation) cases stood up right, at least. Measured on these seeds
# (700-707): chairs 32/48 (12/16 held +Y or +Z), tables and cars 48/48; on seeds 700-719
# chairs 96/120 (34/40). Rocking chairs touch the floor along two curves, so their footprint
# is weak evidence. Airplanes without landing gear are flat with a fin up: up and down are a
# coin toss for them (26/40 for +Y/+Z, 4/80 otherwise), so they are not held to a share.
AT_LEAST = {"chair": 0.6, "table": 0.95, "car": 0.95}
YZ_AT_LEAST = {"chair": 0.7, "table": 0.95, "car": 0.95}  # files held +Y or +Z up, the common case


@pytest.mark.parametrize("category", sorted(AT_LEAST))
def test_procedural_shapes_are_stood_up_from_most_orientations(category):
    right, right_yz, wrong = 0, 0, []
    seeds = range(700, 708)
    for seed in seeds:
        base = shape_mesh(generate(category, seed), 64)
        for up in UP_AXES:
            guess = guess_up_axis(_as_file_would_hold(base, up))
            right += guess == up
            right_yz += guess == up and up in ("y", "z")
            if guess != up:
                wrong.append((seed, up, guess))
    assert right >= AT_LEAST[category] * len(seeds) * len(UP_AXES), wrong
    assert right_yz >= YZ_AT_LEAST[category] * len(seeds) * 2, wrong


def test_scores_cover_every_axis_and_a_flat_sheet_does_not_break_them():
    sheet = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 0, 1], [1, 0, 1]], [[0, 1, 2], [1, 3, 2]], process=False)
    scores = up_axis_scores(sheet)
    assert set(scores) == set(UP_AXES) and all(np.isfinite(v) for v in scores.values())


def test_load_mesh_records_the_axis_it_used(tmp_path):
    base = shape_mesh(generate("chair", 4), 64)
    path = export_mesh(_as_file_would_hold(base, "z"), tmp_path / "zup.obj")
    auto = load_mesh(path, up="auto")
    assert auto.metadata["up"] == "z"
    np.testing.assert_allclose(auto.vertices, load_mesh(path, up="z").vertices)
    assert load_mesh(path, up="x").metadata["up"] == "x"  # an explicit axis is used as given
    with pytest.raises(MeshLoadError, match="auto"):
        load_mesh(path, up="up")
