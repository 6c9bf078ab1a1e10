"""Trial: should a sketch edit step in the VL space or in the shape space?

On validation cases (I' the sketch of toggle(S, A)) it compares three trajectories, decoded over
the whole cube: ``A_clip``, the engine's D_S(F(c̃ + αΔ)) with Δ = E_I(I') − E_I(I); ``B_zfc``,
the edit moved to shape space, F(c̃) + α (F(E_I(I')) − F(E_I(I))); ``D_zbar``, the same from the
shape's own code z̄. It prints the IoU with toggle(S, A) at the automatic α (drawing distance over
16 candidates) and at the best of those α. Findings: scripts/experiments/README.md.

Usage: .venv/bin/python scripts/experiments/sketch_directions_trial.py CATEGORY N   (N additions + N removals)
"""

import sys

import numpy as np
import torch

from core.explore.evaluate import cases
from core.explore.explorer import load_explorer
from core.explore.judge import JUDGE_RESOLUTION, CaseJudge
from core.shapes import toggle
from core.sketch import drawing_distance, render_sketch

VARIANTS = ("A_clip", "B_zfc", "D_zbar")


def trajectories(ex, st, d) -> dict:
    """Each variant's code as a function of α (the shape-space edit F(c') − F(c) made once)."""
    dz = ex.map(st.clip_code + d.vector) - ex.map(st.clip_code)
    z_opt = ex.map(st.clip_code_opt)
    return {
        "A_clip": lambda alpha: ex.map(st.clip_code_opt + alpha * d.vector),
        "B_zfc": lambda alpha: z_opt + alpha * dz,
        "D_zbar": lambda alpha: st.shape_code + alpha * dz,
    }


def main(category: str, n: int) -> None:
    torch.set_num_threads(2)
    ex = load_explorer(category)
    alphas = ex.candidate_alphas("sketch", 16)
    rows = {k: {"auto": [], "best": [], "add": []} for k in VARIANTS}
    for case in cases(category, n, n, split="val"):
        judge = CaseJudge(case.shape, case.attribute)
        st = ex.start(case.shape)
        edited = render_sketch(toggle(case.shape, case.attribute), size=ex.cfg.sketch_size, category=category)
        d = ex.sketch_direction(st, edited)
        ious = {k: [] for k in VARIANTS}
        dists = {k: [] for k in VARIANTS}
        paths = trajectories(ex, st, d)
        for alpha in alphas:
            for name, z_of in paths.items():
                z = z_of(alpha)
                ious[name].append(judge.gt_iou(ex.space.decode_grid(z, JUDGE_RESOLUTION)))
                mesh = ex.space.extract_mesh(z, "preview")
                dists[name].append(drawing_distance(ex.render_sketch(mesh), edited) if len(mesh.faces) else np.inf)
        for name in VARIANTS:
            rows[name]["auto"].append(ious[name][int(np.argmin(dists[name]))])
            rows[name]["best"].append(max(ious[name]))
            rows[name]["add"].append(case.add)
    for name, r in rows.items():
        add, auto, best = np.array(r["add"]), np.array(r["auto"]), np.array(r["best"])
        print(
            f"{category} {name}: auto {auto.mean():.3f} (add {auto[add].mean():.3f}, remove {auto[~add].mean():.3f}), "
            f"best {best.mean():.3f}"
        )


if __name__ == "__main__":
    if len(sys.argv) < 3 or sys.argv[1] in ("-h", "--help"):
        print(__doc__)
        raise SystemExit(0 if sys.argv[1:2] in (["-h"], ["--help"]) else 2)
    main(sys.argv[1], int(sys.argv[2]))
