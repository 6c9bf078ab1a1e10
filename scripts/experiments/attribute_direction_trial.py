"""Trial: do attribute directions built from the training set's toggle pairs edit better than the SVM normal?

The VL training set pairs every anchor S with a partner toggle(S, A), so each attribute has a few
hundred sketch-code pairs that differ by A alone. Three directions per attribute, each scaled so
α = 1 is one class gap: ``svm`` (the bundle's LinearSVC normal on unpaired codes), ``paired_mean``
(the mean of c(with A) − c(without) over A's pairs, clean and hand-drawn sketches) and
``paired_svm`` (a LinearSVC on the pairs' codes only). For each validation case and direction it
records the judge's verdict at every α of a grid; ``--report`` prints success and preservation
per direction at each α and at the best α per case. Findings: scripts/experiments/README.md.

Usage: .venv/bin/python scripts/experiments/attribute_direction_trial.py CATEGORY N OUT.json   (N additions + N removals)
       .venv/bin/python scripts/experiments/attribute_direction_trial.py --report OUT.json
"""

import json

import numpy as np
import torch

GRID = (0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5)


def paired_directions(category: str, ex) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """{name: (unit normals (A, m), gaps (A,))} for the paired directions."""
    from sklearn.svm import LinearSVC

    from core.explore.build import BundleBuildConfig, pair_directions, toggle_pairs
    from core.shapes.dataset import cache_root
    from core.vl.data import training_set

    cfg = BundleBuildConfig()
    ss = training_set(cfg.data, category)
    work = cache_root() / "train" / f"bundle-{category}-{ex.vl.content_hash[:12]}-{cfg.data.key()}"
    codes = [np.load(work / "c_clean.npy"), np.load(work / "c_hand.npy")]
    labels = ss.attrs[:, : len(ex.attributes)]
    mean_normals, mean_gaps, _ = pair_directions(codes, labels, ss.partner, ss.toggled, ex.attributes)
    svm_normals, svm_gaps = ex._bases["svm"]
    first, second, slot, first_has = toggle_pairs(labels, ss.partner, ss.toggled)
    with_a, without = np.where(first_has, first, second), np.where(first_has, second, first)
    normals, gaps = [], []
    for k, name in enumerate(ex.attributes):
        pos = np.concatenate([c[with_a[slot == k]] for c in codes])
        neg = np.concatenate([c[without[slot == k]] for c in codes])
        svm = LinearSVC(C=1.0, max_iter=20000, random_state=0).fit(np.r_[pos, neg], np.r_[np.ones(len(pos)), np.zeros(len(neg))])
        w = svm.coef_[0] / np.linalg.norm(svm.coef_[0])
        normals.append(w)
        gaps.append(float((pos @ w).mean() - (neg @ w).mean()))
        print(
            name,
            int((slot == k).sum()),
            "pairs; cos(svm, paired_mean)",
            round(float(svm_normals[k] @ mean_normals[k]), 3),
            "cos(svm, paired_svm)",
            round(float(svm_normals[k] @ w), 3),
            "gaps",
            round(float(svm_gaps[k]), 3),
            round(float(mean_gaps[k]), 3),
            round(gaps[-1], 3),
            flush=True,
        )
    return {
        "paired_mean": (mean_normals, mean_gaps),
        "paired_svm": (np.stack(normals).astype(np.float32), np.array(gaps, np.float32)),
    }


def collect(category: str, n: int, path: str) -> None:
    from core.explore.evaluate import cases
    from core.explore.explorer import load_explorer
    from core.explore.judge import JUDGE_RESOLUTION, CaseJudge

    torch.set_num_threads(2)
    ex = load_explorer(category)
    ex._bases.update(paired_directions(category, ex))  # svm (the bundle's SVM), paired_mean, paired_svm
    rows = []
    for case in cases(category, n, n, split="val"):
        judge = CaseJudge(case.shape, case.attribute)
        st = ex.start(case.shape)
        sign = 1.0 if case.add else -1.0
        row = {"seed": case.shape.seed, "attribute": case.attribute, "add": case.add, "verdicts": {}}
        for name in ("svm", "paired_mean", "paired_svm"):
            d = ex.attribute_direction({case.attribute: sign}, basis=name)
            row["verdicts"][name] = [
                judge.judge(ex.space.decode_grid(ex.map(ex.code_at(st, d, a)), JUDGE_RESOLUTION)) for a in GRID
            ]
        rows.append(row)
        print(
            len(rows),
            case.attribute,
            case.add,
            {k: sum(v["success"] for v in vs) for k, vs in row["verdicts"].items()},
            flush=True,
        )
    with open(path, "w") as f:
        json.dump({"category": category, "grid": list(GRID), "rows": rows}, f)


def report(path: str) -> None:
    with open(path) as f:
        data = json.load(f)
    grid, rows = list(data["grid"]), data["rows"]
    names = list(rows[0]["verdicts"])
    print(data["category"], len(rows), "cases")
    for name in names:
        for a in grid:
            i = grid.index(a)
            vs = [r["verdicts"][name][i] for r in rows]
            add = [float(v["success"]) for v, r in zip(vs, rows, strict=True) if r["add"]]
            rem = [float(v["success"]) for v, r in zip(vs, rows, strict=True) if not r["add"]]
            print(
                f"{name:12} α {a:<5} add {np.mean(add):.2f} remove {np.mean(rem):.2f} "
                f"pres {np.mean([v['preservation'] for v in vs]):.2f} "
                f"gt {np.mean([v['gt_iou'] for v in vs]):.3f}"
            )
        best = [max(r["verdicts"][name], key=lambda v: v["success"] * v["preservation"]) for r in rows]
        add = [float(v["success"]) for v, r in zip(best, rows, strict=True) if r["add"]]
        print(f"{name:12} oracle  add {np.mean(add):.2f} pres {np.mean([v['preservation'] for v in best]):.2f}")
        by_attr: dict[str, list[float]] = {}
        for r in rows:
            if r["add"]:
                by_attr.setdefault(r["attribute"], []).append(float(any(v["success"] for v in r["verdicts"][name])))
        print(" " * 12, "any α adds:", {a: f"{sum(v):.0f}/{len(v)}" for a, v in by_attr.items()})


if __name__ == "__main__":
    from trial_cli import run_trial

    run_trial(__doc__, collect, report, (str, int, str))
