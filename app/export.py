"""Exports: the current shape as OBJ/PLY/STL/GLB and the edited sketch as PNG, written atomically."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

from app.errors import UserError
from app.files import atomic_target, atomic_write_bytes
from core.shapes.mesh import export_mesh

MESH_EXPORT_FORMATS = ("obj", "ply", "stl", "glb")
MESH_EXPORT_NAMES = ("Wavefront OBJ", "Stanford PLY", "STL", "glTF binary")
MESH_EXPORT_FILTER = ";;".join(f"{name} (*.{ext})" for ext, name in zip(MESH_EXPORT_FORMATS, MESH_EXPORT_NAMES, strict=True))
SKETCH_EXPORT_FILTER = "PNG image (*.png)"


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


def export_sketch(sketch: np.ndarray, path: str | os.PathLike) -> Path:
    """Write a grey sketch as a PNG file."""
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise UserError(f"cannot save the sketch as {path.name}: choose a .png file name")
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(sketch, dtype=np.uint8))
    if not ok:
        raise UserError("the sketch could not be encoded as PNG")
    return atomic_write_bytes(path, buf.tobytes())
