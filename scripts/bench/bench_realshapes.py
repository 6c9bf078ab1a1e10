"""Real meshes no one here made: load, start and explore every file in ../shared/realshapes.

For each mesh (its category from its folder) this loads it with ``up="auto"`` (the guess
against the ground truth in tests/reliability/realshapes_up.json), starts the engine
(co-optimization: iterations, loss, time), measures the reconstruction IoU at 64³
(D_S(F(c̃)) and D_S(z̄) against the input's SDF grid), takes the confidence figure, runs
each mode (``core.bench.realshapes``, shared with tests/reliability/test_realshapes.py:
attribute: the first attribute toggled; text: "a <category> with <first attribute>";
sketch: the rendered sketch with its lower quarter erased and a bar drawn across it) at
the mode's default α and checks that the result mesh is not empty.
Errors are recorded per step, never raised. A few held-out procedural shapes and
shapes no category has (a sphere, a torus) are run the same way, as references for the
confidence figure. Writes docs/realshapes.md and docs/realshapes.json.

    .venv/bin/python scripts/bench/bench_realshapes.py [--folder ../shared/realshapes] [--limit N]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
import traceback
from pathlib import Path

import trimesh

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from core.bench.realshapes import run_modes  # noqa: E402
from core.explore import load_explorer  # noqa: E402
from core.shape_space.metrics import iou  # noqa: E402
from core.shapes import sdf_grid  # noqa: E402
from core.shapes.mesh import MeshSDFConfig, load_mesh, mesh_to_sdf_grid, normalise_mesh  # noqa: E402
from core.threads import torch_threads  # noqa: E402

FOLDER = REPO.parent / "shared" / "realshapes"
TRUTH = REPO / "tests" / "reliability" / "realshapes_up.json"
IOU_RESOLUTION = 65  # "IoU at 64³", as the shape space and the bundles report it
REFERENCE_DEMOS = 3  # held-out procedural shapes per category


def measure(ex, obj, record: dict) -> dict:
    """Start on ``obj`` and record the start, the fit at 64³, the confidence and the modes."""
    try:
        t0 = time.perf_counter()
        start = ex.start(obj)
        record["start_s"] = round(time.perf_counter() - t0, 3)
    except Exception as exc:
        record["error"] = f"start: {type(exc).__name__}: {exc}"
        record["traceback"] = traceback.format_exc(limit=3)
        return record
    if isinstance(obj, trimesh.Trimesh):
        truth = mesh_to_sdf_grid(start.input_mesh, MeshSDFConfig(resolution=IOU_RESOLUTION))
    else:
        truth = sdf_grid(obj, IOU_RESOLUTION)
    record.update(
        {
            "iterations": start.iterations,
            "loss_first": float(start.loss_curve[0]),
            "loss_last": float(start.loss_curve[-1]),
            "quarter_turns": start.turns,
            "turn_ious_32": start.fit.get("turn_ious", []),
            "iou_co_optimized": iou(ex.space.decode_grid(ex.map(start.clip_code_opt), IOU_RESOLUTION), truth),
            "iou_encoder": iou(ex.space.decode_grid(start.shape_code, IOU_RESOLUTION), truth),
            "fit_32": {k: v for k, v in start.fit.items() if k != "turn_ious"},
            "confidence": start.confidence.to_json(),
            "modes": run_modes(ex, start),
        }
    )
    return record


def run(folder: Path, limit: int | None) -> dict:
    truth = json.loads(TRUTH.read_text())["files"]
    files = sorted(p for p in folder.glob("*/*") if p.suffix.lower() in (".obj", ".ply", ".stl", ".off", ".glb"))[:limit]
    explorers, load_s = {}, {}
    rows, references = [], []
    for path in files:
        category = path.parent.name
        if category not in explorers:
            t0 = time.perf_counter()
            explorers[category] = load_explorer(category)
            explorers[category].confidence_calibration()
            load_s[category] = round(time.perf_counter() - t0, 2)
        ex = explorers[category]
        rel = f"{category}/{path.name}"
        record = {"file": rel, "category": category, "up_truth": truth.get(rel, {}).get("up")}
        t0 = time.perf_counter()
        try:
            mesh = load_mesh(path, up="auto")
        except Exception as exc:
            record["error"] = f"load: {type(exc).__name__}: {exc}"
            rows.append(record)
            continue
        record.update(
            {"up_guess": mesh.metadata.get("up"), "faces": len(mesh.faces), "load_s": round(time.perf_counter() - t0, 3)}
        )
        t1 = time.perf_counter()
        measure(ex, mesh, record)
        record["total_s"] = round(time.perf_counter() - t0, 3)
        record["engine_s"] = round(time.perf_counter() - t1, 3)
        rows.append(record)
        print(
            f"{rel:55s} up {record.get('up_guess')}/{record['up_truth']}  "
            f"IoU {record.get('iou_co_optimized', float('nan')):.3f}  "
            f"conf {record.get('confidence', {}).get('level', '-'):6s} {record.get('total_s', 0):6.1f} s  "
            f"{record.get('error', '')}",
            flush=True,
        )
    for category, ex in explorers.items():
        for shape in ex.demo_shapes(24)[-REFERENCE_DEMOS:]:
            references.append(
                measure(ex, shape, {"file": f"held-out {category} #{shape.seed}", "category": category, "kind": "held-out"})
            )
    if "chair" in explorers:
        for name, m in (("sphere", trimesh.creation.icosphere(4)), ("torus", trimesh.creation.torus(0.35, 0.1))):
            references.append(
                measure(
                    explorers["chair"],
                    normalise_mesh(m),
                    {"file": f"{name} as a chair", "category": "chair", "kind": "no category"},
                )
            )
    return {"files": rows, "references": references, "explorer_load_s": load_s, "folder": str(folder)}


def _mean(xs):
    xs = [x for x in xs if x is not None]
    return statistics.fmean(xs) if xs else float("nan")


def _median(xs):
    return statistics.median(xs) if xs else float("nan")


def summarise(result: dict) -> dict:
    rows = result["files"]
    ok = [r for r in rows if "iou_co_optimized" in r]
    falls = [r["loss_first"] / max(r["loss_last"], 1e-12) for r in ok]
    per_cat = {}
    for cat in sorted({r["category"] for r in rows}):
        sel = [r for r in ok if r["category"] == cat]
        per_cat[cat] = {
            "files": sum(r["category"] == cat for r in rows),
            "iou_co_optimized_mean": _mean([r["iou_co_optimized"] for r in sel]),
            "iou_encoder_mean": _mean([r["iou_encoder"] for r in sel]),
            "confidence_mean": _mean([r["confidence"]["value"] for r in sel]),
        }
    failures = [
        {
            "file": r["file"],
            "what": r.get("error")
            or "; ".join(f"{m}: {v.get('error', 'empty mesh')}" for m, v in r.get("modes", {}).items() if not v["ok"]),
        }
        for r in rows
        if r.get("error") or not all(v["ok"] for v in r.get("modes", {}).values())
    ]
    levels = {lv: sum(r["confidence"]["level"] == lv for r in ok) for lv in ("high", "medium", "low")}
    return {
        "files": len(rows),
        "up_right": sum(r.get("up_guess") == r["up_truth"] for r in rows),
        "started": len(ok),
        "all_modes_ok": sum(all(v["ok"] for v in r["modes"].values()) for r in ok),
        "per_category": per_cat,
        "total_s_median": statistics.median([r["total_s"] for r in ok]) if ok else float("nan"),
        "start_s_median": statistics.median([r["start_s"] for r in ok]) if ok else float("nan"),
        "turned": sum(bool(r.get("quarter_turns")) for r in ok),
        "confidence_levels": levels,
        "sketch_code_distance_median": _median([r["fit_32"]["sketch_code_distance"] for r in ok]),
        "opt_code_distance_median": _median([r["fit_32"]["code_distance"] for r in ok]),
        "reference_sketch_code_distance_median": _median(
            [r["fit_32"]["sketch_code_distance"] for r in result["references"] if r.get("kind") == "held-out" and "fit_32" in r]
        ),
        "reference_opt_code_distance_median": _median(
            [r["fit_32"]["code_distance"] for r in result["references"] if r.get("kind") == "held-out" and "fit_32" in r]
        ),
        "co_optimization": {
            "iterations_min": min((int(r["iterations"]) for r in ok), default=0),
            "iterations_max": max((int(r["iterations"]) for r in ok), default=0),
            "iterations_median": _median([int(r["iterations"]) for r in ok]),
            "loss_fall_min": min(falls, default=float("nan")),
            "loss_fall_max": max(falls, default=float("nan")),
            "loss_fall_median": _median(falls),
            "iou_below_encoder_mean": _mean(r["iou_encoder"] - r["iou_co_optimized"] for r in ok),
        },
        "failures": failures,
    }


def write_markdown(result: dict, summary: dict, path: Path) -> None:
    co = summary["co_optimization"]

    def conf(r):
        c = r.get("confidence")
        return f"{c['level']} {c['value']:.2f}" if c else "–"

    def turn(r):
        ious = r.get("turn_ious_32") or []
        k = r["quarter_turns"]
        return f"{90 * k}° ({ious[0]:.2f} → {ious[k]:.2f})" if k and ious else f"{90 * k}°"

    def modes(r):
        m = r.get("modes", {})
        return " ".join(("✓" if m[k]["ok"] else "✗") for k in ("attribute", "text", "sketch")) if m else "–"

    lines = [
        "# Real meshes: load, start, explore",
        "",
        "Every mesh in `../shared/realshapes` (40 files from public repositories, see its MANIFEST.tsv; not copied",
        "into this project) through the whole engine, by `scripts/bench/bench_realshapes.py` (machine: the project's",
        '2-core test box, shared with other jobs while this ran, so times are upper bounds). Up axis: `load_mesh(up="auto")`',
        "against the truth in `tests/reliability/realshapes_up.json`. Turn: the quarter turn about the up axis the",
        "engine gave the mesh to face the shape space's front (`Explorer.face_front`). IoU at 64³ against the input's",
        "SDF grid (`mesh_to_sdf_grid` at 65³): *co-opt.* = D_S(F(c̃)), *encoder* = D_S(z̄). Modes at their default α:",
        'attribute (the first attribute toggled), text ("a <category> with <first attribute>"), sketch (the rendered',
        "sketch with its lowest quarter erased and a bar drawn across); ✓ = a non-empty result mesh.",
        "",
        "## Summary",
        "",
        f"- Up axis guessed right for **{summary['up_right']}/{summary['files']}** files.",
        (
            f"- Started (co-optimization ran to its stop): {summary['started']}/{summary['files']}; every mode gave a mesh for "
            f"{summary['all_modes_ok']}/{summary['started']}."
        ),
        (
            f"- Time per file (load + start + 64³ IoU + three modes), median: {summary['total_s_median']:.1f} s; the start alone "
            f"{summary['start_s_median']:.1f} s."
        ),
        f"- Turned to face front: {summary['turned']} files.",
        (
            f"- Distance to the nearest training code, median over the files: c {summary['sketch_code_distance_median']:.3f}, "
            f"c̃ {summary['opt_code_distance_median']:.3f} "
            f"(held-out references: c {summary['reference_sketch_code_distance_median']:.3f}, "
            f"c̃ {summary['reference_opt_code_distance_median']:.3f}); the figure scores c, since co-optimization moves c̃ "
            "off the training codes for every input."
        ),
        f"- Confidence levels: {', '.join(f'{k} {v}' for k, v in summary['confidence_levels'].items())}.",
        "",
        "| category | files | IoU co-opt. (mean) | IoU encoder (mean) | confidence (mean) |",
        "|---|---|---|---|---|",
    ]
    for cat, s in summary["per_category"].items():
        lines.append(
            f"| {cat} | {s['files']} | {s['iou_co_optimized_mean']:.3f} | {s['iou_encoder_mean']:.3f} "
            f"| {s['confidence_mean']:.2f} |"
        )
    lines += ["", "Failures: " + ("none." if not summary["failures"] else "")]
    lines += [f"- {f['file']}: {f['what']}" for f in summary["failures"]]
    lines += [
        "",
        "## Notes",
        "",
        "- **Up axis.** `core.shapes.mesh.guess_up_axis` scores each of the six axes by the footprint on the floor",
        "  (wide, little of it touched: legs, a base or tyres rather than a table top or a chair's back lying flat),",
        "  how much area lies high, how much faces along the axis, and a small head start for +Y/+Z. The VL",
        "  model's category probability of each orientation's sketch is no guide (it saturates near 1 for most).",
        "  Procedural airplanes without landing gear are a coin toss between up and down; choose the axis then.",
        "- **SDF sign and thin parts.** Vertices are merged before the per-part winding fix (OBJ texture seams cut",
        "  parts into open patches); parts the grid holds poorly (IKEA seat panels and rods thinner than a voxel)",
        "  are thickened to 1.2 voxels so that they do not vanish from the grid; procedural meshes keep their exact SDF.",
        (
            f"- **Co-optimization** stops once its loss stalls after {co['iterations_min']}-{co['iterations_max']} steps (median "
            f"{co['iterations_median']:.0f}); the loss falls {co['loss_fall_min']:.0f}-{co['loss_fall_max']:.0f} times (median "
            f"{co['loss_fall_median']:.0f}). It comes within {co['iou_below_encoder_mean']:.3f} of the encoder's own"
        ),
        "  IoU on average (co-opt. ≈ encoder), so a low IoU is the shape space's limit: these IKEA chairs and desks",
        "  are thinner and otherwise proportioned than the procedural world's.",
        "- **Confidence** (core/explore/confidence.py): geometric mean of a fit score (IoU at 64³ against the bundle's",
        "  held-out mean) and a distance score (the sketch code against the training codes' nearest-neighbour",
        "  distances); high ≥ 0.7, low < 0.4.",
    ]
    lines += [
        "",
        "## Per file",
        "",
        "| file | up (guess/truth) | turn (E_S IoU 32³: 0° → turned) | iterations | loss first → last | start s "
        "| IoU co-opt. | IoU encoder | confidence | attr text sketch |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in result["files"]:
        if "iou_co_optimized" not in r:
            lines.append(f"| {r['file']} | {r.get('up_guess', '–')}/{r['up_truth']} | | | | | | | | {r.get('error', '')} |")
            continue
        lines.append(
            f"| {r['file']} | {r['up_guess']}/{r['up_truth']} | {turn(r)} | {r['iterations']} | "
            f"{r['loss_first']:.4f} → {r['loss_last']:.4f} | {r['start_s']:.1f} | {r['iou_co_optimized']:.3f} | "
            f"{r['iou_encoder']:.3f} | {conf(r)} | {modes(r)} |"
        )
    lines += [
        "",
        "## References for the confidence figure",
        "",
        "The last three held-out demo shapes of each bundle, and shapes of no category loaded as chairs. The figure",
        "is calibrated on the bundle's own data only (its held-out mean IoU and its training codes), not on these.",
        "",
        "| input | IoU co-opt. | IoU encoder | confidence | message |",
        "|---|---|---|---|---|",
    ]
    for r in result["references"]:
        if "confidence" in r:
            lines.append(
                f"| {r['file']} | {r['iou_co_optimized']:.3f} | {r['iou_encoder']:.3f} | {conf(r)} "
                f"| {r['confidence']['message']} |"
            )
        else:
            lines.append(f"| {r['file']} | | | | {r.get('error', '')} |")
    path.write_text("\n".join(lines) + "\n")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--folder", type=Path, default=FOLDER)
    parser.add_argument("--limit", type=int, default=None, help="only the first N files (sorted)")
    parser.add_argument("--md", type=Path, default=REPO / "docs" / "realshapes.md")
    parser.add_argument("--json", type=Path, default=REPO / "docs" / "realshapes.json")
    parser.add_argument("--from-json", type=Path, default=None, help="only write the markdown again from a run's JSON")
    args = parser.parse_args(argv)
    if args.from_json is not None:
        result = json.loads(args.from_json.read_text())
        result["summary"] = summarise(result)
        write_markdown(result, result["summary"], args.md)
        return 0
    if not args.folder.is_dir():
        print(f"no folder {args.folder}", file=sys.stderr)
        return 2
    with torch_threads(1):
        result = run(args.folder, args.limit)
    summary = summarise(result)
    result["summary"] = summary
    args.json.write_text(json.dumps(result, indent=1))
    write_markdown(result, summary, args.md)
    print(json.dumps({k: v for k, v in summary.items() if k != "failures"}, indent=1))
    for f in summary["failures"]:
        print("FAILED", f["file"], f["what"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
