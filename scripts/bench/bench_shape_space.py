#!/usr/bin/env python
"""Benchmark of the shipped shape spaces: z -> preview mesh, z -> final mesh, E_S on one shape.

Medians over held-out test shapes, float32 on the CPU. Targets (issue "Shape space"):
preview ≤ 50 ms (65³ near the surface), final 129³ ≤ 300 ms, E_S ≤ 20 ms.

    .venv/bin/python scripts/bench/bench_shape_space.py [--shapes N] [--threads 2] [--json OUT.json]
"""

from __future__ import annotations

import argparse
import json
import time
from functools import partial

import numpy as np
import torch

from core.shape_space import SHAPE_SPACE_DIR, load_shape_space
from core.shape_space.meshing import decode_grid
from core.shapes import CATEGORIES, sdf_grid
from core.shapes.dataset import build_dataset


def _median_ms(fn, items, repeats=3) -> float:
    times = []
    for item in items:
        for _ in range(repeats):
            t = time.perf_counter()
            fn(item)
            times.append(time.perf_counter() - t)
    return 1000 * float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--shapes", type=int, default=10)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    results = {}
    for category in CATEGORIES:
        if not (SHAPE_SPACE_DIR / category / "manifest.json").exists():
            continue
        space = load_shape_space(category)
        ds = build_dataset(category, space.manifest["dataset"]["n"], seed=space.manifest["dataset"]["seed"], use_cache=False)
        shapes = ds.shapes("test")[: args.shapes]
        grids = [sdf_grid(s, space.config.input_resolution)[None] for s in shapes]
        codes = [space.encode_grids(g)[0] for g in grids]
        evaluated = [decode_grid(space.net.decoder, z, space.meshing.preview, space.meshing)[1]["evaluated"] for z in codes]
        r = {
            "encode_ms": _median_ms(space.encode_grids, grids),
            "preview_ms": _median_ms(partial(space.extract_mesh, resolution="preview"), codes),
            "final_ms": _median_ms(partial(space.extract_mesh, resolution="final"), codes, repeats=1),
            "preview_resolution": space.meshing.preview,
            "final_resolution": space.meshing.final,
            "preview_decoder_points_median": int(np.median(evaluated)),
        }
        results[category] = r
        print(
            f"{category:9s} E_S {r['encode_ms']:6.1f} ms   preview {r['preview_ms']:6.1f} ms   final {r['final_ms']:6.1f} ms   "
            f"(preview decodes {r['preview_decoder_points_median']} of {space.meshing.preview**3} points)"
        )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2)


if __name__ == "__main__":
    main()
