"""Exports: the current shape as OBJ/PLY/STL/GLB and the edited sketch as PNG or SVG, written atomically."""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from app.errors import UserError
from app.files import atomic_target, atomic_write_bytes
from core.shapes.mesh import export_mesh
from core.sketch.vector import sketch_svg

MESH_EXPORT_FORMATS = ("obj", "ply", "stl", "glb")
MESH_EXPORT_NAMES = ("Wavefront OBJ", "Stanford PLY", "STL", "glTF binary")
MESH_EXPORT_FILTER = ";;".join(f"{name} (*.{ext})" for ext, name in zip(MESH_EXPORT_FORMATS, MESH_EXPORT_NAMES, strict=True))
SKETCH_EXPORT_FORMATS = ("png", "svg")
SKETCH_EXPORT_FILTER = "PNG image (*.png);;SVG drawing (*.svg)"
SKETCH_EXPORT_PX = 1024  # an exported sketch's side: the input rendered again at this size, the strokes replayed


def with_suffix_from_filter(path: str, selected_filter: str, default: str) -> Path:
    """Add the extension of the chosen file-dialog filter when the user typed none."""
    p = Path(path)
    if p.suffix:
        return p
    ext = default
    if "(*." in selected_filter:
        ext = selected_filter.split("(*.", 1)[1].split(")", 1)[0]
    return p.with_suffix(f".{ext}")


def export_shape(mesh, path: str | os.PathLike) -> Path:
    """Write ``mesh`` (trimesh) to ``path``, format from the extension; never a half-written file."""
    path = Path(path)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in MESH_EXPORT_FORMATS:
        raise UserError(f"cannot export {path.name}: choose a .obj, .ply, .stl or .glb file name")
    if mesh is None or len(mesh.faces) == 0:
        raise UserError("there is no shape to export yet: explore a shape first")
    with atomic_target(path) as tmp:
        export_mesh(mesh, tmp)
    return path


def check_sketch_path(path: str | os.PathLike) -> Path:
    """The sketch export's file name, refused at once when its format is not one the export writes."""
    path = Path(path)
    if path.suffix.lower().lstrip(".") not in SKETCH_EXPORT_FORMATS:
        raise UserError(f"cannot save the sketch as {path.name}: choose a .png or .svg file name")
    return path


def export_sketch(sketch: np.ndarray, path: str | os.PathLike) -> Path:
    """Write a grey sketch as a PNG image or an SVG drawing (its ink traced), from the extension."""
    path = check_sketch_path(path)
    if path.suffix.lower() == ".svg":
        return atomic_write_bytes(path, sketch_svg(np.asarray(sketch, dtype=np.uint8)).encode("utf-8"))
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(sketch, dtype=np.uint8))
    if not ok:
        raise UserError("the sketch could not be encoded as PNG")
    return atomic_write_bytes(path, buf.tobytes())


NAME_WORDS = 6  # at most this many words of a text prompt in a suggested file name


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")


def suggested_name(category: str, source: Mapping[str, Any], spec: Any, alpha: float, suffix: str = "obj") -> str:
    """A file name that says what is exported: the input, the edit and its α
    ("chair-seed7-armrests-a1.25.obj", "ivar_0668-a-tall-back-a0.80.obj", "car-seed3.obj")."""
    if source.get("kind") == "mesh":
        base = _slug(Path(str(source.get("path", category))).stem) or category
    else:
        seed = (source.get("shape") or {}).get("seed")
        base = f"{category}-seed{seed}" if seed is not None else category
    edit = ""
    if spec is not None:
        if spec.mode == "attribute":
            edit = "-".join(_slug(a) for a, w in spec.weights.items() if w)
        elif spec.mode == "text":
            edit = "-".join(_slug(spec.target).split("-")[:NAME_WORDS])
        else:
            edit = "sketch"
    parts = [base] + ([edit, f"a{alpha:.2f}"] if edit else [])
    return "-".join(p for p in parts if p) + f".{suffix}"
