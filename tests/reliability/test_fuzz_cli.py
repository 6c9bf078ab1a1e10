"""``clipxplore explore`` with machine-made command lines: numbers, texts and paths of every kind.

``core.cli.main`` runs in-process on generated argv against the stand-in engine
(tests/explore/fake_explorer.py: instant, no co-optimization), so every check, read and write
of the command runs for real. Every case must end with exit 0 (and a complete folder) or exit
2 with one line naming the command (argparse's own usage errors also exit 2), never a
traceback; a refused run leaves no folder behind.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np
import pytest
from fuzz_support import OUTCOMES, fuzz, fuzz_case_summary, record, time_cap  # noqa: F401
from hypothesis import given
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "explore"))
from fake_explorer import ATTRIBUTES, install

from core.cli import main

TEXT = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=40) | st.just("\udcff")
NUMBER = st.one_of(
    st.floats(-3, 3).map(repr),
    st.integers(-3, 80).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-(10**30), 10**30).map(str),
    st.sampled_from(["nan", "-inf", "1e30", "1e-320", "0x10", "1_000", "", " 1", "--1"]),
    TEXT,
)


@pytest.fixture(scope="module")
def world():
    root = Path(tempfile.mkdtemp(prefix="fuzz-cli-"))
    good = np.full((200, 300), 255, np.uint8)
    cv2.line(good, (20, 20), (280, 180), 0, 4)
    cv2.imwrite(str(root / "good.png"), good)
    rgba = np.zeros((128, 128, 4), np.uint8)
    cv2.circle(rgba, (64, 64), 40, (0, 0, 0, 255), 3)
    cv2.imwrite(str(root / "rgba.png"), rgba)
    (root / "garbage.png").write_bytes(b"\x89PNG\r\n\x1a\n garbage")
    (root / "a_file").write_text("x")
    (root / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n")
    (root / "broken.obj").write_text("v 0 0 nan\nf 1 2 3\n")
    (root / "other").mkdir()
    (root / "other" / "notes.txt").write_text("keep")
    return root


@st.composite
def argvs(draw, root: Path, counter: itertools.count) -> tuple[list[str], Path | None]:
    argv = ["explore"]
    if draw(st.integers(0, 19)):
        argv += ["--category", draw(st.sampled_from(["chair", "table"]) if draw(st.integers(0, 9)) else TEXT)]
    shape = (
        "seed:1"
        if draw(st.booleans())
        else draw(
            st.sampled_from(["seed:1", "seed:-1", "seed:99999999999999999999999", "seed:x", "seed:", str(root / "tri.obj")])
            | st.sampled_from([str(root / "broken.obj"), str(root), str(root / "missing.ply"), str(root / "a_file")])
            | TEXT.map(lambda t: "seed:" + t)
            | TEXT
        )
    )
    if draw(st.integers(0, 19)):
        argv += ["--shape", shape]
    mode = draw(st.sampled_from(["attribute", "text", "sketch"] * 3 + ["none", "two"]))
    if mode in ("attribute", "two"):
        argv += [
            "--attribute",
            *draw(st.lists(st.sampled_from([*ATTRIBUTES, "+armrests", "-stretchers", "+"]) | TEXT, min_size=1, max_size=3)),
        ]
    if mode in ("text", "two"):
        argv += [
            "--text",
            *draw(st.lists(st.sampled_from(["a chair", "a chair with armrests", "   "]) | TEXT, min_size=1, max_size=3)),
        ]
    if mode == "sketch":
        names = ["good.png", "rgba.png", "garbage.png", "missing.png", "a_file", "other"]
        files = st.sampled_from([str(root / n) for n in names])
        argv += ["--sketch", *draw(st.lists(files if draw(st.integers(0, 4)) else TEXT, min_size=1, max_size=2))]
    for flag in ("--alpha", "--candidates"):
        if draw(st.integers(0, 2)) == 0:
            argv += [flag, draw(NUMBER)]
    for flag in ("--auto-alpha", "--force", "--json"):
        if draw(st.integers(0, 7)) == 0:
            argv.append(flag)
    if draw(st.integers(0, 7)) == 0:
        argv += ["--up", draw(st.sampled_from(["auto", "z", "-x", "w"]) | TEXT)]
    out: Path | None = None
    where = draw(st.sampled_from(["new", "new", "new", "file", "under file", "other files", "missing parent", "text", "long"]))
    if where == "new":
        out = root / f"out{next(counter)}"
    elif where == "file":
        out = root / "a_file"
    elif where == "under file":
        out = root / "a_file" / "sub"
    elif where == "other files":
        out = root / "other"
    elif where == "missing parent":
        out = root / "no" / "such" / "parent"
    elif where == "long":
        out = root / ("n" * 300)
    if where == "text":  # relative to the working folder, root / "other" (as the OS would resolve it)
        text = draw(TEXT)
        argv += ["--out", text]
        out = root / "other" / text
    elif draw(st.integers(0, 19)):
        argv += ["--out", str(out)]
    return argv, out


def _exists(path: Path | None) -> bool:
    try:
        return path is not None and path.exists()
    except OSError:  # a name too long for the file system
        return False


def test_explore_command_lines_never_end_in_a_traceback(world, monkeypatch):
    install(monkeypatch)
    monkeypatch.chdir(world / "other")  # relative --out and --shape texts land here, never in the checkout
    counter = itertools.count()

    @fuzz(300)
    @given(case=argvs(world, counter))
    def run(case):
        argv, out = case
        existed = _exists(out)
        err = io.StringIO()
        with time_cap(30, " ".join(argv)[:200]), contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                rc = main(argv)
            except SystemExit as exc:  # argparse: a usage error
                assert exc.code == 2, argv
                record("cli: explore argv", "usage error")
                return
        text = err.getvalue()
        assert "Traceback" not in text
        if rc == 0:
            assert out is not None and (out / "summary.json").is_file()
            record("cli: explore argv", "ran")
            return
        assert rc == 2, (argv, text)
        lines = text.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("clipxplore explore: "), (argv, text)
        if out is not None and not existed:
            assert not _exists(out), argv
        record("cli: explore argv", "refused")

    run()
    assert set(OUTCOMES["cli: explore argv"]) == {"ran", "refused", "usage error"}  # the generator reaches all three
    leftovers = [p.name for p in world.iterdir() if ".partial-" in p.name or ".old-" in p.name]
    assert leftovers == []
