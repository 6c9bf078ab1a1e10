"""The project's shape: the import contract holds (import-linter), core loads no Qt, the models ship."""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from conftest import REPO

FORBIDDEN = {"PySide6", "pyvista", "pyvistaqt", "qtpy", "PyQt5", "PyQt6", "vtkmodules"}
LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")

needs_import_linter = pytest.mark.skipif(not LINT_IMPORTS.exists(), reason="import-linter is in the lint extra")


@needs_import_linter
def test_import_contract_holds():
    out = subprocess.run([str(LINT_IMPORTS), "--no-cache"], cwd=REPO, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-1000:]
    assert "1 kept, 0 broken" in out.stdout


@needs_import_linter
def test_import_contract_catches_a_qt_import_in_core(tmp_path):
    """The project's own contract, run on a copy of core/ with one Qt import added, breaks."""
    shutil.copytree(REPO / "core", tmp_path / "core", ignore=shutil.ignore_patterns("__pycache__"))
    (tmp_path / "app").mkdir()
    (tmp_path / "app" / "__init__.py").write_text("")
    leak = "def f():\n    from PySide6.QtWidgets import QWidget\n    return QWidget\n"
    (tmp_path / "core" / "shapes" / "leak.py").write_text(leak)
    shutil.copy(REPO / "pyproject.toml", tmp_path / "pyproject.toml")
    out = subprocess.run(
        [str(LINT_IMPORTS), "--no-cache"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(tmp_path)},
    )
    assert out.returncode != 0
    assert "core.shapes.leak -> PySide6" in out.stdout


def test_importing_core_pulls_in_no_qt():
    code = textwrap.dedent(f"""
        import sys, core, core.shapes, core.sketch, core.cli, core.explore
        bad = sorted(m for m in sys.modules if m.split('.')[0] in {sorted(FORBIDDEN)!r})
        print(','.join(bad)); sys.exit(1 if bad else 0)
    """)
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True)
    assert out.returncode == 0, f"importing core loaded {out.stdout.strip()} {out.stderr[-500:]}"


def test_shipped_models_are_found_through_the_resources_package():
    from core.resources import RESOURCES, resources_dir

    assert resources_dir() == RESOURCES
    for category in ("chair", "table", "airplane", "car"):
        assert (RESOURCES / "bundles" / category / "manifest.json").is_file()
        assert (RESOURCES / "shape_space" / category / "manifest.json").is_file()
    assert (RESOURCES / "vl" / "embedded" / "manifest.json").is_file()


def test_top_level_layout():
    for name in ("pyproject.toml", "README.md", "app", "core", "resources", "tests", ".ci/run"):
        assert (REPO / name).exists(), f"missing {name}"
