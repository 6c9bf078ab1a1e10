"""Trial: how much of the attribute calibration's per-attribute choice survives new cases?

``collect`` judges the calibration's own validation cases (``core.explore.evaluate.
validation_judgements``: 80 additions and 80 removals, both bases, α 0.5-2.0, no gains) into a
JSON file; ``--report`` scores, for each case, the choice made on the *other* cases of its
attribute and sign (leave one out): one α for all, an α per attribute on the mode's basis, a
basis and an α per attribute (what ``pick_attribute_alphas`` ships), a basis per attribute at
α = 1. Findings: scripts/experiments/README.md.

Usage: .venv/bin/python scripts/experiments/attribute_calibration_trial.py CATEGORY OUT.json
       .venv/bin/python scripts/experiments/attribute_calibration_trial.py --report OUT.json
"""

import json

import numpy as np
import torch

from core.explore.evaluate import ALPHA_GRID, pick_attribute_alphas


def collect(category: str, out: str, n: int = 80) -> None:
    from core.explore.evaluate import validation_judgements
    from core.explore.explorer import load_explorer

    torch.set_num_threads(2)
    ex = load_explorer(category)
    keys, rows = validation_judgements(ex, n, {"attribute": ALPHA_GRID["attribute"]})
    verdicts = {
        b: {str(a): [{k: float(v) for k, v in j.items()} for j in js] for a, js in by.items()} for (_m, b), by in rows.items()
    }
    with open(out, "w") as f:
        json.dump({"category": category, "mode_basis": ex.attribute_basis, "keys": keys, "rows": verdicts}, f)


def report(path: str) -> None:
    with open(path) as f:
        data = json.load(f)
    keys, rows, mode_basis = [tuple(k) for k in data["keys"]], data["rows"], data["mode_basis"]
    alphas = [float(a) for a in rows[mode_basis]]

    def sxp(b, a, i):
        return rows[b][str(a)][i]["success"] * rows[b][str(a)][i]["preservation"]

    def score(policy) -> str:
        v = [rows[b][str(a)][i] for i, (b, a) in ((i, policy(i)) for i in range(len(keys)))]
        add = [x["success"] for x, k in zip(v, keys, strict=True) if k[1]]
        rem = [x["success"] for x, k in zip(v, keys, strict=True) if not k[1]]
        return (
            f"add {np.mean(add):.3f} remove {np.mean(rem):.3f} s×p {np.mean([x['success'] * x['preservation'] for x in v]):.3f}"
            f" gt {np.mean([x['gt_iou'] for x in v]):.3f}"
        )

    def leave_one_out(bases, grid):
        """The calibration's own rule (pick_attribute_alphas) on the other cases of i's group."""

        def policy(i):
            (attribute, add) = keys[i]
            peers = [
                (attribute, add, {b: {a: sxp(b, a, j) for a in grid} for b in bases})
                for j in range(len(keys))
                if j != i and keys[j] == keys[i]
            ]
            chosen = pick_attribute_alphas(peers, mode_alpha=1.0, mode_basis=mode_basis, min_cases=1)[attribute][
                "add" if add else "remove"
            ]
            return chosen["basis"], chosen["alpha"]

        return policy

    print(data["category"], len(keys), "cases, mode basis", mode_basis)
    print("  fixed α 1           ", score(lambda i: (mode_basis, 1.0)))
    print("  α per attribute     ", score(leave_one_out([mode_basis], alphas)))
    print("  basis and α per attr", score(leave_one_out(list(rows), alphas)))
    print("  basis per attr, α 1 ", score(leave_one_out(list(rows), [1.0])))


if __name__ == "__main__":
    from trial_cli import run_trial

    run_trial(__doc__, collect, report, (str, str))
