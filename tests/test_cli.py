"""The clipxplore command: the launcher and the headless sub-commands."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import trimesh
from conftest import REPO

from app.launcher import main


def test_dataset_command_writes_meshes_grids_and_records(tmp_path):
    out = tmp_path / "ds"
    assert (
        main(["dataset", "--category", "table", "--n", "5", "--out", str(out), "--resolution", "32", "--mesh-resolution", "48"])
        == 0
    )
    records = [json.loads(line) for line in (out / "shapes.jsonl").read_text().splitlines()]
    assert len(records) == 5
    assert {r["split"] for r in records} == {"train", "val", "test"}
    first = records[0]
    assert set(first["attributes"]) >= {"drawer", "shelf", "pedestal"}
    assert len(first["captions"]) == 6
    grid = np.load(out / first["grid"])["sdf"]
    assert grid.shape == (32, 32, 32) and (grid < 0).any()
    mesh = trimesh.load(out / first["mesh"], force="mesh")
    assert len(mesh.faces) > 100
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["n"] == 5 and manifest["grid_resolution"] == 32


def test_user_errors_print_one_line_and_exit_2(tmp_path, capsys):
    assert main(["dataset", "--category", "sofa", "--n", "5", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "unknown category 'sofa'" in err and "Traceback" not in err


def test_console_script_without_a_display_says_so_and_exits_2():
    import os

    exe = REPO / ".venv" / "bin" / "clipxplore"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "app.launcher"]
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM")}
    out = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=60, env=env, check=False)
    assert out.returncode == 2
    assert "no display" in out.stderr and "xvfb-run" in out.stderr and "Traceback" not in out.stderr


def test_console_script_help_lists_every_sub_command():
    out = subprocess.run(
        [sys.executable, "-m", "app.launcher", "--help"], cwd=REPO, capture_output=True, text=True, timeout=60, check=False
    )
    assert out.returncode == 0
    for command in ("dataset", "build", "explore"):
        assert command in out.stdout


def test_verify_hashes_every_shipped_file_from_content(capsys):
    assert main(["verify"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    n = len(out) - 1
    assert n >= 4 * 3 + 4 * 2 + 1 + 1 and out[-1] == f"{n} of {n} files match their SHA-256"  # bundles, shape spaces, VL, text


def test_verify_names_a_damaged_file(tmp_path):
    import shutil

    from core.resources import RESOURCES
    from core.verify import verify_shipped

    copy = tmp_path / "resources"
    for group in ("bundles", "shape_space", "vl"):
        shutil.copytree(RESOURCES / group, copy / group, ignore=shutil.ignore_patterns("__pycache__"))
    victim = copy / "bundles" / "chair" / "mapper.safetensors"
    data = bytearray(victim.read_bytes())
    data[-1] ^= 0x01
    victim.write_bytes(bytes(data))
    bad = [c for c in verify_shipped(copy, text_weights=False) if not c.ok]
    assert [c.path for c in bad] == [victim] and "differs from the manifest" in bad[0].message


def test_dataset_and_bench_counts_are_checked_with_their_range(tmp_path, capsys):
    out = tmp_path / "ds"
    for args, words in (
        (["dataset", "--category", "chair", "--n", "0", "--out", str(out)], "--n 0: give 3 to 1,000,000"),
        (["dataset", "--category", "chair", "--n", "5", "--resolution", "100000", "--out", str(out)], "give 8 to 256"),
        (["bench", "--cases", "0", "--out", str(out)], "--cases 0: give 1 to 10,000"),
        (["bench", "--speed-repeats", "-1", "--out", str(out)], "give 0 to 1,000"),
    ):
        assert main(args) == 2
        err = capsys.readouterr().err
        assert words in err and "Traceback" not in err
    assert not out.exists()
