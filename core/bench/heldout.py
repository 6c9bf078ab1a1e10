"""Held-out evaluation sets for pens and phrasings (``scripts/bench/bench_heldout.py``).

Both are made apart from the training data and kept out of it, so that they measure how the
sketch and text towers read what they never saw:

- **Phrasings** (``heldout_phrasings.json``): 15 text edits per category as people write them
  (a part described by its look, a style noun that implies it, a long sentence, a negation),
  each a (source, target) pair for one attribute added or removed. Every held-out shape the
  edit applies to is explored with the phrasing and with the template pair of the same edit
  (:func:`core.vl.prompts.attribute_prompt_pair`), and judged exactly (toggle(S, A)); the bar is
  the phrasings' success ≥ 0.9 × the templates'.
- **Pens** (:data:`PENS`): four additions per category drawn over the input's rendered sketch
  with pens unlike the renderer's: a 1 px fine liner, a 4 px marker, a sketchy double pass and a
  broken line with a quarter of its length missing. The strokes are the true edit's new ink
  (the sketch of toggle(S, A) away from the input's), thinned and drawn again with the pen. Each
  is explored at the automatic α beside the clean rendered edit; the bar is each pen's success ≥
  0.9 × the clean edit's, in every category.

The pen drawing here is its own code, not :mod:`core.sketch.augment` (the training's).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from importlib.resources import files
from typing import Any

import cv2
import numpy as np

from core.errors import ShapeError
from core.explore.explorer import Explorer
from core.explore.judge import JUDGE_RESOLUTION, CaseJudge
from core.shapes import Shape, toggle
from core.shapes.dataset import build_dataset
from core.sketch import render_sketch
from core.sketch.measure import drawn_and_erased
from core.vl.prompts import attribute_prompt_pair

PHRASINGS = files("core.bench").joinpath("heldout_phrasings.json")
# the additions drawn with each pen, per category
PEN_EDITS = {
    "chair": ("armrests", "stretchers", "rockers", "cushion"),
    "table": ("shelf", "drawer", "stretchers", "middle_legs"),
    "airplane": ("engines", "winglets", "twin_tail", "propeller"),
    "car": ("spoiler", "roof_rack", "spare_wheel", "pickup_bed"),
}


@dataclass(frozen=True)
class Pen:
    """How a hand redraws centre lines: its width, passes and how much of the line it misses."""

    width: int
    passes: int = 1
    jitter_px: float = 0.0  # each pass's offset from the line
    missing: float = 0.0  # share of the line's length left out, in gaps


PENS = {
    "fine": Pen(width=1),
    "marker": Pen(width=4),
    "sketchy": Pen(width=2, passes=2, jitter_px=1.5),
    "broken": Pen(width=3, missing=0.25),
}


def load_phrasings() -> dict[str, list[tuple[str, bool, str, str]]]:
    """{category: [(attribute, add, source, target), ...]} of the held-out phrasings."""
    data = json.loads(PHRASINGS.read_text())
    tables = {c: rows for c, rows in data.items() if isinstance(rows, list)}
    return {c: [(str(a), bool(add), str(s), str(t)) for a, add, s, t in rows] for c, rows in tables.items()}


def drawn_strokes(original: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Centre lines (boolean) of the ink ``target`` has away from ``original``'s: what the edit draws."""
    drawn, _erased = drawn_and_erased(original, target)
    return cv2.ximgproc.thinning(drawn.astype(np.uint8) * 255) > 0


def _gaps(lines: np.ndarray, share: float, rng: np.random.Generator) -> np.ndarray:
    """``lines`` with about ``share`` of their pixels missing, in runs (a smooth random field's lowest)."""
    if share <= 0 or not lines.any():
        return lines
    h, w = lines.shape
    coarse = rng.random((max(h // 12, 2), max(w // 12, 2))).astype(np.float32)
    field = cv2.resize(coarse, (w, h), interpolation=cv2.INTER_CUBIC)
    cut = float(np.quantile(field[lines], share))
    return lines & (field > cut)


def redraw(original: np.ndarray, target: np.ndarray, pen: Pen, seed: int = 0) -> np.ndarray:
    """The input's sketch with the edit's new strokes drawn over it with ``pen`` (paper 255, ink 0)."""
    rng = np.random.default_rng(seed)
    lines = _gaps(drawn_strokes(original, target), pen.missing, rng)
    ink = np.zeros(lines.shape, np.uint8)
    ys, xs = np.nonzero(lines)
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (pen.width, pen.width))
    for _ in range(pen.passes):
        dx, dy = rng.normal(0.0, pen.jitter_px, 2) if pen.jitter_px > 0 else (0.0, 0.0)
        layer = np.zeros_like(ink)
        px = np.clip(np.round(xs + dx).astype(int), 0, lines.shape[1] - 1)
        py = np.clip(np.round(ys + dy).astype(int), 0, lines.shape[0] - 1)
        layer[py, px] = 1
        drawn = cv2.dilate(layer, kernel) if pen.width > 1 else layer
        ink = np.maximum(ink, np.asarray(drawn, np.uint8))
    out = np.asarray(original, np.uint8).copy()
    out[ink > 0] = 0
    return out


def heldout_shapes(category: str, n: int, seed: int = 0) -> list[Shape]:
    """The first ``n`` test-split shapes of the category's dataset."""
    return build_dataset(category, 5000, seed=seed).shapes("test")[:n]


def _judge(shape: Shape, attribute: str) -> CaseJudge | None:
    """The case's judge, or None where toggling the part changes no voxel at 64³ (not an edit to judge)."""
    try:
        return CaseJudge(shape, attribute)
    except ShapeError:
        return None


Log = Callable[[str], None]


def phrasing_rows(ex: Explorer, shapes: list[Shape], rows: list[tuple[str, bool, str, str]], log: Log) -> list[dict]:
    """Each phrasing on each shape it applies to (lacking the part to add, having the part to
    remove), beside the template pair of the same edit: success and gt_iou at the default α."""
    alpha = ex.default_alpha("text")
    out: list[dict] = []
    templates: dict[tuple[str, bool], Any] = {}
    for shape in shapes:
        start = None
        for attribute, add, source, target in rows:
            judge = None if shape.attributes[attribute] == add else _judge(shape, attribute)
            if judge is None:
                continue
            start = start or ex.start(shape)
            key = (attribute, add)
            if key not in templates:
                pos, neg = attribute_prompt_pair(ex.category, attribute)
                templates[key] = ex.text_direction(pos, neg) if add else ex.text_direction(neg, pos)
            row: dict[str, Any] = {"seed": shape.seed, "attribute": attribute, "add": add, "source": source, "target": target}
            for name, d in (("phrasing", ex.text_direction(target, source)), ("template", templates[key])):
                j = judge.judge(ex.grid_at(start, d, alpha, JUDGE_RESOLUTION))
                row[name] = {"success": bool(j["success"]), "gt_iou": float(j["gt_iou"])}
            out.append(row)
        log(f"{ex.category} phrasings: shape {shape.seed} done ({len(out)} rows)")
    return out


def pen_rows(ex: Explorer, shapes: list[Shape], log: Log, n_auto: int = 16) -> list[dict]:
    """Each addition of :data:`PEN_EDITS` on each shape that lacks it: the clean rendered edit and
    every pen, each explored at the automatic α and judged."""
    out: list[dict] = []
    for shape in shapes:
        start = None
        for attribute in PEN_EDITS[ex.category]:
            judge = None if shape.attributes[attribute] else _judge(shape, attribute)
            if judge is None:
                continue
            start = start or ex.start(shape)
            target = render_sketch(toggle(shape, attribute), size=ex.cfg.sketch_size, category=ex.category)
            pens = {name: redraw(start.sketch, target, pen, seed=shape.seed) for name, pen in PENS.items()}
            sketches = {"clean": target, **pens}
            row: dict[str, Any] = {"seed": shape.seed, "attribute": attribute}
            for name, edited in sketches.items():
                try:
                    d = ex.sketch_direction(start, edited)
                    auto = ex.auto_alpha(start, d, edited, n=n_auto)
                    j = judge.judge(ex.grid_at(start, d, auto.alpha, JUDGE_RESOLUTION))
                    row[name] = {"success": bool(j["success"]), "gt_iou": float(j["gt_iou"]), "alpha": float(auto.alpha)}
                except Exception as exc:  # a pen whose strokes give no direction fails the case, and says why
                    row[name] = {"success": False, "gt_iou": 0.0, "error": f"{type(exc).__name__}: {exc}"}
            out.append(row)
        log(f"{ex.category} pens: shape {shape.seed} done ({len(out)} rows)")
    return out


def summarise(phrasings: list[dict], pens: list[dict]) -> dict:
    """Success rates and the bars' ratios (phrasing / template; each pen / clean)."""
    out: dict[str, Any] = {}
    if phrasings:
        p = float(np.mean([r["phrasing"]["success"] for r in phrasings]))
        t = float(np.mean([r["template"]["success"] for r in phrasings]))
        out["phrasings"] = {"n": len(phrasings), "phrasing_success": p, "template_success": t, "ratio": p / t if t else None}
    if pens:
        clean = float(np.mean([r["clean"]["success"] for r in pens]))
        per = {}
        for name in PENS:
            s = float(np.mean([r[name]["success"] for r in pens]))
            per[name] = {"success": s, "ratio": s / clean if clean else None}
        out["pens"] = {"n": len(pens), "clean_success": clean, "by_pen": per}
    return out
