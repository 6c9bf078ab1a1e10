"""Trial: can a per-shape α, or an α per attribute, beat attribute mode's fixed default α?

On validation cases (a validation shape S, an attribute A to add or remove; never test shapes)
it records, for the bundle's calibrated direction, the signed distance of c̃ to A's VL-space
SVM hyperplane (in class gaps) and the judge's verdict (success, preservation, gt IoU) at every
α of a fine grid (0.25-2.5), into a JSON file. ``--report`` scores α policies on that file: a
fixed α; "margin m" (move c̃ to m class gaps past the hyperplane); "z-read t" (the smallest α
at which the bench's shape-space SVM reads F(c(α)) past t gaps); an α per attribute and sign,
chosen leave one out with the calibration's own rule; and the best α per case (an oracle).
Findings: scripts/experiments/README.md.

Usage: .venv/bin/python scripts/experiments/attribute_alpha_trial.py CATEGORY N OUT.json   (N additions + N removals)
       .venv/bin/python scripts/experiments/attribute_alpha_trial.py --report OUT.json
"""

import json

import numpy as np
import torch

GRID = np.round(np.arange(0.25, 2.51, 0.125), 4)


def collect(category: str, n: int, out: str) -> None:
    from core.bench.baselines import shape_space_svm
    from core.explore.evaluate import cases
    from core.explore.explorer import load_explorer
    from core.explore.judge import JUDGE_RESOLUTION, CaseJudge

    torch.set_num_threads(2)
    ex = load_explorer(category)
    z_svm = shape_space_svm(ex)  # the read-out in shape space: the bench baseline's SVM on z̄ of the training shapes
    rows = []
    for case in cases(category, n, n, split="val"):
        judge = CaseJudge(case.shape, case.attribute)
        st = ex.start(case.shape)
        sign = 1.0 if case.add else -1.0
        k = ex.attributes.index(case.attribute)
        d_opt, d_raw = (float(ex.svm_positions(c)[k]) * sign for c in (st.clip_code_opt, st.clip_code))
        d = ex.attribute_direction({case.attribute: sign})  # the bundle's calibrated basis
        zs = [ex.map(ex.code_at(st, d, float(a))) for a in GRID]
        verdicts = [judge.judge(ex.space.decode_grid(z, JUDGE_RESOLUTION)) for z in zs]
        kz = z_svm.names.index(case.attribute)
        z_pos = (z_svm.positions(np.stack([st.shape_code, *zs]))[:, kz] * sign).tolist()
        rows.append(
            {
                "seed": case.shape.seed,
                "attribute": case.attribute,
                "add": case.add,
                "d_opt": d_opt,
                "d_raw": d_raw,
                "verdicts": verdicts,
                "z_bar": z_pos[0],
                "z_pos": z_pos[1:],
            }
        )
        print(len(rows), case.attribute, case.add, round(rows[-1]["d_opt"], 3), sum(v["success"] for v in verdicts), flush=True)
    with open(out, "w") as f:
        json.dump({"category": category, "grid": GRID.tolist(), "rows": rows}, f)


def _at(row, grid, alpha):
    return row["verdicts"][int(np.argmin(np.abs(grid - alpha)))]


def report(path: str) -> None:
    from core.explore.evaluate import pick_alpha

    with open(path) as f:
        data = json.load(f)
    grid, rows = np.array(data["grid"]), data["rows"]

    def score(pick):
        vs = [_at(r, grid, pick(r)) for r in rows]
        add = [v for v, r in zip(vs, rows, strict=True) if r["add"]]
        rem = [v for v, r in zip(vs, rows, strict=True) if not r["add"]]

        def m(xs, k):
            return float(np.mean([float(x[k]) for x in xs]))

        sxp = float(np.mean([v["success"] * v["preservation"] for v in vs]))
        return (
            f"add {m(add, 'success'):.2f} remove {m(rem, 'success'):.2f} pres {m(vs, 'preservation'):.2f} "
            f"s×p {sxp:.3f} gt {m(vs, 'gt_iou'):.3f}"
        )

    print(
        data["category"],
        len(rows),
        "cases; d(c̃)/gap add",
        np.round(np.percentile([r["d_opt"] for r in rows if r["add"]], [10, 50, 90]), 2),
        "remove",
        np.round(np.percentile([r["d_opt"] for r in rows if not r["add"]], [10, 50, 90]), 2),
    )
    for a in (0.75, 1.0, 1.25, 1.5):
        print(f"fixed {a:<5}", score(lambda r, a=a: a))
    for m in (0.25, 0.5, 0.75, 1.0, 1.25):
        print(f"margin {m:<4}", score(lambda r, m=m: float(np.clip(m - r["d_opt"], grid[0], grid[-1]))))
    for hi in (1.5, 2.0, 2.5):
        for t in (-0.25, 0.0, 0.25, 0.5, 0.75):

            def first(r, t=t, hi=hi):
                ok = [a for a, p in zip(grid, r["z_pos"], strict=True) if p >= t and a <= hi + 1e-9]
                return ok[0] if ok else hi

            print(f"z-read {t:<5} ≤{hi}", score(first))

    # per attribute and sign: the grid α with the best mean s×p over the *other* cases of that
    # attribute and sign (leave one out, so the row's own verdict never picks its α)
    def sxp(r, i):
        return r["verdicts"][i]["success"] * r["verdicts"][i]["preservation"]

    for coarse in (None, (0.5, 0.75, 1.0, 1.25, 1.5), (0.5, 0.75, 1.0, 1.25, 1.5, 2.0), (0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0)):
        allowed = [i for i, a in enumerate(grid) if coarse is None or a in coarse]

        def per_attr(r, allowed=allowed):
            peers = [q for q in rows if q is not r and q["attribute"] == r["attribute"] and q["add"] == r["add"]]
            if not peers:
                return 1.0
            return pick_alpha({grid[i]: np.mean([sxp(q, i) for q in peers]) for i in allowed})  # the calibration's rule

        print(f"per-attr LOO {coarse or 'fine'}", score(per_attr))
    for a in sorted({r["attribute"] for r in rows}):
        for add in (True, False):
            rs = [r for r in rows if r["attribute"] == a and r["add"] == add]
            if rs:
                succ = [np.mean([r["verdicts"][i]["success"] for r in rs]) for i in range(len(grid))]
                print(
                    f"  {a:<12} {'add' if add else 'rem'} n={len(rs)}",
                    " ".join(
                        f"{g:g}:{v:.2f}" for g, v in zip(grid, succ, strict=True) if g in (0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5)
                    ),
                )

    def best(r):
        return max(range(len(grid)), key=lambda i: (sxp(r, i), -i))

    print("oracle     ", score(lambda r: grid[best(r)]))


if __name__ == "__main__":
    from trial_cli import run_trial

    run_trial(__doc__, collect, report, (str, int, str))
