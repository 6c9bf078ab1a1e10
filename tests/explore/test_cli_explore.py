"""`clipxplore explore` writes what it promises, for every mode."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
import trimesh

from app.launcher import main
from core.explore import BUNDLES_DIR
from core.shapes import generate, toggle
from core.sketch import render_sketch

pytestmark = pytest.mark.skipif(not (BUNDLES_DIR / "chair" / "manifest.json").exists(), reason="no shipped bundles")


def _check_outputs(out, summary):
    for name in summary["files"]:
        assert (out / name).is_file(), name
    for stem in ("input", "result", "reconstruction"):
        for ext in ("obj", "glb"):
            mesh = trimesh.load(out / f"{stem}.{ext}", force="mesh")
            assert len(mesh.faces) > 100
    assert cv2.imread(str(out / "sketch.png"), cv2.IMREAD_GRAYSCALE).shape == (256, 256)


def test_attribute_mode_with_candidates_and_json(tmp_path, capsys):
    out = tmp_path / "attr"
    rc = main(
        [
            "explore",
            "--category",
            "chair",
            "--shape",
            "seed:123",
            "--attribute",
            "armrests",
            "--candidates",
            "3",
            "--out",
            str(out),
            "--json",
        ]
    )
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary == json.loads((out / "summary.json").read_text())
    assert summary["mode"] == "attribute" and len(summary["candidates"]) == 3
    assert summary["co_optimization"]["loss_last"] <= summary["co_optimization"]["loss_first"]
    assert summary["direction"]["norm"] > 0 and "code_distance" in summary["confidence"]
    ((name, cal),) = summary["direction"]["calibration"].items()  # what α means for the attribute it edits
    assert name == "armrests" and cal["basis"] in ("svm", "pairs") and cal["gain"] > 0
    for c in summary["candidates"]:
        assert (out / c["mesh"]).is_file()
    _check_outputs(out, summary)


def test_text_mode(tmp_path, capsys):
    out = tmp_path / "text"
    assert (
        main(
            [
                "explore",
                "--category",
                "table",
                "--shape",
                "seed:5",
                "--text",
                "a table",
                "a table with a drawer",
                "--alpha",
                "0.8",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["mode"] == "text" and summary["alpha"] == pytest.approx(0.8)
    _check_outputs(out, summary)


def test_sketch_mode_with_auto_alpha_and_a_mesh_file(tmp_path, capsys):
    shape = generate("chair", 77)
    edited = tmp_path / "edited.png"
    cv2.imwrite(str(edited), render_sketch(toggle(shape, "tall_back")))
    from core.shapes.mesh import export_mesh, shape_mesh

    mesh_file = tmp_path / "chair.obj"
    export_mesh(shape_mesh(shape, 64), mesh_file)
    out = tmp_path / "sketch"
    assert (
        main(
            [
                "explore",
                "--category",
                "chair",
                "--shape",
                str(mesh_file),
                "--sketch",
                str(edited),
                "--auto-alpha",
                "--candidates",
                "4",
                "--out",
                str(out),
                "--json",
            ]
        )
        == 0
    )
    summary = json.loads(capsys.readouterr().out)
    auto = summary["auto_alpha"]
    assert len(auto["candidates"]) == 4 and summary["alpha"] == auto["alpha"]
    # the edit changes the shape where the drawing changed: the back, a part of the cube
    assert summary["direction"]["local"] and 0.0 < summary["direction"]["region_fraction"] < 0.8
    assert (out / "edited.png").is_file()
    _check_outputs(out, summary)


@pytest.mark.parametrize(
    "args, message",
    [
        (["--attribute", "wings"], "no attribute 'wings'"),
        (["--text", "a chair", "a chair"], "same"),
        (["--attribute", "armrests", "--auto-alpha"], "--auto-alpha needs --sketch"),
        (["--sketch", "/nonexistent.png"], "no sketch file"),
    ],
)
def test_user_errors_exit_2_with_one_line(tmp_path, capsys, args, message):
    rc = main(["explore", "--category", "chair", "--shape", "seed:1", *args, "--out", str(tmp_path / "x")])
    assert rc == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_broken_mesh_file_is_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "broken.obj"
    bad.write_text("v 0 0 0\nf 1 2 3\nthis is not a mesh\n")
    rc = main(["explore", "--category", "chair", "--shape", str(bad), "--attribute", "armrests", "--out", str(tmp_path / "x")])
    assert rc == 2
    assert "Traceback" not in capsys.readouterr().err


@pytest.mark.slow
def test_file_units_write_a_mesh_files_shapes_in_its_own_frame(tmp_path, capsys):
    from core.shapes.mesh import export_mesh, shape_mesh

    mesh = shape_mesh(generate("chair", 5), 48)
    mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))  # z up, as CAD files are
    mesh.apply_scale(40.0)
    mesh.apply_translation([300.0, -20.0, 5.0])  # centimetres, away from the origin
    mesh_file = tmp_path / "chair_cm.obj"
    export_mesh(mesh, mesh_file)
    out = tmp_path / "cm"
    args = ["explore", "--category", "chair", "--shape", str(mesh_file), "--up", "z", "--attribute", "armrests"]
    assert main([*args, "--file-units", "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["units"] == "file"
    written = trimesh.load(out / "input.obj", force="mesh")
    np.testing.assert_allclose(written.bounds, mesh.bounds, atol=1e-3 * 40)
    result = trimesh.load(out / "result.obj", force="mesh")
    assert np.all(result.bounds[0] > mesh.bounds[0] - 0.2 * 40) and np.all(result.bounds[1] < mesh.bounds[1] + 0.2 * 40)
    assert main([*args, "--out", str(tmp_path / "cube"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["units"] == "unit cube"
    assert np.abs(trimesh.load(tmp_path / "cube" / "result.obj", force="mesh").vertices).max() <= 0.5
