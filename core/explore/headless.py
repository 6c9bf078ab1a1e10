"""``clipxplore explore``: one exploration from the command line, written to a folder.

Writes the input and result meshes (OBJ and GLB), the sketches used (PNG), candidate
meshes and ``summary.json`` (α values, timings, co-optimization loss, the direction's
norm, per-candidate sketch similarity, confidence).

Every number, text and path the user gave is checked first (:func:`check_request`), before
the engine is loaded; the folder appears whole or not at all (:mod:`core.explore.output`).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import cv2
import numpy as np
import trimesh

from core.errors import ClipXploreError, ExploreError
from core.explore.config import DEFAULT_CONFIG
from core.explore.contract import DirectionSpec, Mode, StartResult
from core.explore.output import OutputFolder, check_out, write_file
from core.shapes import CATEGORIES, Shape, generate
from core.shapes.mesh import UP_CHOICES, file_transform, load_mesh
from core.sketch.image_io import read_sketch_file
from core.vl.base import clean_text

if TYPE_CHECKING:
    from core.explore.explorer import Explorer

# Each candidate is decoded at the export resolution (129³, 0.2-0.5 s and about 5 MB of meshes
# each here) and, in sketch mode, rendered and encoded; 64 is also what the app's candidate
# strip and its sessions hold. More would take minutes and gigabytes for a strip no one reads.
MAX_CANDIDATES = 64
MAX_SEED = 2**63 - 1


@dataclass(frozen=True)
class Request:
    """An exploration request whose every part was checked (nothing loaded or written yet)."""

    mode: Mode
    args: list[str]
    alpha: float | None
    candidates: int | None
    auto_alpha: bool


def check_request(
    category: str,
    shape: str,
    out: Path,
    *,
    attribute: list[str] | None = None,
    text: list[str] | None = None,
    sketch: list[str] | None = None,
    alpha: float | None = None,
    candidates: int | None = None,
    auto_alpha: bool = False,
    up: str = "auto",
    force: bool = False,
) -> Request:
    """Check what the user gave, with the allowed range in each message; cheap (nothing is loaded)."""
    if category not in CATEGORIES:
        raise ExploreError(f"unknown category {category!r}: choose one of {', '.join(CATEGORIES)}")
    if up not in UP_CHOICES:
        raise ExploreError(f"unknown up axis {up!r}: choose one of {', '.join(UP_CHOICES)}")
    options: tuple[tuple[Mode, list[str] | None], ...] = (("attribute", attribute), ("text", text), ("sketch", sketch))
    given = [(m, v) for m, v in options if v is not None]
    if len(given) != 1 or not given[0][1]:
        raise ExploreError("give exactly one of --attribute, --text or --sketch, with its value")
    mode, args = given[0]
    if auto_alpha and mode != "sketch":
        raise ExploreError("--auto-alpha needs --sketch (it compares candidates' sketches with the edited one)")
    if mode == "text":
        if len(args) not in (1, 2):
            raise ExploreError("--text takes the target description, or the input and target descriptions")
        if not all(clean_text(a) for a in args):
            raise ExploreError('a description is empty: type a few words, e.g. "a chair with armrests"')
    elif mode == "sketch" and len(args) not in (1, 2):
        raise ExploreError("--sketch takes the edited sketch, or the input and edited sketches")
    elif mode == "attribute" and not all(a.lstrip("+-") for a in args):
        raise ExploreError("an attribute name is empty: e.g. --attribute armrests (or +armrests, -armrests)")
    if candidates is not None and not 1 <= candidates <= MAX_CANDIDATES:
        raise ExploreError(
            f"--candidates {candidates}: give 1 to {MAX_CANDIDATES} (each is decoded at export resolution and written "
            f"as a mesh; {MAX_CANDIDATES} is what the app's candidate strip holds)"
        )
    if alpha is not None:
        lo, hi = dict(DEFAULT_CONFIG.alpha_ranges)[mode]
        if not math.isfinite(alpha):
            raise ExploreError(f"--alpha {alpha}: give a number from {lo:g} to {hi:g} ({mode} mode)")
        if not lo <= alpha <= hi and not (force and abs(alpha) <= 10 * max(abs(lo), abs(hi))):
            raise ExploreError(
                f"--alpha {alpha:g} is outside the trained range of {mode} mode ({lo:g} to {hi:g}); "
                f"add --force to go up to ±{10 * max(abs(lo), abs(hi)):g} anyway"
            )
    shape_seed(shape)  # a bad seed:N is refused here, before any work
    check_out(Path(out))
    return Request(mode, list(args), alpha, candidates, auto_alpha)


def shape_seed(spec: str) -> int | None:
    """The seed of ``seed:123``, checked (0 to ``MAX_SEED``); None for a mesh path."""
    if not spec.startswith("seed:"):
        return None
    try:
        seed = int(spec[5:])
    except ValueError:
        raise ExploreError(f"--shape {spec!r}: a seed is a whole number, e.g. seed:123") from None
    if not 0 <= seed <= MAX_SEED:
        raise ExploreError(f"--shape {spec!r}: a seed is from 0 to {MAX_SEED}")
    return seed


def parse_shape(spec: str, category: str, up: str = "auto") -> Shape | trimesh.Trimesh:
    """``seed:123`` (a procedural shape) or a mesh path."""
    seed = shape_seed(spec)
    return generate(category, seed) if seed is not None else load_mesh(spec, up=up)


def read_sketch(path: str | Path) -> np.ndarray:
    """A sketch file as the engine reads it: (256, 256) uint8, alpha laid on white paper, padded square."""
    try:
        img = read_sketch_file(path)
    except ClipXploreError as exc:
        raise ExploreError(str(exc)) from None
    h, w = img.shape
    if h != w:
        side = max(h, w)
        pad = np.full((side, side), 255, np.uint8)
        pad[(side - h) // 2 : (side - h) // 2 + h, (side - w) // 2 : (side - w) // 2 + w] = img
        img = pad
    return cv2.resize(img, (256, 256), interpolation=cv2.INTER_AREA) if img.shape[0] != 256 else img


def attribute_weights(ex: Explorer, start: StartResult, names: list[str]) -> dict[str, float]:
    """``armrests`` toggles (adds when absent, removes when present); ``+armrests``/``-armrests`` force it."""
    out = {}
    for n in names:
        sign = None
        if n[:1] in "+-":
            sign, n = (1.0 if n[0] == "+" else -1.0), n[1:]
        if n not in ex.attributes:
            raise ExploreError(f"{ex.category}s have no attribute {n!r}: choose one of {', '.join(ex.attributes)}")
        out[n] = sign if sign is not None else (-1.0 if start.present.get(n) else 1.0)
    return out


def _mesh_bytes(mesh: trimesh.Trimesh, ext: str) -> bytes:
    data = mesh.export(file_type=ext)
    return data.encode() if isinstance(data, str) else bytes(data)


def _png_bytes(image: np.ndarray, name: str) -> bytes:
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(image, dtype=np.uint8))
    if not ok:
        raise ExploreError(f"{name} could not be encoded as PNG")
    return bytes(buf.tobytes())


class _Writer:
    """Writes the run's files into the partial folder and lists them (every write checked)."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.files: list[str] = []
        self.to_file: np.ndarray | None = None  # meshes go back to the input file's frame and units

    def put(self, name: str, data: bytes) -> None:
        path = self.folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        write_file(path, data)
        self.files.append(name)

    def mesh(self, mesh: trimesh.Trimesh, stem: str, exts: tuple[str, ...] = ("obj", "glb")) -> None:
        if self.to_file is not None:
            mesh = mesh.copy()
            mesh.apply_transform(self.to_file)
        for ext in exts:
            self.put(f"{stem}.{ext}", _mesh_bytes(mesh, ext))

    def png(self, image: np.ndarray, name: str) -> None:
        self.put(name, _png_bytes(image, name))


def run_explore(
    category: str,
    shape: str,
    out: Path,
    *,
    attribute: list[str] | None = None,
    text: list[str] | None = None,
    sketch: list[str] | None = None,
    alpha: float | None = None,
    candidates: int | None = None,
    auto_alpha: bool = False,
    vl: str = "embedded",
    up: str = "auto",
    resolution: str = "final",
    force: bool = False,
    whole_shape: bool = False,
    file_units: bool = False,
) -> dict[str, Any]:
    """Check the request, load the shape and sketches, then explore into a partial folder moved into place at the end.

    ``file_units``: a mesh file's meshes are written in that file's own axes, position and size
    (:func:`core.shapes.mesh.file_transform`), not in the model's unit cube."""
    out = Path(out)
    req = check_request(
        category,
        shape,
        out,
        attribute=attribute,
        text=text,
        sketch=sketch,
        alpha=alpha,
        candidates=candidates,
        auto_alpha=auto_alpha,
        up=up,
        force=force,
    )
    mode, args, alpha = req.mode, req.args, req.alpha
    sketches = [read_sketch(a) for a in args] if mode == "sketch" else []
    t0 = time.perf_counter()
    obj = parse_shape(shape, category, up)
    target = OutputFolder(out)
    with target as folder:  # the lock and the partial folder; removed unless committed
        from core.explore.explorer import load_explorer

        ex = load_explorer(category, vl)
        ex.whole_shape = whole_shape
        timings = {"load_s": time.perf_counter() - t0}
        writer = _Writer(folder)
        summary = _explore(ex, obj, req, sketches, writer, timings, resolution, category, shape, up, file_units)
        written = [*summary["files"], "summary.json"]
        summary["files"] = written
        write_file(folder / "summary.json", json.dumps(summary, indent=2).encode())
        target.commit()
    return summary


def _explore(
    ex: Explorer,
    obj: Shape | trimesh.Trimesh,
    req: Request,
    sketches: list[np.ndarray],
    w: _Writer,
    timings: dict[str, float],
    resolution: Any,
    category: str,
    shape: str,
    up: str,
    file_units: bool = False,
) -> dict[str, Any]:
    mode, args, alpha, candidates = req.mode, req.args, req.alpha, req.candidates
    start = ex.start(obj)
    timings["start_s"] = start.seconds
    w.to_file = file_transform(start.input_mesh) if file_units else None
    w.mesh(start.input_mesh, "input")
    w.mesh(ex.decode(start.clip_code_opt, resolution), "reconstruction")
    w.png(start.sketch, "sketch.png")
    edited = None
    calibration = None
    base = start  # the start the direction is taken from
    if mode == "attribute":
        weights = attribute_weights(ex, start, args)
        spec = DirectionSpec("attribute", weights=weights)
        calibration = {
            a: dict(zip(("basis", "gain"), ex.attribute_calibration(a, wt > 0), strict=True)) for a, wt in weights.items()
        }
    elif mode == "text":
        spec = DirectionSpec("text", target=args[-1], source=args[0] if len(args) == 2 else "")
    else:
        edited = sketches[-1]
        if len(sketches) == 2:
            base = _with_sketch(ex, start, sketches[0])
        spec = DirectionSpec("sketch", sketch=edited)
    direction = ex.direction(spec, base)
    if edited is not None:
        w.png(edited, "edited.png")
    summary: dict[str, Any] = {
        "category": category,
        "shape": shape,
        "mode": mode,
        "direction": {"label": direction.label, "norm": direction.norm},
        "vl": ex.vl.describe(),
        "alpha_range": list(ex.alpha_range(mode)),
        "co_optimization": {
            "iterations": start.iterations,
            "loss_first": start.loss_curve[0],
            "loss_last": start.loss_curve[-1],
            "loss_curve": start.loss_curve[:: max(1, len(start.loss_curve) // 50)],
        },
        "present": start.present,
        "description": start.description,
        "confidence": start.confidence.to_json() if start.confidence is not None else None,
        "fit": start.fit,
    }
    if calibration is not None:  # what a unit of α means for each attribute: its basis and gain (docs/explore.md)
        summary["direction"]["calibration"] = calibration
    if mode == "sketch":  # a local edit changes the share of the shape space's cube seen through the changed strokes
        summary["direction"].update(local=direction.region is not None, region_fraction=direction.region_fraction)
    if isinstance(obj, trimesh.Trimesh):  # a mesh file, not seed:N
        summary["orientation"] = {"up": obj.metadata.get("up", up), "up_asked": up, "quarter_turns": start.turns}
    t1 = time.perf_counter()
    if req.auto_alpha and edited is not None:  # --auto-alpha comes with --sketch (checked first)
        auto = ex.auto_alpha(start, direction, edited, n=candidates or 16)
        summary["auto_alpha"] = {
            "alpha": auto.alpha,
            "index": auto.index,
            "measure": auto.measure,
            "candidates": [
                {"alpha": c.alpha, "similarity": s, "drawing_distance_px": dd if np.isfinite(dd) else None}
                for c, s, dd in zip(auto.candidates, auto.similarities, auto.distances, strict=True)
            ],
        }
        alpha = auto.alpha
    elif candidates:
        cands = ex.candidates(start, direction, candidates, resolution)
        rows = []
        target = ex.vl.encode_images(edited)[0] if edited is not None else None
        for i, c in enumerate(cands):
            stem = f"candidates/candidate_{i:02d}_alpha{c.alpha:.3f}"
            w.mesh(c.mesh, stem, ("obj",))
            row: dict[str, Any] = {"alpha": c.alpha, "mesh": f"{stem}.obj"}
            if target is not None and len(c.mesh.faces):
                row["similarity"] = float(ex.vl.encode_images(ex.render_sketch(c.mesh))[0] @ target)
            rows.append(row)
        summary["candidates"] = rows
        alpha = alpha if alpha is not None else cands[len(cands) // 2].alpha
    timings["candidates_s"] = time.perf_counter() - t1
    alpha = ex.default_alpha(mode) if alpha is None else float(alpha)
    t2 = time.perf_counter()
    result = ex.mesh_at(start, direction, alpha, resolution)
    timings["result_s"] = time.perf_counter() - t2
    if len(result.faces) == 0:
        raise ExploreError(f"α = {alpha:g} leads outside the shape space (empty shape): try a smaller α")
    w.mesh(result, "result")
    w.png(ex.render_sketch(result), "result_sketch.png")
    summary["result"] = {  # the input with the change composed on it, or the paper's whole decode (--whole-shape)
        "whole_shape": ex.whole_shape,
        "changed_share": result.metadata.get("changed"),
        "pieces_dropped": result.metadata.get("pieces_dropped"),
    }
    summary["units"] = "file" if w.to_file is not None else "unit cube"  # of every mesh written
    summary.update({"alpha": alpha, "timings": {k: round(v, 4) for k, v in timings.items()}, "files": w.files})
    return summary


def _with_sketch(ex: Explorer, start: StartResult, sketch: np.ndarray) -> StartResult:
    """The start with I replaced by a user-given input sketch (for --sketch IN EDITED)."""
    import dataclasses

    return dataclasses.replace(start, sketch=sketch, clip_code=ex.vl.encode_images(sketch)[0])
