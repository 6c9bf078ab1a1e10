"""Exploration cases on held-out shapes, and the default-α calibration tool.

A *case* is a test shape S and an attribute A, to add (S lacks A) or remove (S has A).
``clipxplore bench`` (:mod:`core.bench`) runs every mode and baseline on these cases and
judges them exactly by :mod:`core.explore.judge`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from core.errors import ShapeError
from core.explore.contract import Direction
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


# the slider's ranges: attribute (-1.5, 1.5), text (0, 2); an attribute's own α may go past the
# slider's end (its gain stretches the direction: at α 1.5 a gain of 2 is 3 class gaps)
Scores = dict[float, float]  # {α: score}
Verdict = dict[str, Any]  # the judge's (core.explore.judge.CaseJudge.judge)
CaseScores = tuple[str, bool, dict[str, Scores]]  # (attribute, adds it, {basis: {α: score}}) of one case
Judgements = dict[tuple[str, str | None], dict[float, list[Verdict]]]  # {(mode, basis or None): {α: verdict per case}}
K = TypeVar("K")

ALPHA_GRID: dict[str, tuple[float, ...]] = {
    "attribute": (0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0),
    "text": (0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0),
}
MIN_ATTRIBUTE_CASES = 4  # fewer validation cases of an attribute and sign than this: it keeps the mode's α


CALIBRATION_TOLERANCE = 0.02  # two cases in 100: closer scores are noise, the smaller α keeps more of the shape


def pick_alpha(scores: dict[float, float], tolerance: float = CALIBRATION_TOLERANCE) -> float:
    """The smallest α whose score is within ``tolerance`` of the best."""
    top = max(scores.values())
    return float(min(al for al, v in scores.items() if v >= top - tolerance))


def pick_basis(scores: Mapping[K, Scores], tolerance: float = CALIBRATION_TOLERANCE) -> K:
    """The attribute basis to keep, from each basis's {α: score}: bases whose best score is within
    ``tolerance`` of the best tie, as α do, and the one whose :func:`pick_alpha` is smaller wins
    (then the toggle pairs)."""
    level = max(max(v.values()) for v in scores.values()) - tolerance
    return min(
        (b for b, v in scores.items() if max(v.values()) >= level), key=lambda b: (pick_alpha(scores[b], tolerance), b != "pairs")
    )


def pick_attribute_alphas(
    rows: Iterable[CaseScores],
    mode_alpha: float,
    mode_basis: str,
    tolerance: float = CALIBRATION_TOLERANCE,
    min_cases: int = MIN_ATTRIBUTE_CASES,
) -> dict[str, dict[str, dict[str, Any]]]:
    """Each attribute's own basis and α per sign, from ``rows`` of (attribute, add, {basis: {α:
    score}}) (one per validation case): of the (basis, α) whose mean score over its cases is within
    ``tolerance`` of the best, the mode's basis and then the smaller α win; where it has fewer than
    ``min_cases`` cases it keeps ``mode_basis`` and ``mode_alpha``. The gain is that α over
    ``mode_alpha``: the engine stretches the attribute's step on that basis by it, so at the
    mode's default α each attribute moves as far as suits it.
    Returns {attribute: {"add" | "remove": {"basis", "alpha", "gain", "cases", "by_alpha",
    "best_by_basis"}}}, ``by_alpha`` the mean scores on the chosen basis."""
    groups: dict[tuple[str, bool], list[dict[str, Scores]]] = {}
    for attribute, add, scores in rows:
        groups.setdefault((attribute, bool(add)), []).append(scores)
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for (attribute, add), group in sorted(groups.items()):
        means = {b: {al: float(np.mean([g[b][al] for g in group])) for al in by} for b, by in group[0].items()}
        basis, alpha = mode_basis, float(mode_alpha)
        if len(group) >= min_cases:
            top = max(v for by in means.values() for v in by.values())
            basis, alpha = min(
                ((b, al) for b, by in means.items() for al, v in by.items() if v >= top - tolerance),
                key=lambda o: (o[0] != mode_basis, o[1]),
            )
        out.setdefault(attribute, {})["add" if add else "remove"] = {
            "basis": basis,
            "alpha": float(alpha),
            "gain": float(alpha) / float(mode_alpha),
            "cases": len(group),
            "by_alpha": {str(al): v for al, v in means[basis].items()},
            "best_by_basis": {b: max(by.values()) for b, by in means.items()},
        }
    return out


def validation_judgements(
    ex: Explorer, n: int, grid: Mapping[str, Sequence[float]] = ALPHA_GRID
) -> tuple[list[tuple[str, bool]], Judgements]:
    """The judge's verdict on ``n`` validation additions and ``n`` removals at every α of ``grid``
    (its modes: "attribute", on every basis without the calibrated gains, and "text"). Returns
    the (attribute, add) of each case and {(mode, basis or None): {α: [verdict per case]}}."""
    bases = ex.attribute_bases
    rows: Judgements = {(m, b): {a: [] for a in grid[m]} for m in grid for b in (bases if m == "attribute" else (None,))}
    keys = []
    for case in cases(ex.category, n, n, split="val"):
        a = case.attribute
        judge = CaseJudge(case.shape, a)
        st = ex.start(case.shape)
        keys.append((a, case.add))
        directions: dict[tuple[str, str | None], Direction] = {}
        if "attribute" in grid:
            directions.update({("attribute", b): ex.attribute_direction({a: 1.0 if case.add else -1.0}, basis=b) for b in bases})
        if "text" in grid:
            pos, neg = attribute_prompt_pair(ex.category, a)
            directions["text", None] = ex.text_direction(*((pos, neg) if case.add else (neg, pos)), start=st)
        for (m, b), d in directions.items():
            for alpha in grid[m]:
                rows[m, b][alpha].append(judge.judge(ex.space.decode_grid(ex.map(ex.code_at(st, d, alpha)), JUDGE_RESOLUTION)))
    return keys, rows


def calibrate_alphas(
    ex: Explorer, n: int = 80, grid: Mapping[str, Sequence[float]] = ALPHA_GRID, tolerance: float = CALIBRATION_TOLERANCE
) -> dict[str, dict[str, Any]]:
    """Default α per mode: the grid value with the best mean success × preservation on validation cases.

    Validation shapes only (never test): ``n`` additions and ``n`` removals. The score is the
    bench's (:mod:`core.bench`): a result counts when it shows the edit, weighted by how much
    of the rest of the shape it keeps, because success alone picks large α where the part
    appears while the rest of the shape degrades (tried: ground-truth IoU fell
    to 0.08-0.31). Of the α whose score is within ``tolerance`` of the best, the smallest wins.

    Attribute mode is scored on each of the bundle's direction bases (``Explorer.attribute_bases``)
    and keeps the one with the higher best score; bases within ``tolerance`` of each other tie,
    and the one whose α is smaller wins (then the toggle pairs). ``alphas.attribute`` holds its
    ``basis`` and every basis's table (``by_basis``). The mode's α is picked among the grid values
    the slider reaches; then each attribute and sign gets its own basis and α
    (:func:`pick_attribute_alphas`, ``alphas.attribute.by_attribute``), since one step suits some
    parts and not others (on these 80 + 80 validation tables, each case's choice made on
    the other cases of its attribute and sign: additions 0.79 → 0.90, success × preservation
    0.747 → 0.807; table shelves are added along the SVM normal by two class gaps, stretchers
    along the pairs by 1.5, and removing stretchers takes less than one).
    """
    bases = ex.attribute_bases
    keys, rows = validation_judgements(ex, n, grid)
    tables: dict[tuple[str, str | None], dict[float, dict[str, float]]] = {}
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
    out: dict[str, dict[str, Any]] = {}
    for m in grid:
        top = ex.alpha_range(m)[1]
        scores = {b: {al: v["score"] for al, v in tables[mode, b].items() if al <= top} for mode, b in tables if mode == m}
        basis = pick_basis(scores, tolerance)

        def table_of(b: str | None, m: str = m) -> dict[str, dict[str, float]]:
            return {str(al): v for al, v in tables[m, b].items()}

        out[m] = {"alpha": pick_alpha(scores[basis], tolerance), "by_alpha": table_of(basis), "cases": 2 * n, "split": "val"}
        if m == "attribute":
            assert basis is not None  # attribute mode's tables are per basis
            out[m]["basis"] = basis
            out[m]["by_basis"] = {b: {"best_score": max(sc.values()), "by_alpha": table_of(b)} for b, sc in scores.items()}
            per_case = [
                (a, add, {b: {al: js[i]["success"] * js[i]["preservation"] for al, js in rows[m, b].items()} for b in bases})
                for i, (a, add) in enumerate(keys)
            ]
            out[m]["by_attribute"] = pick_attribute_alphas(per_case, out[m]["alpha"], basis, tolerance)
    return out
