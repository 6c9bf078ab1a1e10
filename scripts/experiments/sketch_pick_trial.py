"""Trial: which measure should the automatic α of a sketch edit pick the candidate by?

For each validation case (I' the sketch of toggle(S, A)) and each of 16 candidate α on three
trajectories (the engine's D_S(F(c̃ + αΔ)); the same with Δ kept to the codes' top
``PROJECT_AXES`` principal axes; z̄ + α (F(E_I(I')) − F(E_I(I)))) it records the gt IoU, the
judge's success and measures of the candidate's sketch against I': the whole drawing distance,
the distance inside the edited region (where I and I' differ, widened by ``EDIT_PAD`` px) and
outside it, the distance to I, and the shape-code read-out. ``--report`` scores pick rules on
the file. ``TRAJECTORIES=clip`` in the environment records the engine's trajectory only.
Findings: scripts/experiments/README.md.

Usage: .venv/bin/python scripts/experiments/sketch_pick_trial.py CATEGORY N OUT.json   (N additions + N removals)
       .venv/bin/python scripts/experiments/sketch_pick_trial.py --report OUT.json
"""

import json
import os

import cv2
import numpy as np
import torch

EDIT_PAD = 6
TRAJECTORIES = os.environ.get("TRAJECTORIES", "clip,clip16,zbar").split(",")  # which to record
PROJECT_AXES = 16  # a third trajectory: Δ kept to the sketch codes' top principal axes (as text directions are)


def masked_chamfer(a_ink: np.ndarray, b_ink: np.ndarray, mask: np.ndarray) -> float:
    """core.sketch.drawing_distance counted only for ink inside ``mask`` (ink masks, not images)."""
    if not a_ink.any() or not b_ink.any():
        return float("inf")
    to_a = cv2.distanceTransform((~a_ink).astype(np.uint8), cv2.DIST_L2, 3)
    to_b = cv2.distanceTransform((~b_ink).astype(np.uint8), cv2.DIST_L2, 3)
    ia, ib = a_ink & mask, b_ink & mask
    parts = [to_b[ia].mean() if ia.any() else 0.0, to_a[ib].mean() if ib.any() else 0.0]
    return float(sum(parts)) / 2.0


def trajectories(ex, st, d) -> dict:
    """Each trajectory's shape code as a function of α."""
    dz = ex.map(st.clip_code + d.vector) - ex.map(st.clip_code)
    axes = ex.code_axes()[:PROJECT_AXES]
    d_top = axes.T @ (axes @ d.vector)
    return {
        "clip": lambda a: ex.map(st.clip_code_opt + a * d.vector),
        f"clip{PROJECT_AXES}": lambda a: ex.map(st.clip_code_opt + a * d_top),
        "zbar": lambda a: st.shape_code + a * dz,
    }


def collect(category: str, n: int, out: str) -> None:
    from core.bench.baselines import shape_space_svm
    from core.explore.evaluate import cases
    from core.explore.explorer import load_explorer
    from core.explore.judge import JUDGE_RESOLUTION, CaseJudge
    from core.shapes import attributes, toggle
    from core.sketch import drawing_distance, render_sketch
    from core.sketch.measure import ink_mask

    torch.set_num_threads(2)
    ex = load_explorer(category)
    alphas = ex.candidate_alphas("sketch", 16)
    z_svm = shape_space_svm(ex)

    def z_read(z):  # every attribute's shape-space read-out
        return z_svm.positions(z).tolist()

    def c_read(c):  # the same in the VL space
        return ex.svm_positions(c).tolist()

    rows = []
    kernel = np.ones((2 * EDIT_PAD + 1, 2 * EDIT_PAD + 1), np.uint8)
    for case in cases(category, n, n, split="val"):
        judge = CaseJudge(case.shape, case.attribute)
        st = ex.start(case.shape)
        edited = render_sketch(toggle(case.shape, case.attribute), size=ex.cfg.sketch_size, category=category)
        ink_t, ink_s = ink_mask(edited), ink_mask(st.sketch)  # ink_s only for the edited region
        edit = cv2.dilate((ink_t ^ ink_s).astype(np.uint8), kernel) > 0
        d = ex.sketch_direction(st, edited)
        row = {
            "seed": case.shape.seed,
            "attribute": case.attribute,
            "add": case.add,
            "edit_px": int(edit.sum()),
            "k": attributes(category).index(case.attribute),
            "c_src": c_read(st.clip_code),
            "c_edit": c_read(st.clip_code + d.vector),
            "z_bar": z_read(st.shape_code),
        }
        for name, z_of in trajectories(ex, st, d).items():
            if name not in TRAJECTORIES:
                continue
            m = {"gt": [], "success": [], "full": [], "inside": [], "outside": [], "to_source": [], "z_read": []}
            for a in alphas:
                z = z_of(float(a))
                m["z_read"].append(z_read(z))
                verdict = judge.judge(ex.space.decode_grid(z, JUDGE_RESOLUTION))
                m["gt"].append(verdict["gt_iou"])
                m["success"].append(float(verdict["success"]))
                mesh = ex.space.extract_mesh(z, "preview")
                sketch = ex.render_sketch(mesh) if len(mesh.faces) else np.full_like(edited, 255)  # blank: inf below
                ink = ink_mask(sketch)
                m["full"].append(drawing_distance(sketch, edited))
                m["inside"].append(masked_chamfer(ink, ink_t, edit))
                m["outside"].append(masked_chamfer(ink, ink_t, ~edit))
                m["to_source"].append(drawing_distance(sketch, st.sketch))
            row[name] = m
        rows.append(row)
        print(len(rows), case.attribute, case.add, *(round(max(row[t]["gt"]), 3) for t in TRAJECTORIES), flush=True)
    with open(out, "w") as f:
        json.dump({"category": category, "alphas": alphas.tolist(), "rows": rows}, f)


def report(path: str) -> None:
    with open(path) as f:
        data = json.load(f)
    rows = data["rows"]
    add = np.array([r["add"] for r in rows])

    def arr(m: dict, key: str) -> np.ndarray:
        return np.nan_to_num(np.array(m[key], float), posinf=1e9)

    def pick(name: str, rule) -> str:
        at = [int(np.argmin(rule(r[name]))) for r in rows]
        gts = np.array([r[name]["gt"][i] for r, i in zip(rows, at, strict=True)])
        out = f"{gts.mean():.3f} (add {gts[add].mean():.3f} remove {gts[~add].mean():.3f})"
        if "success" in rows[0][name]:  # whether the pick shows the edit (the judge's part-region test)
            ok = np.array([r[name]["success"][i] for r, i in zip(rows, at, strict=True)])
            out += f" success add {ok[add].mean():.2f} remove {ok[~add].mean():.2f}"
        return out

    alphas = np.array(data["alphas"])
    for name in (k for k in rows[0] if isinstance(rows[0][k], dict)):
        print(data["category"], name, len(rows), "cases")
        print("  best      ", pick(name, lambda m: -np.array(m["gt"])))
        if "success" in rows[0][name]:
            print("  best shown", pick(name, lambda m: -np.array(m["gt"]) - np.array(m["success"])))
        print("  full      ", pick(name, lambda m: arr(m, "full")))
        for fixed in (0.25, 0.5, 0.75, 1.0):
            print(f"  fixed α {fixed:<4}", pick(name, lambda m, fixed=fixed: np.abs(alphas - fixed)))
        for lam in (0.0, 0.25, 0.5, 1.0, 2.0):
            print(f"  in+{lam:<4}out", pick(name, lambda m, lam=lam: arr(m, "inside") + lam * arr(m, "outside")))
        # a prior toward small α (the validation gt IoU falls along the trajectory): the smallest α
        # whose drawing distance is within a fraction of the smallest, or distance + λ·α
        for frac in (0.02, 0.05, 0.1, 0.2):
            print(
                f"  within {frac:<4}",
                pick(name, lambda m, frac=frac: np.where(arr(m, "full") <= arr(m, "full").min() * (1 + frac), alphas, 1e9)),
            )
        for lam in (0.1, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 5.0):
            print(f"  full+{lam:<4}α", pick(name, lambda m, lam=lam: arr(m, "full") + lam * alphas))
        for lam in (0.1, 0.2, 0.3, 0.5):  # relative: distance × (1 + λα)
            print(f"  full×(1+{lam}α)", pick(name, lambda m, lam=lam: arr(m, "full") * (1 + lam * alphas)))
        for lam in (0.25, 0.5):
            print(f"  full-{lam}src", pick(name, lambda m, lam=lam: arr(m, "full") - lam * arr(m, "to_source")))


if __name__ == "__main__":
    from trial_cli import run_trial

    run_trial(__doc__, collect, report, (str, int, str))
