#!/usr/bin/env python
"""Scrubbing α (core.explore.scrub): a blended frame against the exact decode, and their costs.

For each category, on ``--shapes`` demo shapes, three directions each: adding an attribute
the shape lacks, removing one it has, and a sketch edit (the rendered sketch of the shape with
an attribute toggled). The exact grids are decoded on a fine lattice over the mode's α range
(every ``min(--spacings) / 2``); for each spacing s, the blend of the grids at α and α + s is
compared with the exact grid at α + s/2, halfway, where a blend is farthest from the decode:

- ``iou``: IoU of the inside (whole 65³ grid), ``iou_changed``: the same within the voxels the
  trajectory changes at either end (w > 0 of the composition; the rest is the input, equal);
- ``chamfer``: Chamfer-L1 between the blended and the exact meshes (core.shape_space.metrics);
- the share of midpoints whose blend has as many pieces as the exact decode;
- ``nearest_frame_iou`` (the smallest spacing): the app shows the frame meshed ahead nearest the
  hand (core.explore.scrub.FrameLattice, FRAME_STEPS a lattice step): the blend at a midpoint
  against the exact grid half a frame step away, the farthest a hand's α is from its frame.

Timings (medians, the same run, one torch thread): the exact preview grid (``grid_at``), the
blend and marching cubes of a frame. JSON to stdout and ``--json``.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench/bench_scrub.py [--shapes 6] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch
from scipy import ndimage

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from core.explore import DirectionSpec, load_explorer  # noqa: E402
from core.explore.scrub import FRAME_STEPS, blend_grids, lattice  # noqa: E402
from core.shape_space.metrics import chamfer_l1, iou  # noqa: E402
from core.shapes import CATEGORIES, toggle  # noqa: E402
from core.shapes.mesh import grid_mesh_with_normals  # noqa: E402
from core.sketch import render_sketch  # noqa: E402


def _pieces(grid: np.ndarray) -> int:
    return int(ndimage.label(grid < 0)[1])


def _directions(ex, shape, start, k: int) -> list[tuple[str, DirectionSpec]]:
    attrs = list(ex.attributes)
    have = [a for a in attrs if shape.attributes.get(a)]
    lack = [a for a in attrs if not shape.attributes.get(a)]
    out = []
    if lack:
        a = lack[k % len(lack)]
        out.append((f"+{a}", DirectionSpec("attribute", weights={a: 1.0})))
    if have:
        a = have[k % len(have)]
        out.append((f"-{a}", DirectionSpec("attribute", weights={a: -1.0})))
    a = attrs[k % len(attrs)]
    edited = render_sketch(toggle(shape, a), category=ex.category)
    out.append((f"sketch {a}", DirectionSpec("sketch", sketch=edited)))
    return out


def measure_case(ex, start, direction, spacings: list[float], timings: dict) -> dict[float, list[dict]]:
    lo, hi = ex.alpha_range(direction.mode)
    if direction.mode != "attribute":
        lo = 0.0
    fine = min(spacings) / 2
    alphas = lattice(lo, hi, fine)
    grids = {}
    for a in alphas:
        t = time.perf_counter()
        grids[round(float(a), 9)] = ex.grid_at(start, direction, float(a), "preview")
        timings["exact_grid_ms"].append(1000 * (time.perf_counter() - t))
    weighed = np.zeros(grids[round(float(alphas[0]), 9)].shape, bool)
    for end in (lo, hi):
        if end != 0.0:
            weighed |= ex.result_at(start, direction, float(end), "preview")[1]["weights"] > 0
    out: dict[float, list[dict]] = {s: [] for s in spacings}
    for s in spacings:
        step = round(s / fine)
        for i in range(0, len(alphas) - step, step):
            a0, mid, a1 = (round(float(alphas[j]), 9) for j in (i, i + step // 2, i + step))
            t = time.perf_counter()
            blended = blend_grids(grids[a0], grids[a1], 0.5)
            t_blend = time.perf_counter()
            mesh_b = grid_mesh_with_normals(blended)
            timings["blend_ms"].append(1000 * (t_blend - t))
            timings["mesh_ms"].append(1000 * (time.perf_counter() - t_blend))
            exact = grids[mid]
            changed = (grids[a0] < 0) != (grids[a1] < 0)
            changed |= (exact < 0) != (grids[a0] < 0)
            changed |= weighed
            row = {
                "iou": iou(blended, exact),
                "iou_changed": iou(blended, exact, changed) if changed.any() else 1.0,
                "same_pieces": _pieces(blended) == _pieces(exact),
            }
            if s == min(spacings):  # the frame meshed ahead at this midpoint, the hand half a frame step off
                hand = float(alphas[i + step // 2]) + s / FRAME_STEPS / 2
                row["iou_nearest_frame"] = iou(blended, ex.grid_at(start, direction, hand, "preview"))
            mesh_e = grid_mesh_with_normals(exact)
            row["chamfer"] = chamfer_l1(mesh_b, mesh_e) if len(mesh_b.faces) and len(mesh_e.faces) else float("nan")
            out[s].append(row)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--shapes", type=int, default=6)
    parser.add_argument("--spacings", type=float, nargs="+", default=[0.0625, 0.125, 0.25])
    parser.add_argument("--categories", nargs="+", default=list(CATEGORIES))
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    torch.set_num_threads(1)
    result: dict = {"spacings": args.spacings, "categories": {}}
    timings: dict[str, list[float]] = {"exact_grid_ms": [], "blend_ms": [], "mesh_ms": []}
    for category in args.categories:
        ex = load_explorer(category, vl="embedded")
        rows: dict[float, list[dict]] = {s: [] for s in args.spacings}
        for k, shape in enumerate(ex.demo_shapes(args.shapes)):
            start = ex.start(shape)
            for _label, spec in _directions(ex, shape, start, k):
                direction = ex.direction(spec, start)
                for s, found in measure_case(ex, start, direction, args.spacings, timings).items():
                    rows[s].extend(found)
        summary = {}
        for s, found in rows.items():
            chamfers = [r["chamfer"] for r in found if np.isfinite(r["chamfer"])]
            summary[str(s)] = {
                "midpoints": len(found),
                "iou_mean": round(float(np.mean([r["iou"] for r in found])), 4),
                "iou_min": round(float(np.min([r["iou"] for r in found])), 4),
                "iou_changed_mean": round(float(np.mean([r["iou_changed"] for r in found])), 4),
                "chamfer_mean": round(float(np.mean(chamfers)), 5) if chamfers else None,
                "same_pieces": round(float(np.mean([r["same_pieces"] for r in found])), 3),
            }
            nearest = [r["iou_nearest_frame"] for r in found if "iou_nearest_frame" in r]
            if nearest:
                summary[str(s)]["nearest_frame_iou_mean"] = round(float(np.mean(nearest)), 4)
                summary[str(s)]["nearest_frame_iou_min"] = round(float(np.min(nearest)), 4)
        result["categories"][category] = summary
        print(category, json.dumps(summary), file=sys.stderr, flush=True)
    result["timings_ms"] = {k: round(statistics.median(v), 2) for k, v in timings.items() if v}
    result["frame_over_exact"] = round(
        (result["timings_ms"]["blend_ms"] + result["timings_ms"]["mesh_ms"]) / result["timings_ms"]["exact_grid_ms"], 3
    )
    text = json.dumps(result, indent=2)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
