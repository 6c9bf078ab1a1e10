#!/usr/bin/env python
"""Benchmark of the shape world: one 64³ SDF grid, and 5,000 grids of a category with both cores.

Prints medians (these machines are noisy); ``--json`` writes them to a file as well.
Targets (issue "Foundation"): one 64³ grid ≤ 20 ms; 5,000 shapes at 64³ ≤ 5 minutes.

    .venv/bin/python scripts/bench/bench_shapes.py [--resolution 64] [--many 5000] [--json OUT.json]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from core.shapes import CATEGORIES, generate, sdf_grid
from core.shapes.dataset import build_dataset, compute_grids


def one_grid(category: str, shapes: int, repeats: int, resolution: int) -> float:
    times = []
    for seed in range(shapes):
        shape = generate(category, seed)
        _ = shape.primitives  # building the record is not part of the grid's cost
        for _ in range(repeats):
            t = time.perf_counter()
            sdf_grid(shape, resolution)
            times.append(time.perf_counter() - t)
    return float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--resolution", type=int, default=64)
    parser.add_argument("--many", type=int, default=5000, help="shapes in the throughput run")
    parser.add_argument("--category", default="chair", help="category of the throughput run")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()

    results = {"resolution": args.resolution, "one_grid_median_ms": {}}
    for category in CATEGORIES:
        ms = 1000 * one_grid(category, shapes=20, repeats=5, resolution=args.resolution)
        results["one_grid_median_ms"][category] = round(ms, 2)
        print(f"one {args.resolution}³ grid, {category:9s} median {ms:7.2f} ms   (target ≤ 20 ms)")
    ds = build_dataset(args.category, args.many, use_cache=False)
    shapes = [s for split in ("train", "val", "test") for s in ds.shapes(split)]
    t = time.perf_counter()
    compute_grids(shapes, args.resolution, workers=args.workers, progress=True)
    total = time.perf_counter() - t
    results["many"] = {"category": args.category, "shapes": len(shapes), "workers": args.workers, "seconds": round(total, 1)}
    print(
        f"{len(shapes)} {args.category} grids at {args.resolution}³ with {args.workers} workers: {total:.1f} s   (target ≤ 300 s)"
    )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2)


if __name__ == "__main__":
    main()
