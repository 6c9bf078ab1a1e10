"""Real meshes no one here made: load, start and edit every file in ../shared/realshapes.

For each mesh (its category from its folder) this loads it with ``up="auto"`` (the guess
against the ground truth in tests/reliability/realshapes_up.json), starts the engine and
records the facing (``StartResult.turns`` against the truth's "front"/"front_also" and the
engine's doubt), the start before and after the fit (IoU at 64³ and Chamfer-L1 with the
input of D_S(F(c̃)) and of the fitted start), the confidence figure, and three edits at the
mode's default α composed onto the input (``core.bench.realshapes``, shared with
tests/reliability/test_realshapes.py): the category's first two attributes toggled and the
first attribute's prompt pair toward the opposite of what the start reads. Each edit: IoU
with the input outside the changed region and over the whole grid, the changed share, the
pieces dropped and left, the time. Errors are recorded per step, never raised. A few
held-out procedural shapes and shapes no category has (a sphere, a torus) are started the
same way, as references for the confidence figure.

Writes docs/realshapes.json, docs/realshapes.md (a section between the ``notes`` markers of
an existing file, written by hand, is kept) and contact sheets docs/realshapes/*.png, one row
per mesh: input file | input at α = 0 | edit 1 | edit 2 | text, the preview meshes the app shows.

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

import numpy as np
import trimesh

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from core.bench.realshapes import ADDITION_BAR, OUTSIDE_BAR, edit_specs, facing_right, measure_edit, start_fit  # noqa: E402
from core.explore import load_explorer  # noqa: E402
from core.shapes.mesh import load_mesh, normalise_mesh  # noqa: E402
from core.threads import torch_threads  # noqa: E402

FOLDER = REPO.parent / "shared" / "realshapes"
TRUTH = REPO / "tests" / "reliability" / "realshapes_up.json"
SHEETS = "realshapes"  # docs/<this>/ holds the contact sheets
REFERENCE_DEMOS = 3  # held-out procedural shapes per category
TILE = 200  # px per picture on the contact sheets
ROWS_PER_SHEET = 12
COLUMNS = 5  # input file, input at α = 0, two attribute edits, the text edit
KEPT_BAR = 0.95  # an addition that keeps less of the input's inside than this has cut into it
NOTES_BEGIN, NOTES_END = "<!-- notes: written by hand, kept on rerun -->", "<!-- /notes -->"


# --- one input ----------------------------------------------------------------------------
def measure_start(ex, obj, record: dict) -> object | None:
    """Start on ``obj``; record the start, its fit before/after and the confidence. The start, or None."""
    try:
        t0 = time.perf_counter()
        st = ex.start(obj)
        record["start_s"] = round(time.perf_counter() - t0, 3)
    except Exception as exc:
        record["error"] = f"start: {type(exc).__name__}: {exc}"
        record["traceback"] = traceback.format_exc(limit=3)
        return None
    fit = dict(st.fit)
    record.update(
        {
            "iterations": st.iterations,
            "loss_first": float(st.loss_curve[0]),
            "loss_last": float(st.loss_curve[-1]),
            "turns": st.turns,
            "turn_scores": fit.pop("turn_scores", []),
            "turn_doubt": fit.pop("turn_doubt", None),
            "present": {a: bool(v) for a, v in st.present.items()},
            "description": st.description,
            "timings": {k: round(v, 3) for k, v in st.timings.items()},
            "fit": fit,
            "confidence": st.confidence.to_json() if st.confidence is not None else None,
        }
    )
    try:
        t1 = time.perf_counter()
        record["start_fit"] = start_fit(ex, st)
        record["start_fit_s"] = round(time.perf_counter() - t1, 3)
    except Exception as exc:
        record["error"] = f"start fit: {type(exc).__name__}: {exc}"
    return st


def measure_edits(ex, st, record: dict, category: str) -> list[np.ndarray]:
    """The run's three edits of ``st``; their figures go in ``record["edits"]``. The pictures of
    the input mesh, of the input at α = 0 (its preview grid, what the app shows first) and of each
    result (the preview meshes)."""
    from core.sketch import render_shaded

    def picture(mesh):
        try:
            return render_shaded(mesh, size=TILE, category=category) if mesh is not None and len(mesh.faces) else None
        except Exception:
            return None

    tiles = [picture(st.input_mesh), picture(st.reconstruction)]  # the file as turned; the input at α = 0
    record["edits"] = []
    try:
        edits = edit_specs(ex, st)
    except Exception as exc:
        record["error"] = f"edits: {type(exc).__name__}: {exc}"
        return tiles
    for edit in edits:
        figures, mesh = measure_edit(ex, st, edit)
        record["edits"].append(figures)
        tiles.append(picture(mesh))
    return tiles


def run(folder: Path, limit: int | None, references: bool, match: list[str] | None = None) -> tuple[dict, dict]:
    truth = json.loads(TRUTH.read_text())["files"]
    files = sorted(p for p in folder.glob("*/*") if p.suffix.lower() in (".obj", ".ply", ".stl", ".off", ".glb"))
    if match:
        files = [p for p in files if any(m in f"{p.parent.name}/{p.name}" for m in match)]
    files = files[:limit]
    explorers, load_s = {}, {}
    rows, refs, tiles = [], [], {}
    for path in files:
        category = path.parent.name
        if category not in explorers:
            t0 = time.perf_counter()
            explorers[category] = load_explorer(category)
            explorers[category].confidence_calibration()
            load_s[category] = round(time.perf_counter() - t0, 2)
        ex = explorers[category]
        rel = f"{category}/{path.name}"
        t_rel = truth.get(rel, {})
        record = {
            "file": rel,
            "category": category,
            "up_truth": t_rel.get("up"),
            "front_truth": t_rel.get("front"),
            "front_also": t_rel.get("front_also") or [],
        }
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
        guesses = ex.guess_mesh_category(mesh)  # what the app presets the category chooser to (any engine guesses alike)
        record["category_guess"] = max(guesses, key=lambda c: guesses[c])
        t1 = time.perf_counter()
        st = measure_start(ex, mesh, record)
        if st is not None:
            record["facing_right"] = facing_right(st.turns, t_rel)
            doubt = record.get("turn_doubt")
            record["doubt_right"] = None if doubt is None else facing_right(int(doubt), t_rel)
            tiles[rel] = measure_edits(ex, st, record, category)
        record["total_s"] = round(time.perf_counter() - t0, 3)
        record["engine_s"] = round(time.perf_counter() - t1, 3)
        rows.append(record)
        sf = record.get("start_fit", {})
        edits = "  ".join(
            f"{e['label'][:14]} {e.get('outside_iou', float('nan')):.3f}/{e.get('whole_iou', float('nan')):.3f}"
            for e in record.get("edits", [])
        )
        print(
            f"{rel:48s} up {record.get('up_guess')}/{record['up_truth']} turn {record.get('turns')}/{record['front_truth']} "
            f"IoU {sf.get('iou_before', float('nan')):.3f}->{sf.get('iou_after', float('nan')):.3f}  {edits}  "
            f"{record.get('total_s', 0):5.1f} s {record.get('error', '')}",
            flush=True,
        )
    if references:
        for category, ex in explorers.items():
            for shape in ex.demo_shapes(24)[-REFERENCE_DEMOS:]:
                rec = {"file": f"held-out {category} #{shape.seed}", "category": category, "kind": "held-out"}
                measure_start(ex, shape, rec)
                refs.append(rec)
        if "chair" in explorers:
            for name, m in (("sphere", trimesh.creation.icosphere(4)), ("torus", trimesh.creation.torus(0.35, 0.1))):
                rec = {"file": f"{name} as a chair", "category": "chair", "kind": "no category"}
                measure_start(explorers["chair"], normalise_mesh(m), rec)
                refs.append(rec)
    alphas = {c: {m: ex.default_alpha(m) for m in ("attribute", "text")} for c, ex in explorers.items()}
    result = {
        "files": rows,
        "references": refs,
        "explorer_load_s": load_s,
        "default_alpha": alphas,
        "folder": str(folder),
        "grid": 65,
    }
    return result, tiles


# --- summary ------------------------------------------------------------------------------
def _mean(xs):
    xs = [x for x in xs if x is not None and np.isfinite(x)]
    return statistics.fmean(xs) if xs else float("nan")


def _median(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else float("nan")


def _edits(rows):
    return [e for r in rows for e in r.get("edits", []) if "error" not in e]


def summarise(result: dict) -> dict:
    rows = result["files"]
    ok = [r for r in rows if "start_fit" in r]
    edits = _edits(rows)
    adds = [e for e in edits if e["adds"]]
    per_cat = {}
    for cat in sorted({r["category"] for r in rows}):
        sel = [r for r in ok if r["category"] == cat]
        ed = _edits(sel)
        per_cat[cat] = {
            "files": sum(r["category"] == cat for r in rows),
            "facing_right": sum(bool(r.get("facing_right")) for r in sel),
            "iou_before_mean": _mean([r["start_fit"]["iou_before"] for r in sel]),
            "iou_after_mean": _mean([r["start_fit"]["iou_after"] for r in sel]),
            "chamfer_before_mean": _mean([r["start_fit"]["chamfer_before"] for r in sel]),
            "chamfer_after_mean": _mean([r["start_fit"]["chamfer_after"] for r in sel]),
            "outside_iou_min": min((e["outside_iou"] for e in ed), default=float("nan")),
            "whole_iou_additions_mean": _mean([e["whole_iou"] for e in ed if e["adds"]]),
            "whole_iou_removals_mean": _mean([e["whole_iou"] for e in ed if not e["adds"]]),
            "confidence_mean": _mean([r["confidence"]["value"] for r in sel if r.get("confidence")]),
        }
    failures = []
    for r in rows:
        what = [r["error"]] if r.get("error") else []
        what += [f"{e['label']}: {e['error']}" for e in r.get("edits", []) if "error" in e]
        if what:
            failures.append({"file": r["file"], "what": "; ".join(what)})
    levels = {lv: sum((r.get("confidence") or {}).get("level") == lv for r in ok) for lv in ("high", "medium", "low")}
    outside = [e["outside_iou"] for e in edits]
    more_pieces = [
        {"file": r["file"], "edit": e["label"], "pieces": e["pieces"], "input_pieces": r["start_fit"]["pieces_input"]}
        for r in ok
        for e in r.get("edits", [])
        if "error" not in e and e["pieces"] > r["start_fit"]["pieces_input"]
    ]
    return {
        "files": len(rows),
        "up_right": sum(r.get("up_guess") == r["up_truth"] for r in rows),
        "category_right": sum(r.get("category_guess") == r["category"] for r in rows),
        "category_wrong": [
            f"{r['file']} as a {r.get('category_guess')}" for r in rows if r.get("category_guess") != r["category"]
        ],
        "started": len(ok),
        "facing_right": sum(bool(r.get("facing_right")) for r in ok),
        "facing_doubt": sum(r.get("turn_doubt") is not None for r in ok),
        "facing_wrong": [
            {"file": r["file"], "turns": r["turns"], "front": r["front_truth"], "also": r["front_also"], "doubt": r["turn_doubt"]}
            for r in ok
            if r.get("facing_right") is False
        ],
        "turned": sum(bool(r.get("turns")) for r in ok),
        "per_category": per_cat,
        "iou_before_mean": _mean([r["start_fit"]["iou_before"] for r in ok]),
        "iou_after_mean": _mean([r["start_fit"]["iou_after"] for r in ok]),
        "chamfer_before_mean": _mean([r["start_fit"]["chamfer_before"] for r in ok]),
        "chamfer_after_mean": _mean([r["start_fit"]["chamfer_after"] for r in ok]),
        "edits": len(edits),
        "edits_failed": sum("error" in e for r in rows for e in r.get("edits", [])),
        "outside_iou_min": min(outside, default=float("nan")),
        "outside_iou_mean": _mean(outside),
        "outside_below_bar": [
            {"file": r["file"], "edit": e["label"], "outside_iou": e["outside_iou"], "pieces_dropped": e["pieces_dropped"]}
            for r in ok
            for e in r.get("edits", [])
            if "error" not in e and e["outside_iou"] < OUTSIDE_BAR
        ],
        "outside_bar": OUTSIDE_BAR,
        "additions": len(adds),
        "additions_whole_iou_mean": _mean([e["whole_iou"] for e in adds]),
        "additions_at_bar": sum(e["whole_iou"] >= ADDITION_BAR for e in adds),
        "addition_bar": ADDITION_BAR,
        "removals_whole_iou_mean": _mean([e["whole_iou"] for e in edits if not e["adds"]]),
        "additions_input_kept_mean": _mean([e["input_kept"] for e in adds]),
        "additions_losing_input": [
            {"file": r["file"], "edit": e["label"], "input_kept": e["input_kept"]}
            for r in ok
            for e in r.get("edits", [])
            if "error" not in e and e["adds"] and e["input_kept"] < KEPT_BAR
        ],
        "input_pieces_lost": [
            {"file": r["file"], "edit": e["label"], "lost": e["input_pieces_lost"]}
            for r in ok
            for e in r.get("edits", [])
            if "error" not in e and e["input_pieces_lost"]
        ],
        "changed_median": _median([e["changed"] for e in edits]),
        "unchanged_edits": sum(e["changed"] == 0 for e in edits),
        "pieces_dropped_total": sum(e["pieces_dropped"] for e in edits),
        "more_pieces_than_input": more_pieces,
        "confidence_levels": levels,
        "start_s_median": _median([r["start_s"] for r in ok]),
        "fit_s_median": _median([r["timings"].get("fit_s") for r in ok]),
        "edit_s_median": _median([e["result_s"] for e in edits]),
        "mesh_s_median": _median([e.get("mesh_s") for e in edits if "mesh_s" in e]),
        "total_s_median": _median([r["total_s"] for r in ok]),
        "failures": failures,
    }


# --- contact sheets -----------------------------------------------------------------------
def _font(px: int):
    from PIL import ImageFont

    for name in ("DejaVuSans.ttf", "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"):
        try:
            return ImageFont.truetype(name, px)
        except OSError:
            continue
    return ImageFont.load_default()


def _caption(edit: dict) -> tuple[str, str]:
    if "error" in edit:
        return edit["label"], "error: " + edit["error"][:40]
    second = f"outside {edit['outside_iou']:.3f}  whole {edit['whole_iou']:.3f}"
    if edit["pieces_dropped"]:
        second += f"  −{edit['pieces_dropped']} pc"
    return edit["label"], second


def write_sheets(result: dict, tiles: dict, folder: Path) -> list[Path]:
    """One PNG per category (tables over several): a row per mesh, input | α = 0 | edit 1 | edit 2 | text."""
    from PIL import Image, ImageDraw

    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.glob("*.png"):
        old.unlink()
    title, small = _font(13), _font(11)
    head, cap, gap = 20, 30, 6
    width = COLUMNS * TILE + (COLUMNS + 1) * gap
    written = []
    by_cat: dict[str, list[dict]] = {}
    for r in result["files"]:
        if r["file"] in tiles:
            by_cat.setdefault(r["category"], []).append(r)
    for cat, rows in sorted(by_cat.items()):
        chunks = [rows[i : i + ROWS_PER_SHEET] for i in range(0, len(rows), ROWS_PER_SHEET)]
        for n, chunk in enumerate(chunks, 1):
            row_h = head + TILE + cap + gap
            sheet = Image.new("RGB", (width, len(chunk) * row_h + gap), (255, 255, 255))
            draw = ImageDraw.Draw(sheet)
            for i, r in enumerate(chunk):
                y = gap + i * row_h
                sf = r.get("start_fit", {})
                conf = r.get("confidence") or {}
                turn = f"turned {90 * r['turns']}°" + (" ✓" if r.get("facing_right") else " ✗ facing")
                line = (
                    f"{r['file']}   up {r.get('up_guess')}   {turn}   start IoU {sf.get('iou_before', float('nan')):.2f} → "
                    f"{sf.get('iou_after', float('nan')):.2f}   confidence {conf.get('level', '–')}"
                )
                draw.text((gap, y + 3), line, fill=(20, 20, 20), font=title)
                captions = [
                    ("input file (as turned)", f"{r.get('faces', 0)} faces"),
                    ("input at 64³ (α = 0)", f"{sf.get('pieces_input', '?')} piece(s)"),
                ]
                captions += [_caption(e) for e in r.get("edits", [])]
                for j, img in enumerate(tiles[r["file"]][:COLUMNS]):
                    x = gap + j * (TILE + gap)
                    if img is not None:
                        sheet.paste(Image.fromarray(np.asarray(img, np.uint8)), (x, y + head))
                    else:
                        draw.rectangle((x, y + head, x + TILE - 1, y + head + TILE - 1), outline=(200, 0, 0))
                        draw.text((x + 8, y + head + TILE // 2), "no mesh", fill=(200, 0, 0), font=title)
                    if j < len(captions):
                        first, second = captions[j]
                        draw.text((x + 2, y + head + TILE + 1), first[:38], fill=(20, 20, 20), font=small)
                        draw.text((x + 2, y + head + TILE + 15), second[:40], fill=(90, 90, 90), font=small)
            name = f"{cat}.png" if len(chunks) == 1 else f"{cat}_{n}.png"
            path = folder / name
            sheet.save(path, optimize=True)
            written.append(path)
    return written


# --- markdown -----------------------------------------------------------------------------
def _f(x, fmt=".3f"):
    return "–" if x is None or (isinstance(x, float) and not np.isfinite(x)) else format(x, fmt)


def _notes(path: Path) -> list[str]:
    """The hand-written section of an existing markdown file (between the markers), or a stub."""
    if path.is_file():
        text = path.read_text()
        if NOTES_BEGIN in text and NOTES_END in text:
            body = text.split(NOTES_BEGIN, 1)[1].split(NOTES_END, 1)[0]
            return [NOTES_BEGIN, *body.strip("\n").splitlines(), NOTES_END]
    return [NOTES_BEGIN, "(to be written after looking at the sheets)", NOTES_END]


def write_markdown(result: dict, summary: dict, path: Path, sheets: list[str]) -> None:
    s = summary
    notes = _notes(path)

    def edit_cell(e):
        if "error" in e:
            return f"{e['label']}: ✗ {e['error'][:60]}"
        dropped = f", −{e['pieces_dropped']} pc" if e["pieces_dropped"] else ""
        return (
            f"{e['label']}: {e['outside_iou']:.3f} / {e['whole_iou']:.3f}, {100 * e['changed']:.1f}%, "
            f"kept {e['input_kept']:.2f}, {e['pieces']} pc{dropped}, {e['result_s']:.1f} s"
        )

    alphas = ", ".join(f"{c} {a['attribute']:.2f}/{a['text']:.2f}" for c, a in result.get("default_alpha", {}).items())
    lines = [
        "# Real meshes: load, start, edit",
        "",
        "Every mesh in `../shared/realshapes` (40 files from public repositories, see its MANIFEST.tsv; not copied",
        "into this project) through the whole engine, by `scripts/bench/bench_realshapes.py` (machine: the project's",
        "2-core test box, one torch thread, shared with other jobs, so times are upper bounds). Results are the",
        "input's own geometry with the trajectory's change composed on it (`core/explore/compose.py`); each file is",
        "started and edited three times at the mode's default α (attribute/text: " + alphas + ").",
        "",
        "## How to read",
        "",
        '- **Up**: `load_mesh(up="auto")` against the truth in `tests/reliability/realshapes_up.json`. **Facing**:',
        "  `StartResult.turns` (quarter turns about +y, from the layout, `core/shapes/facing.py`) against the truth's",
        '  "front" or one of its "front_also" (turns that look just as right on a symmetric shape); *doubt*: the',
        "  runner-up turn the engine would offer (✓: that one is right too).",
        "- **Start before → after**: IoU at 64³ (65³ grids) and Chamfer-L1 (surface samples of the grids' meshes, in",
        "  units of the cube; lower is better) with the input's SDF grid, of the paper's start D_S(F(c̃)) (*before*)",
        "  and of the fitted start the edits are taken from (*after*, `core/explore/fitting.py`).",
        "- **Edits**: the category's first two attributes, each toggled (−: removed where the start reads it present,",
        "  +: added where it does not), and the first attribute's prompt pair from what the start reads toward its",
        "  opposite (source and target both from `attribute_prompt_pair`). Per edit: *outside* = IoU with the input",
        "  outside the changed region (the 65³ nodes where the composition weight w is 0; bar ≥ "
        + f"{s['outside_bar']}), *whole* =",
        "  IoU with the input over the whole grid (an addition should keep ≥ " + f"{s['addition_bar']}" + "), the changed share",
        "  of the cube (w > 0), *kept* = the share of the input's inside voxels the result keeps (an addition that",
        f"  keeps less than {KEPT_BAR} has cut into the input), the connected pieces of the result (26-neighbours,",
        "  every speck counted; the input's count is in the start table), loose pieces the composition dropped, the",
        "  time of the composed 65³ grid.",
        "- The pictures are `render_shaded` of the meshes the app shows (`Explorer.mesh_at(..., 'preview')`); the",
        "  input is shown as turned to face the front.",
        "",
        "## Summary",
        "",
        f"- Up axis guessed right for **{s['up_right']}/{s['files']}** files; started {s['started']}/{s['files']}.",
        f"- Category guessed right (`guess_mesh_category`, on the guessed up axis) for **{s['category_right']}/{s['files']}**"
        + (f"; wrong: {', '.join(s['category_wrong'])}." if s["category_wrong"] else "."),
        (
            f"- Facing right for **{s['facing_right']}/{s['started']}** files ({s['turned']} turned, {s['facing_doubt']} with a "
            "doubt offered)"
            + (
                "; wrong: " + ", ".join(f"{w['file']} ({90 * w['turns']}°, truth {90 * w['front']}°)" for w in s["facing_wrong"])
                if s["facing_wrong"]
                else ""
            )
            + "."
        ),
        (
            f"- Start IoU with the input, mean: **{s['iou_before_mean']:.3f} before → {s['iou_after_mean']:.3f} after** the fit; "
            f"Chamfer-L1 {s['chamfer_before_mean']:.4f} → {s['chamfer_after_mean']:.4f}."
        ),
        (
            f"- Outside the changed region ({s['edits']} edits): IoU with the input min **{s['outside_iou_min']:.3f}**, "
            f"mean {s['outside_iou_mean']:.4f}; below {s['outside_bar']}: {len(s['outside_below_bar'])}"
            + (
                " (" + ", ".join(f"{b['file']} {b['edit']} {b['outside_iou']:.3f}" for b in s["outside_below_bar"]) + ")"
                if s["outside_below_bar"]
                else ""
            )
            + "."
        ),
        (
            f"- Whole-result IoU with the input, additions ({s['additions']}): mean **{s['additions_whole_iou_mean']:.3f}**, "
            f"{s['additions_at_bar']}/{s['additions']} ≥ {s['addition_bar']}; removals: mean "
            f"{_f(s['removals_whole_iou_mean'])}."
        ),
        (
            f"- Share of the input's inside an addition keeps, mean {s['additions_input_kept_mean']:.3f}; additions keeping "
            f"less than {KEPT_BAR}: {len(s['additions_losing_input'])}/{s['additions']}; edits that lose one of the input's "
            f"pieces entirely: {len(s['input_pieces_lost'])}."
        ),
        (
            f"- Changed share of the cube, median {100 * s['changed_median']:.1f}%; edits that changed nothing: "
            f"{s['unchanged_edits']}; loose pieces dropped, in all: {s['pieces_dropped_total']}; results with more pieces "
            f"than their input: {len(s['more_pieces_than_input'])}/{s['edits']}."
        ),
        (
            f"- Times, median: start {s['start_s_median']:.1f} s (of it the fit {s['fit_s_median']:.1f} s), a composed 65³ "
            f"result {s['edit_s_median']:.2f} s, its preview mesh {s['mesh_s_median']:.2f} s, a whole file (load, start, "
            f"fit figures, three edits, pictures) {s['total_s_median']:.1f} s."
        ),
        f"- Confidence levels: {', '.join(f'{k} {v}' for k, v in s['confidence_levels'].items())}.",
        "",
        "| category | files | facing right | start IoU before → after | Chamfer before → after | outside IoU min "
        "| whole IoU additions / removals | confidence (mean) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for cat, c in s["per_category"].items():
        lines.append(
            f"| {cat} | {c['files']} | {c['facing_right']} | {_f(c['iou_before_mean'])} → {_f(c['iou_after_mean'])} "
            f"| {_f(c['chamfer_before_mean'], '.4f')} → {_f(c['chamfer_after_mean'], '.4f')} | {_f(c['outside_iou_min'])} "
            f"| {_f(c['whole_iou_additions_mean'])} / {_f(c['whole_iou_removals_mean'])} | {_f(c['confidence_mean'], '.2f')} |"
        )
    lines += ["", "Failures: " + ("none." if not s["failures"] else "")]
    lines += [f"- {f['file']}: {f['what']}" for f in s["failures"]]
    lines += [
        "",
        "## Contact sheets",
        "",
        "One row per mesh: the input file (as turned) | the input at 64³, the result at α = 0 (the preview grid the",
        "app shows before any edit; every result is this grid with the change composed on it) | attribute 1 |",
        "attribute 2 | text. Under each result: IoU with the input outside the changed region and whole.",
        "",
    ]
    lines += [f"- [{Path(p).stem}]({SHEETS}/{Path(p).name})" for p in sheets]
    lines += ["", "## What a designer sees", "", *notes]
    lines += [
        "",
        "## Per file: the start",
        "",
        "| file | up guess/truth | turn (truth) | doubt | IoU before → after | Chamfer before → after | pieces input/after "
        "| iterations | start s | confidence |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in result["files"]:
        if "start_fit" not in r:
            lines.append(f"| {r['file']} | {r.get('up_guess', '–')}/{r['up_truth']} | | | | | | | | {r.get('error', '')} |")
            continue
        sf, conf = r["start_fit"], r.get("confidence") or {}
        truth = "/".join(str(90 * k) for k in [r["front_truth"], *r["front_also"]] if k is not None)
        mark = "✓" if r.get("facing_right") else "✗"
        doubt = "–" if r.get("turn_doubt") is None else f"{90 * int(r['turn_doubt'])}°" + (" ✓" if r.get("doubt_right") else "")
        lines.append(
            f"| {r['file']} | {r['up_guess']}/{r['up_truth']} | {90 * r['turns']}° ({truth}) {mark} | {doubt} "
            f"| {sf['iou_before']:.3f} → {sf['iou_after']:.3f} | {sf['chamfer_before']:.4f} → {sf['chamfer_after']:.4f} "
            f"| {sf['pieces_input']}/{sf['pieces_after']} | {r['iterations']} | {r['start_s']:.1f} "
            f"| {conf.get('level', '–')} {_f(conf.get('value'), '.2f')} |"
        )
    lines += [
        "",
        "## Per file: the edits",
        "",
        "Each cell: edit: outside IoU / whole IoU, changed share, share of the input's inside kept, pieces of the",
        "result (− dropped), time.",
        "",
        "| file | attribute 1 | attribute 2 | text |",
        "|---|---|---|---|",
    ]
    for r in result["files"]:
        cells = [edit_cell(e) for e in r.get("edits", [])]
        lines.append(f"| {r['file']} | " + " | ".join(cells + [""] * (3 - len(cells))) + " |")
    lines += [
        "",
        "## References for the confidence figure",
        "",
        "The last three held-out demo shapes of each bundle, and shapes of no category loaded as chairs, started the",
        "same way (no edits). The figure is calibrated on the bundle's own data only, not on these.",
        "",
        "| input | IoU before → after | confidence | message |",
        "|---|---|---|---|",
    ]
    for r in result["references"]:
        if "start_fit" in r and r.get("confidence"):
            c = r["confidence"]
            lines.append(
                f"| {r['file']} | {r['start_fit']['iou_before']:.3f} → {r['start_fit']['iou_after']:.3f} "
                f"| {c['level']} {c['value']:.2f} | {c['message']} |"
            )
        else:
            lines.append(f"| {r['file']} | | | {r.get('error', '')} |")
    path.write_text("\n".join(lines) + "\n")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--folder", type=Path, default=FOLDER)
    parser.add_argument("--limit", type=int, default=None, help="only the first N files (sorted)")
    parser.add_argument("--md", type=Path, default=REPO / "docs" / "realshapes.md")
    parser.add_argument("--json", type=Path, default=REPO / "docs" / "realshapes.json")
    parser.add_argument("--match", nargs="*", default=None, help="only the files whose category/name holds one of these")
    parser.add_argument("--no-references", action="store_true", help="skip the confidence figure's reference inputs")
    parser.add_argument("--from-json", type=Path, default=None, help="only write the markdown again from a run's JSON")
    args = parser.parse_args(argv)
    sheets_dir = args.md.parent / SHEETS
    if args.from_json is not None:
        result = json.loads(args.from_json.read_text())
        result["summary"] = summarise(result)
        write_markdown(result, result["summary"], args.md, result.get("sheets", []))
        return 0
    if not args.folder.is_dir():
        print(f"no folder {args.folder}", file=sys.stderr)
        return 2
    with torch_threads(1):
        result, tiles = run(args.folder, args.limit, not args.no_references, args.match)
    summary = summarise(result)
    result["summary"] = summary
    result["sheets"] = [p.name for p in write_sheets(result, tiles, sheets_dir)]
    args.json.write_text(json.dumps(result, indent=1))
    write_markdown(result, summary, args.md, result["sheets"])
    print(json.dumps({k: v for k, v in summary.items() if k not in ("failures", "per_category")}, indent=1))
    for f in summary["failures"]:
        print("FAILED", f["file"], f["what"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
