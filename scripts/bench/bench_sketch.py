#!/usr/bin/env python
"""Benchmark the sketch renderer: one sketch of a ~50k-triangle mesh, and batch throughput.

Targets (docs/sketch.md): one 256 px sketch of a 50k-triangle mesh in <= 30 ms (median),
5,000 sketches of generated shapes in <= 3 minutes using both cores. The batch is
measured on ``--batch`` shapes (500 by default, pool start-up included) and
extrapolated linearly to 5,000; the table says so.

    .venv/bin/python scripts/bench/bench_sketch.py            # table
    .venv/bin/python scripts/bench/bench_sketch.py --json     # machine-readable
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402
import trimesh  # noqa: E402

from core.sketch import render_sketch, render_sketches  # noqa: E402

TARGET_ONE_MS = 30.0
TARGET_BATCH_S = 180.0
BATCH_TARGET_COUNT = 5000
MC_RESOLUTION = 110  # grid for the marching-cubes test mesh: about 50k triangles


def big_mesh() -> trimesh.Trimesh:
    """About 50k triangles: a fine torus and a fine sphere, in the unit cube."""
    torus = trimesh.creation.torus(0.28, 0.1, major_sections=176, minor_sections=84)
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=0.16)
    sphere.apply_translation((0.0, 0.18, 0.0))
    return trimesh.util.concatenate([torus, sphere])


def marching_cubes_mesh() -> trimesh.Trimesh:
    """A marching-cubes mesh (about 50k triangles) of two interlocking tori."""
    from skimage.measure import marching_cubes

    ax = np.linspace(-0.5, 0.5, MC_RESOLUTION)
    x, y, z = np.meshgrid(ax, ax, ax, indexing="ij")
    d1 = np.sqrt((np.sqrt(x**2 + z**2) - 0.3) ** 2 + y**2) - 0.08
    d2 = np.sqrt((np.sqrt(x**2 + y**2) - 0.25) ** 2 + z**2) - 0.06
    verts, faces, _, _ = marching_cubes(np.minimum(d1, d2), 0.0, spacing=(ax[1] - ax[0],) * 3)
    return trimesh.Trimesh(verts - 0.5, faces)


def median_ms(fn, repeats: int) -> tuple[float, float]:
    fn()  # warm caches and imports
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t) * 1e3)
    return statistics.median(times), min(times)


def batch_shapes(n: int) -> tuple[list, str]:
    from core.shapes import CATEGORIES, generate

    return [generate(CATEGORIES[i % len(CATEGORIES)], i // len(CATEGORIES)) for i in range(n)], "core.shapes"


def _prebuilt(objs: list) -> tuple[list, list]:
    """(vertices, faces) pairs and views for the objects, meshed outside the timed run."""
    from core.sketch import canonical_view
    from core.sketch.render import as_mesh

    meshes, views = [], []
    for obj in objs:
        m = as_mesh(obj)
        meshes.append((m.vertices, m.faces))
        views.append(canonical_view(m.category))
    return meshes, views


def _batch_row(case: str, elapsed: float, n: int) -> dict:
    per = elapsed / n
    projected = per * BATCH_TARGET_COUNT
    return {
        "case": case + ", pool start included",
        "total_s": elapsed,
        "per_sketch_ms": per * 1e3,
        "projected_5000_s": projected,
        "target": f"5000 in <= {TARGET_BATCH_S:.0f} s (measured {n}, x{BATCH_TARGET_COUNT / n:g})",
        "ok": projected <= TARGET_BATCH_S,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=30, help="single-sketch repetitions (median reported)")
    ap.add_argument("--batch", type=int, default=500, help="sketches in the throughput run (extrapolated to 5000)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = ap.parse_args(argv)

    machine = {
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "load_avg_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan"),
    }
    rows = []
    mesh = big_mesh()
    med, best = median_ms(lambda: render_sketch(mesh, size=args.size), args.repeats)
    rows.append(
        {
            "case": f"one sketch, {len(mesh.faces)} triangles (torus + sphere)",
            "median_ms": med,
            "min_ms": best,
            "target": f"<= {TARGET_ONE_MS:.0f} ms",
            "ok": med <= TARGET_ONE_MS,
        }
    )
    mc = marching_cubes_mesh()
    med, best = median_ms(lambda: render_sketch(mc, size=args.size), args.repeats)
    rows.append(
        {
            "case": f"one sketch, {len(mc.faces)} triangles (marching cubes)",
            "median_ms": med,
            "min_ms": best,
            "target": f"<= {TARGET_ONE_MS:.0f} ms",
            "ok": med <= TARGET_ONE_MS,
        }
    )

    objs, source = batch_shapes(args.batch)
    one_shape = objs[0]
    med, best = median_ms(lambda: render_sketch(one_shape, size=args.size), args.repeats)
    rows.append(
        {
            "case": f"one sketch, generated {getattr(one_shape, 'category', 'stand-in')} ({source})",
            "median_ms": med,
            "min_ms": best,
            "target": "",
            "ok": True,
        }
    )
    t = time.perf_counter()
    render_sketches(objs, size=args.size, workers=args.workers)
    elapsed = time.perf_counter() - t
    rows.append(
        _batch_row(
            f"{len(objs)} sketches from Shape records, {args.workers} workers ({source}; includes meshing each shape)",
            elapsed,
            len(objs),
        )
    )
    meshes, views = _prebuilt(objs)
    t = time.perf_counter()
    render_sketches(meshes, views, size=args.size, workers=args.workers)
    elapsed = time.perf_counter() - t
    rows.append(
        _batch_row(f"{len(objs)} sketches from prebuilt meshes, {args.workers} workers (renderer only)", elapsed, len(objs))
    )

    if args.json:
        print(json.dumps({"machine": machine, "results": rows}, indent=2))
        return 0
    load = machine["load_avg_1min"]
    print(f"sketch renderer benchmark: {machine['cpu_count']} cores, 1-min load {load:.2f} before the runs, size {args.size}")
    for r in rows:
        if "median_ms" in r:
            result = f"median {r['median_ms']:.1f} ms (min {r['min_ms']:.1f})"
        else:
            result = f"{r['total_s']:.1f} s, {r['per_sketch_ms']:.1f} ms each -> 5000 in {r['projected_5000_s']:.0f} s"
        print(f"- {r['case']}\n    {result:<58} target {r['target'] or '-':<40} {'ok' if r['ok'] else 'MISSED'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
