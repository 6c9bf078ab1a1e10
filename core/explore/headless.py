"""``clipxplore explore``: one exploration from the command line, written to a folder.

Writes the input and result meshes (OBJ and GLB), the sketches used (PNG), candidate
meshes and ``summary.json`` (α values, timings, co-optimization loss, the direction's
norm, per-candidate sketch similarity, confidence).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import trimesh

from core.errors import ExploreError
from core.explore.contract import DirectionSpec, Mode, StartResult
from core.explore.explorer import Explorer, load_explorer
from core.shapes import Shape, generate
from core.shapes.mesh import export_mesh, load_mesh


def parse_shape(spec: str, category: str, up: str = "auto") -> Shape | trimesh.Trimesh:
    """``seed:123`` (a procedural shape) or a mesh path."""
    if spec.startswith("seed:"):
        try:
            seed = int(spec[5:])
        except ValueError:
            raise ExploreError(f"--shape {spec!r}: a seed is a whole number, e.g. seed:123") from None
        return generate(category, seed)
    return load_mesh(spec, up=up)


def read_sketch(path: str | Path) -> np.ndarray:
    path = Path(path)
    if not path.is_file():
        raise ExploreError(f"no sketch file at {path}")
    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise ExploreError(f"{path.name} is not an image OpenCV can read (PNG or JPEG)")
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


def _write_mesh(mesh: trimesh.Trimesh, folder: Path, stem: str) -> list[str]:
    names = []
    for ext in ("obj", "glb"):
        export_mesh(mesh, folder / f"{stem}.{ext}")
        names.append(f"{stem}.{ext}")
    return names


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
) -> dict[str, Any]:
    options: tuple[tuple[Mode, list[str] | None], ...] = (("attribute", attribute), ("text", text), ("sketch", sketch))
    given = [(m, v) for m, v in options if v]
    if len(given) != 1:
        raise ExploreError("give exactly one of --attribute, --text or --sketch")
    mode, args = given[0]
    if auto_alpha and mode != "sketch":
        raise ExploreError("--auto-alpha needs --sketch (it compares candidates' sketches with the edited one)")
    if mode == "text" and not all(a.strip() for a in args):
        raise ExploreError('a description is empty: type a few words, e.g. "a chair with armrests"')
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    ex = load_explorer(category, vl)
    obj = parse_shape(shape, category, up)
    timings = {"load_s": time.perf_counter() - t0}
    start = ex.start(obj)
    timings["start_s"] = start.seconds
    files = _write_mesh(start.input_mesh, out, "input") + _write_mesh(
        ex.decode(start.clip_code_opt, resolution), out, "reconstruction"
    )
    cv2.imwrite(str(out / "sketch.png"), start.sketch)
    files.append("sketch.png")
    edited = None
    calibration = None
    base = start  # the start the direction is taken from
    if mode == "attribute":
        weights = attribute_weights(ex, start, args)
        spec = DirectionSpec("attribute", weights=weights)
        calibration = {
            a: dict(zip(("basis", "gain"), ex.attribute_calibration(a, w > 0), strict=True)) for a, w in weights.items()
        }
    elif mode == "text":
        if len(args) not in (1, 2):
            raise ExploreError("--text takes the target description, or the input and target descriptions")
        spec = DirectionSpec("text", target=args[-1], source=args[0] if len(args) == 2 else "")
    else:
        if len(args) not in (1, 2):
            raise ExploreError("--sketch takes the edited sketch, or the input and edited sketches")
        edited = read_sketch(args[-1])
        if len(args) == 2:
            base = _with_sketch(ex, start, read_sketch(args[0]))
        spec = DirectionSpec("sketch", sketch=edited)
    direction = ex.direction(spec, base)
    if edited is not None:
        cv2.imwrite(str(out / "edited.png"), edited)
        files.append("edited.png")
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
    if auto_alpha and edited is not None:  # --auto-alpha comes with --sketch (checked above)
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
        (out / "candidates").mkdir(exist_ok=True)
        rows = []
        target = ex.vl.encode_images(edited)[0] if edited is not None else None
        for i, c in enumerate(cands):
            stem = f"candidates/candidate_{i:02d}_alpha{c.alpha:.3f}"
            export_mesh(c.mesh, out / f"{stem}.obj")
            row = {"alpha": c.alpha, "mesh": f"{stem}.obj"}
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
    files += _write_mesh(result, out, "result")
    cv2.imwrite(str(out / "result_sketch.png"), ex.render_sketch(result))
    files.append("result_sketch.png")
    summary.update({"alpha": alpha, "timings": {k: round(v, 4) for k, v in timings.items()}, "files": files})
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def _with_sketch(ex: Explorer, start: StartResult, sketch: np.ndarray) -> StartResult:
    """The start with I replaced by a user-given input sketch (for --sketch IN EDITED)."""
    import dataclasses

    return dataclasses.replace(start, sketch=sketch, clip_code=ex.vl.encode_images(sketch)[0])
