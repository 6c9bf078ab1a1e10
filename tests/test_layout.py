"""The project's shape: core/ never imports Qt or pyvista; the launcher says what is missing."""

from __future__ import annotations

import ast
import subprocess
import sys

from conftest import REPO

FORBIDDEN = {"PySide6", "pyvista", "pyvistaqt", "qtpy", "PyQt5", "PyQt6"}


def _imported_roots(path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    roots = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            roots.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            roots.add(node.module.split(".")[0])
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) in {
            "import_module",
            "__import__",
        }:
            if node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str):
                roots.add(node.args[0].value.split(".")[0])
    return roots


def test_core_never_imports_qt_or_pyvista():
    files = sorted((REPO / "core").rglob("*.py"))
    assert files, "core/ has no modules"
    offenders = {str(f.relative_to(REPO)): sorted(_imported_roots(f) & FORBIDDEN) for f in files}
    offenders = {k: v for k, v in offenders.items() if v}
    assert not offenders, f"core/ must stay free of Qt and pyvista: {offenders}"


def test_core_never_imports_app():
    offenders = [str(f.relative_to(REPO)) for f in (REPO / "core").rglob("*.py") if "app" in _imported_roots(f)]
    assert not offenders, f"imports go app -> core, never back: {offenders}"


def test_import_check_catches_a_qt_import(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("import os\nfrom PySide6.QtWidgets import QWidget\n")
    assert _imported_roots(bad) & FORBIDDEN == {"PySide6"}


def test_importing_core_pulls_in_no_qt():
    code = (
        "import sys, core, core.shapes, core.sketch, core.cli\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
        f"{sorted(FORBIDDEN)!r})\n"
        "print(','.join(bad)); sys.exit(1 if bad else 0)"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True)
    assert out.returncode == 0, f"importing core loaded {out.stdout.strip()} {out.stderr[-500:]}"


def test_top_level_layout():
    for name in ("pyproject.toml", "README.md", "app", "core", "resources", "tests", ".ci/run"):
        assert (REPO / name).exists(), f"missing {name}"
