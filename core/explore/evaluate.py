"""Exploration cases on held-out shapes, and the default-α calibration tool.

A *case* is a test shape S and an attribute A, to add (S lacks A) or remove (S has A).
``clipxplore bench`` (:mod:`core.bench`) runs every mode and baseline on these cases and
judges them exactly by :mod:`core.explore.judge`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.errors import ShapeError
from core.explore.explorer import Explorer
from core.explore.judge import JUDGE_RESOLUTION, CaseJudge
from core.shapes import Shape, attributes, toggle
from core.shapes.dataset import build_dataset
from core.vl.prompts import attribute_prompt_pair


@dataclass(frozen=True)
class Case:
    shape: Shape
    attribute: str
    add: bool


def _visible(shape: Shape, attribute: str) -> bool:
    """Whether the judge can see the edit at 64³ (some generator parts are thinner than a voxel)."""
    try:
        CaseJudge(shape, attribute)
    except ShapeError:
        return False
    return True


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
                if i not in used and bool(s.attributes[a]) != add and toggle(s, a).attributes[a] == add and _visible(s, a):
                    used.add(i)
                    out.append(Case(s, a, add))
                    break
            k += 1
    return out


# the slider's ranges: attribute (-1.5, 1.5), text (0, 2)
ALPHA_GRID = {"attribute": (0.5, 0.75, 1.0, 1.25, 1.5), "text": (0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0)}


CALIBRATION_TOLERANCE = 0.02  # two cases in 100: closer scores are noise, the smaller α keeps more of the shape


def pick_alpha(scores: dict[float, float], tolerance: float = CALIBRATION_TOLERANCE) -> float:
    """The smallest α whose score is within ``tolerance`` of the best."""
    top = max(scores.values())
    return float(min(al for al, v in scores.items() if v >= top - tolerance))


def pick_basis(scores: dict, tolerance: float = CALIBRATION_TOLERANCE):
    """The attribute basis to keep, from each basis's {α: score}: bases whose best score is within
    ``tolerance`` of the best tie, as α do, and the one whose :func:`pick_alpha` is smaller wins
    (then the toggle pairs)."""
    level = max(max(v.values()) for v in scores.values()) - tolerance
    return min((b for b, v in scores.items() if max(v.values()) >= level), key=lambda b: (pick_alpha(scores[b], tolerance), b != "pairs"))


def calibrate_alphas(ex: Explorer, n: int = 50, grid: dict = ALPHA_GRID, tolerance: float = CALIBRATION_TOLERANCE) -> dict:
    """Default α per mode: the grid value with the best mean success × preservation on validation cases.

    Validation shapes only (never test): ``n`` additions and ``n`` removals. The score is the
    bench's (:mod:`core.bench`): a result counts when it shows the edit, weighted by how much
    of the rest of the shape it keeps, because success alone picks large α where the part
    appears while the rest of the shape degrades (tried on 2026-12-14: ground-truth IoU fell
    to 0.08-0.31). Of the α whose score is within ``tolerance`` of the best, the smallest wins.

    Attribute mode is scored on each of the bundle's direction bases (``Explorer.attribute_bases``)
    and keeps the one with the higher best score; bases within ``tolerance`` of each other tie,
    and the one whose α is smaller wins (then the toggle pairs). ``alphas.attribute`` holds its
    ``basis`` and every basis's table (``by_basis``).
    """
    bases = ex.attribute_bases
    rows = {(m, b): {a: [] for a in grid[m]} for m in grid for b in (bases if m == "attribute" else (None,))}
    for case in cases(ex.category, n, n, split="val"):
        s, a = case.shape, case.attribute
        judge = CaseJudge(s, a)
        st = ex.start(s)
        pos, neg = attribute_prompt_pair(ex.category, a)
        directions = {("attribute", b): ex.attribute_direction({a: 1.0 if case.add else -1.0}, basis=b) for b in bases}
        directions["text", None] = ex.text_direction(*((pos, neg) if case.add else (neg, pos)), start=st)
        for (m, b), d in directions.items():
            for alpha in grid[m]:
                rows[m, b][alpha].append(judge.judge(ex.space.decode_grid(ex.map(ex.code_at(st, d, alpha)), JUDGE_RESOLUTION)))
    tables = {}
    for key, by_alpha in rows.items():
        tables[key] = {
            alpha: {
                "score": float(np.mean([j["success"] * j["preservation"] for j in js])),
                "success": float(np.mean([j["success"] for j in js])),
                "preservation": float(np.mean([j["preservation"] for j in js])),
                "gt_iou": float(np.mean([j["gt_iou"] for j in js])),
            }
            for alpha, js in by_alpha.items()
        }
    out = {}
    for m in grid:
        scores = {b: {al: v["score"] for al, v in tables[mode, b].items()} for mode, b in tables if mode == m}
        basis = pick_basis(scores, tolerance)
        by_alpha = lambda b, m=m: {str(al): v for al, v in tables[m, b].items()}
        out[m] = {"alpha": pick_alpha(scores[basis], tolerance), "by_alpha": by_alpha(basis), "cases": 2 * n, "split": "val"}
        if m == "attribute":
            out[m]["basis"] = basis
            out[m]["by_basis"] = {b: {"best_score": max(sc.values()), "by_alpha": by_alpha(b)} for b, sc in scores.items()}
    return out
