"""Exploration quality on held-out shapes: does each mode make the edit it says?

A *case* is a test shape S and an attribute A, to add (S lacks A) or remove (S has A).
Each case runs the three modes from one start:

- attribute: Δ = ±gap_A · n_A at the default α;
- text: T = the contrasting description ("a chair without armrests"), T' = the target
  ("a chair with armrests"), at the default α (swapped for removal);
- sketch: I' = the sketch of toggle(S, A), α chosen automatically (the paper's mechanism).

Judged exactly by :mod:`core.explore.judge`: ``success`` (the part region looks like
toggle(S, A)), ``gt_iou`` (IoU with toggle(S, A) at 64³) and ``preservation``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from core.explore.explorer import Explorer
from core.explore.judge import JUDGE_RESOLUTION, gt_iou, preservation, shows_edit
from core.shapes import Shape, attributes, toggle
from core.shapes.dataset import build_dataset
from core.sketch import render_sketch
from core.vl.prompts import attribute_prompt_pair

MODES = ("attribute", "text", "sketch")


@dataclass(frozen=True)
class Case:
    shape: Shape
    attribute: str
    add: bool


def cases(category: str, n_add: int, n_remove: int, dataset_n: int = 5000, seed: int = 0, split: str = "test") -> list[Case]:
    """Cases from a split (the test split unless told), cycling over attributes so each gets its share."""
    test = build_dataset(category, dataset_n, seed=seed).shapes(split)
    names = attributes(category)
    out: list[Case] = []
    for add, count in ((True, n_add), (False, n_remove)):
        used: set[int] = set()
        k = 0
        while sum(1 for c in out if c.add == add) < count and k < 50 * count:
            a = names[k % len(names)]
            for i, s in enumerate(test):
                if i not in used and bool(s.attributes[a]) != add and toggle(s, a).attributes[a] == add:
                    used.add(i)
                    out.append(Case(s, a, add))
                    break
            k += 1
    return out


def run_case(ex: Explorer, case: Case, modes: tuple[str, ...] = MODES, auto_n: int = 16) -> dict:
    s, a = case.shape, case.attribute
    st = ex.start(s)
    row: dict = {"seed": s.seed, "attribute": a, "add": case.add, "start_s": st.seconds, "iterations": st.iterations}

    def judge(code) -> dict:
        grid = ex.space.decode_grid(ex.map(code), JUDGE_RESOLUTION)
        return {"success": bool(shows_edit(grid, s, a)), "gt_iou": float(gt_iou(grid, s, a)),
                "preservation": preservation(grid, s, a, list(ex.attributes))}

    if "attribute" in modes:
        d = ex.attribute_direction({a: 1.0 if case.add else -1.0})
        row["attribute"] = judge(ex.code_at(st, d, ex.default_alpha("attribute")))
    if "text" in modes:
        pos, neg = attribute_prompt_pair(ex.category, a)
        src, dst = (neg, pos) if case.add else (pos, neg)
        d = ex.text_direction(dst, src)
        row["text"] = judge(ex.code_at(st, d, ex.default_alpha("text")))
    if "sketch" in modes:
        edited = render_sketch(toggle(s, a))
        d = ex.sketch_direction(st, edited)
        t0 = time.perf_counter()
        auto = ex.auto_alpha(st, d, edited, n=auto_n)
        row["sketch"] = {**judge(auto.candidates[auto.index].code), "alpha": auto.alpha, "auto_alpha_s": time.perf_counter() - t0}
    return row


def summarise(rows: list[dict], modes: tuple[str, ...] = MODES) -> dict:
    out = {}
    for m in modes:
        for add in (True, False):
            sel = [r[m] for r in rows if r["add"] == add and m in r]
            if not sel:
                continue
            out[f"{m}_{'add' if add else 'remove'}"] = {
                "cases": len(sel),
                "success": float(np.mean([x["success"] for x in sel])),
                "gt_iou": float(np.mean([x["gt_iou"] for x in sel])),
                "preservation": float(np.mean([x["preservation"] for x in sel])),
            }
    return out


def judge_accuracy(ex: Explorer, case_list: list[Case]) -> float:
    """How often the judge calls D_S(E_S(S)) 'not edited' and D_S(E_S(toggle(S, A))) 'edited'."""
    from core.shapes import sdf_grid

    r = ex.space.config.input_resolution
    right = []
    for c in case_list:
        for shape, edited in ((c.shape, False), (toggle(c.shape, c.attribute), True)):
            z = ex.space.encode_grids(sdf_grid(shape, r)[None])[0]
            grid = ex.space.decode_grid(z, JUDGE_RESOLUTION)
            right.append(shows_edit(grid, c.shape, c.attribute) == edited)
    return float(np.mean(right))


ALPHA_GRID = {"attribute": (0.75, 1.0, 1.25, 1.5), "text": (1.0, 1.5, 2.0, 2.5, 3.0)}


def calibrate_alphas(ex: Explorer, n: int = 8, grid: dict = ALPHA_GRID) -> dict:
    """Default α per mode: the grid value with the best mean success on validation cases.

    Validation shapes only (never test): ``n`` additions and ``n`` removals. Ties go to the
    smaller α, which keeps the rest of the shape closer to the input. Not used by the build
    yet: tried on 2026-12-14 (chair text 2.0, table attribute 1.5 / text 2.5), it raised
    additions but lowered removals, and ground-truth IoU fell to 0.08-0.31 (the part appears
    while the rest of the shape degrades): success alone is the wrong criterion.
    """
    from core.explore.judge import JUDGE_RESOLUTION, shows_edit

    rows = {m: {a: [] for a in grid[m]} for m in grid}
    for case in cases(ex.category, n, n, split="val"):
        s, a = case.shape, case.attribute
        st = ex.start(s)
        pos, neg = attribute_prompt_pair(ex.category, a)
        directions = {
            "attribute": ex.attribute_direction({a: 1.0 if case.add else -1.0}),
            "text": ex.text_direction(*((pos, neg) if case.add else (neg, pos)), start=st),
        }
        for m, d in directions.items():
            for alpha in grid[m]:
                grid_ = ex.space.decode_grid(ex.map(ex.code_at(st, d, alpha)), JUDGE_RESOLUTION)
                rows[m][alpha].append(bool(shows_edit(grid_, s, a)))
    out = {}
    for m, by_alpha in rows.items():
        scores = {alpha: float(np.mean(v)) for alpha, v in by_alpha.items()}
        best = max(scores.values())
        out[m] = {"alpha": min(alpha for alpha, v in scores.items() if v == best), "success_by_alpha": scores, "cases": 2 * n}
    return out
