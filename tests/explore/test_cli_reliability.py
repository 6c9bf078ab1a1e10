"""`clipxplore explore` checks everything before work, writes its folder whole or not at all,
refuses a second run into the same folder, and turns system errors into one line (exit 2).

The engine is a stand-in (tests/explore/fake_explorer.py): the command's checks, files and
folder handling run for real, no model is loaded.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from fake_explorer import install

import core.explore.headless as headless
import core.explore.output as output
from core.cli import main

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
BASE = ["explore", "--category", "chair", "--shape", "seed:1"]


def _run(capsys, *args: str) -> tuple[int, str]:
    rc = main([*BASE, *args])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return rc, err


@pytest.fixture
def fake(monkeypatch):
    return install(monkeypatch)


def _partials(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if ".partial-" in p.name or ".old-" in p.name)


def test_a_run_writes_every_file_it_lists_and_counts_them(tmp_path, capsys, fake):
    out = tmp_path / "run"
    rc = main([*BASE, "--attribute", "armrests", "--candidates", "3", "--out", str(out)])
    said = capsys.readouterr().out
    assert rc == 0
    summary = json.loads((out / "summary.json").read_text())
    on_disk = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
    assert sorted(summary["files"]) == on_disk and "summary.json" in on_disk
    assert said.startswith(f"wrote {len(on_disk)} files")
    assert _partials(tmp_path) == []


@pytest.mark.parametrize(
    "args, message",
    [
        (["--attribute", "armrests", "--candidates", "100000"], "give 1 to 64"),
        (["--attribute", "armrests", "--candidates", "0"], "give 1 to 64"),
        (["--attribute", "armrests", "--candidates", "-1"], "give 1 to 64"),
        (["--sketch", "x.png", "--auto-alpha", "--candidates", "100000"], "give 1 to 64"),
        (["--attribute", "armrests", "--alpha", "1e30"], "outside the trained range of attribute mode (-1.5 to 1.5)"),
        (["--attribute", "armrests", "--alpha", "1e30", "--force"], "outside the trained range"),
        (["--text", "a chair", "--alpha", "-0.5"], "outside the trained range of text mode (0 to 2)"),
        (["--attribute", "armrests", "--alpha", "nan"], "give a number from -1.5 to 1.5"),
        (["--attribute", "armrests", "--alpha", "inf"], "give a number from -1.5 to 1.5"),
        (["--text", "   "], "a description is empty"),
        (["--text", "\x1b[31m\u200b\t"], "a description is empty"),
        (["--attribute", "+"], "attribute name is empty"),
        (["--sketch", "/nonexistent.png"], "no sketch file"),
        (["--sketch", "/"], "is a folder, not a sketch image"),
    ],
)
def test_bad_numbers_and_texts_are_refused_before_any_work(tmp_path, capsys, monkeypatch, args, message):
    def no_engine(*a, **k):
        raise AssertionError("the engine was loaded before the request was checked")

    import core.explore.explorer as explorer

    monkeypatch.setattr(explorer, "load_explorer", no_engine)
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "x"
    rc, err = _run(capsys, *args, "--out", str(out))
    assert rc == 2 and message in err and len(err.strip().splitlines()) == 1
    assert not out.exists() and _partials(tmp_path) == []


def test_alpha_outside_the_range_runs_with_force(tmp_path, capsys, fake):
    out = tmp_path / "x"
    rc, _ = _run(capsys, "--attribute", "armrests", "--alpha", "3", "--force", "--out", str(out))
    assert rc == 0 and json.loads((out / "summary.json").read_text())["alpha"] == 3.0


def test_out_that_is_a_file_or_under_a_file_is_refused(tmp_path, capsys, fake):
    f = tmp_path / "afile"
    f.write_text("keep me")
    for out in (f, f / "sub"):
        rc, err = _run(capsys, "--attribute", "armrests", "--out", str(out))
        assert rc == 2 and "is a file" in err
    assert f.read_text() == "keep me"


def test_out_folder_with_other_files_is_refused_and_left_alone(tmp_path, capsys, fake):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("x")
    rc, err = _run(capsys, "--attribute", "armrests", "--out", str(out))
    assert rc == 2 and "holds other files" in err
    assert [p.name for p in out.iterdir()] == ["thesis.tex"]


def test_read_only_out_folder(tmp_path, capsys, fake, monkeypatch):
    parent = tmp_path / "ro"
    parent.mkdir()
    if os.geteuid() == 0:  # root writes anywhere: stand in for a folder the user may not write to
        real = os.access
        monkeypatch.setattr(output.os, "access", lambda p, mode: False if Path(p) == parent else real(p, mode))
    else:  # pragma: no cover - runs where the tests are not root
        parent.chmod(0o555)
    rc, err = _run(capsys, "--attribute", "armrests", "--out", str(parent / "x"))
    parent.chmod(0o755)
    assert rc == 2 and "is not writable" in err and list(parent.iterdir()) == []


def test_permission_denied_and_disk_full_while_writing_are_one_line(tmp_path, capsys, fake, monkeypatch):
    real = output.write_file
    for code, words in ((errno.ENOSPC, "the disk is full"), (errno.EACCES, "permission denied"), (errno.EROFS, "read-only")):
        calls = []

        def failing(path, data, code=code, calls=calls):
            calls.append(path)
            if len(calls) == 3:  # the third file: some are written already
                raise OSError(code, os.strerror(code), str(path))
            real(path, data)

        monkeypatch.setattr(headless, "write_file", failing)
        out = tmp_path / f"x{code}"
        rc, err = _run(capsys, "--attribute", "armrests", "--out", str(out))
        assert rc == 2 and words in err and len(err.strip().splitlines()) == 1, err
        assert not out.exists() and _partials(tmp_path) == []  # nothing half written stays


def test_a_failed_rerun_leaves_the_earlier_folder_whole(tmp_path, capsys, fake, monkeypatch):
    out = tmp_path / "run"
    assert _run(capsys, "--attribute", "armrests", "--out", str(out))[0] == 0
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    from core.errors import ExploreError

    fake.fail_after_start = ExploreError("the edit is empty")  # refused after the start
    rc, err = _run(capsys, "--attribute", "armrests", "--out", str(out))
    assert rc == 2 and "the edit is empty" in err
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    fake.fail_after_start = None
    assert _run(capsys, "--attribute", "armrests", "--alpha", "0.5", "--out", str(out))[0] == 0  # a good rerun replaces it
    assert json.loads((out / "summary.json").read_text())["alpha"] == 0.5 and _partials(tmp_path) == []


def test_memory_error_is_one_line(tmp_path, capsys, fake, monkeypatch):
    def boom(obj):
        raise MemoryError

    monkeypatch.setattr(fake, "start", boom)
    rc, err = _run(capsys, "--attribute", "armrests", "--out", str(tmp_path / "x"))
    assert rc == 2 and "ran out of memory" in err and "ulimit" in err


def _child(out: Path, block: Path) -> subprocess.Popen:
    code = (
        "import sys; sys.path.insert(0, sys.argv[1]);"
        "import pytest, fake_explorer; mp = pytest.MonkeyPatch(); fake_explorer.install(mp);"
        "from core.cli import main;"
        "raise SystemExit(main(['explore', '--category', 'chair', '--shape', 'seed:1', '--attribute', 'armrests',"
        " '--candidates', '2', '--out', sys.argv[2]]))"
    )
    env = {**os.environ, "CLIPXPLORE_FAKE_BLOCK": str(block), "OMP_NUM_THREADS": "1"}
    return subprocess.Popen([sys.executable, "-c", code, str(HERE), str(out)], cwd=REPO, env=env, stderr=subprocess.PIPE)


def _wait_started(child: subprocess.Popen, block: Path) -> None:
    deadline = time.monotonic() + 120  # a hang cap, not a speed figure
    while not Path(str(block) + ".started").exists():
        assert child.poll() is None, child.stderr.read().decode() if child.stderr else ""
        assert time.monotonic() < deadline
        time.sleep(0.05)


def test_two_concurrent_runs_into_one_folder_one_is_refused(tmp_path, capsys, fake):
    out, block = tmp_path / "run", tmp_path / "go"
    child = _child(out, block)
    try:
        _wait_started(child, block)  # the child holds the lock and waits inside its start
        rc, err = _run(capsys, "--attribute", "armrests", "--out", str(out))
        assert rc == 2 and "another clipxplore explore is writing to" in err and f"process {child.pid}" in err
        block.touch()
        assert child.wait(120) == 0
    finally:
        child.kill()
        child.communicate()
    assert json.loads((out / "summary.json").read_text())["mode"] == "attribute"
    assert _partials(tmp_path) == []


def test_sigkill_mid_run_leaves_nothing_that_looks_complete(tmp_path, capsys, fake):
    out, block = tmp_path / "run", tmp_path / "go"
    child = _child(out, block)
    try:
        _wait_started(child, block)
        os.kill(child.pid, signal.SIGKILL)
        child.wait(60)
    finally:
        child.kill()
        child.communicate()
    assert not out.exists()  # only the hidden partial folder of the dead run
    assert _partials(tmp_path) == [f".run.partial-{child.pid}"]
    assert _run(capsys, "--attribute", "armrests", "--out", str(out))[0] == 0  # the next run cleans up after it
    assert (out / "summary.json").is_file() and _partials(tmp_path) == []


def test_a_sketch_on_a_transparent_background_is_laid_on_white(tmp_path):
    strokes = np.zeros((300, 200, 4), np.uint8)  # black everywhere, strokes only in alpha
    cv2.line(strokes, (20, 20), (180, 280), (0, 0, 0, 255), 6)
    cv2.imwrite(str(tmp_path / "rgba.png"), strokes)
    img = headless.read_sketch(tmp_path / "rgba.png")
    assert img.shape == (256, 256) and img.dtype == np.uint8
    ink = img < 128
    assert 0.005 < ink.mean() < 0.1  # a line on white paper, not a black square
    assert img[0, 0] == 255 and img[128, 128] < 128
    grey = np.full((300, 200), 255, np.uint8)  # the same drawing without alpha reads the same
    cv2.line(grey, (20, 20), (180, 280), 0, 6)
    cv2.imwrite(str(tmp_path / "grey.png"), grey)
    assert np.abs(headless.read_sketch(tmp_path / "grey.png").astype(int) - img).max() <= 2


@pytest.mark.parametrize(
    "raw, message",
    [
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + (30000).to_bytes(4, "big") * 2 + b"\x08\x00\x00\x00\x00", "30,000×30,000 px"),
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + (64).to_bytes(4, "big") * 2 + b"\x08\x00\x00\x00\x00", "damaged or truncated"),
        (b"not an image at all", "not a PNG or JPEG"),
    ],
)
def test_bad_sketch_files_say_what_is_wrong(tmp_path, raw, message):
    from core.errors import ExploreError

    f = tmp_path / "s.png"
    f.write_bytes(raw)
    with pytest.raises(ExploreError, match=message):
        headless.read_sketch(f)


def test_unreadable_sketch_and_mesh_say_permission_denied(tmp_path, capsys, fake, monkeypatch):
    sketch = tmp_path / "s.png"
    cv2.imwrite(str(sketch), np.full((64, 64), 255, np.uint8))
    mesh = tmp_path / "m.obj"
    mesh.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    if os.geteuid() == 0:  # root reads anything: a file system that refuses these two files
        real_bytes, real_open = Path.read_bytes, open

        def read_bytes(self):
            if self in (sketch, mesh):
                raise PermissionError(errno.EACCES, "Permission denied", str(self))
            return real_bytes(self)

        def opener(file, *a, **k):
            if Path(str(file)) in (sketch, mesh):
                raise PermissionError(errno.EACCES, "Permission denied", str(file))
            return real_open(file, *a, **k)

        monkeypatch.setattr(Path, "read_bytes", read_bytes)
        monkeypatch.setattr("builtins.open", opener)
    else:  # pragma: no cover
        sketch.chmod(0)
        mesh.chmod(0)
    out = tmp_path / "x"
    rc, err = _run(capsys, "--sketch", str(sketch), "--out", str(out))
    assert rc == 2 and "permission denied" in err and "s.png" in err
    rc, err = main(["explore", "--category", "chair", "--shape", str(mesh), "--attribute", "armrests", "--out", str(out)]), None
    err = capsys.readouterr().err
    assert rc == 2 and "permission denied" in err and "m.obj" in err and "Traceback" not in err
    assert not out.exists()


def test_a_folder_or_a_symlink_loop_as_the_mesh_is_named_as_such(tmp_path, capsys, fake):
    loop = tmp_path / "loop.obj"
    loop.symlink_to(loop)
    rc, err = _run(capsys, "--attribute", "armrests", "--out", str(tmp_path / "x"))  # a sanity run first
    assert rc == 0
    for shape, words in ((tmp_path, "is a folder, not a mesh file"), (loop, "symbolic links")):
        rc = main(
            ["explore", "--category", "chair", "--shape", str(shape), "--attribute", "armrests", "--out", str(tmp_path / "y")]
        )
        err = capsys.readouterr().err
        assert rc == 2 and words in err and "not found" not in err and "Traceback" not in err


def _explore_under_ulimit(kb: int, out: Path, *args: str) -> subprocess.CompletedProcess:
    cmd = " ".join(["ulimit -v", str(kb), ";", "exec", sys.executable, "-m", "core.cli", *BASE, *args, "--out", str(out)])
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.run(["bash", "-c", cmd], cwd=REPO, env=env, capture_output=True, text=True, timeout=600)


def test_below_the_memory_it_needs_the_command_says_so_in_one_line(tmp_path):
    from core.explore import BUNDLES_DIR

    if not (BUNDLES_DIR / "chair" / "manifest.json").exists():
        pytest.skip("no shipped bundles")
    out = tmp_path / "x"
    done = _explore_under_ulimit(768 * 1024, out, "--attribute", "armrests")
    assert done.returncode == 2, done.stderr[-2000:]
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("clipxplore explore: ran out of memory") and "ulimit -v" in lines[0]
    assert not out.exists() and _partials(tmp_path) == []


@pytest.mark.slow
def test_two_gigabytes_of_address_space_are_enough(tmp_path):
    from core.explore import BUNDLES_DIR
    from core.shapes import generate, toggle
    from core.sketch import render_sketch

    if not (BUNDLES_DIR / "chair" / "manifest.json").exists():
        pytest.skip("no shipped bundles")
    edited = tmp_path / "edited.png"
    cv2.imwrite(str(edited), render_sketch(toggle(generate("chair", 1), "tall_back")))
    done = _explore_under_ulimit(2 * 1024 * 1024, tmp_path / "x", "--sketch", str(edited), "--auto-alpha")
    assert done.returncode == 0, done.stderr[-2000:]
    assert (tmp_path / "x" / "summary.json").is_file()
