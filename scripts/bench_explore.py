#!/usr/bin/env python
"""Exploration engine: quality of each mode on held-out cases, and speed (medians, 2 cores).

Quality (issue "Exploration engine"): attribute mode ≥ 80% success, text ≥ 65%, sketch mode
(auto α) IoU with toggle(S, A) ≥ 0.7; adding and removing parts; the judge's own accuracy.
Speed: start ≤ 2 s, one α preview ≤ 60 ms, 8 candidates at final resolution ≤ 3 s,
automatic α over 16 candidates ≤ 4 s.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from core.explore import load_explorer
from core.explore.evaluate import cases, judge_accuracy, run_case, summarise
from core.shapes import toggle
from core.sketch import render_sketch


def speed(ex, repeats: int = 5) -> dict:
    shapes = ex.demo_shapes(repeats)
    starts, previews, finals, autos = [], [], [], []
    for s in shapes:
        t0 = time.perf_counter()
        st = ex.start(s)
        starts.append(time.perf_counter() - t0)
        d = ex.attribute_direction(ex.attributes[0])
        for a in np.linspace(0.05, 1.0, 7):  # new α each time: no cache hits
            t0 = time.perf_counter()
            ex.mesh_at(st, d, float(a) + 0.001 * len(previews), "preview")
            previews.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        ex.candidates(st, ex.attribute_direction({ex.attributes[1]: 1.0}), 8, "final")
        finals.append(time.perf_counter() - t0)
        edited = render_sketch(toggle(s, ex.attributes[2]))
        t0 = time.perf_counter()
        ex.auto_alpha(st, ex.sketch_direction(st, edited), edited, n=16)
        autos.append(time.perf_counter() - t0)
    med = lambda x: round(float(np.median(x)), 4)
    return {"start_s": med(starts), "preview_ms": round(1000 * float(np.median(previews)), 1),
            "candidates8_final_s": med(finals), "auto_alpha16_s": med(autos), "repeats": len(shapes),
            "threads": torch.get_num_threads()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--categories", nargs="+", default=["chair", "table"])
    parser.add_argument("--cases", type=int, default=25, help="cases per category and direction (add, remove)")
    parser.add_argument("--speed-repeats", type=int, default=5, help="0 skips the speed benchmark")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    out = {}
    for c in args.categories:
        ex = load_explorer(c)
        cs = cases(c, args.cases, args.cases) if args.cases else []
        rows = [run_case(ex, k) for k in tqdm(cs, desc=f"{c} cases")]
        out[c] = {"modes": summarise(rows), "judge_accuracy": judge_accuracy(ex, cs[:20]) if cs else None,
                  "co_optimization": {k: v for k, v in ex.manifest["metrics"].items() if k.startswith(("iou", "co_opt"))},
                  "speed": speed(ex, args.speed_repeats) if args.speed_repeats else None, "rows": rows}
        print(json.dumps({k: v for k, v in out[c].items() if k != "rows"}, indent=2), flush=True)
    if args.json:
        args.json.write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
