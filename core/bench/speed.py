"""The bench's speed section and the machine it ran on (``speed_ms`` and ``machine`` in bench.json)."""

from __future__ import annotations

import os
import platform
import time

import numpy as np
import torch

from core.explore.explorer import Explorer
from core.shapes import toggle
from core.shapes.mesh import grid_to_mesh
from core.sketch import render_sketch


def speed(ex: Explorer, repeats: int) -> dict:
    """Medians (ms) for start (with the fit), one preview (composed onto the input, and the paper's whole
    decode beside it), an export at 129³, 8 final candidates and automatic α over 16, split by stage."""
    shapes = ex.demo_shapes(max(repeats, 1))[:repeats]
    t: dict[str, list[float]] = {}

    def add(k, v):
        t.setdefault(k, []).append(1000.0 * v)

    for s in shapes:
        t0 = time.perf_counter()
        st = ex.start(s)
        add("start", time.perf_counter() - t0)
        for k in ("render_s", "encode_s", "co_optimize_s", "fit_s"):
            add("start_" + k[:-2], st.timings[k])
        d = ex.attribute_direction(ex.attributes[0])
        for i, a in enumerate(np.linspace(0.05, 1.0, 7)):  # a new α each time: no cache hits
            alpha = float(a) + 1e-3 * (len(t.get("preview", [])) + i)
            t0 = time.perf_counter()
            ex.mesh_at(st, d, alpha, "preview")
            add("preview", time.perf_counter() - t0)
            code = ex.code_at(st, d, alpha + 5e-4)
            t0 = time.perf_counter()
            z = ex.map(code)
            t1 = time.perf_counter()
            grid = ex.space.decode_grid(z, "preview")
            t2 = time.perf_counter()
            grid_to_mesh(grid)
            t3 = time.perf_counter()
            add("preview_whole_shape", t3 - t0)
            add("preview_map", t1 - t0)
            add("preview_decode", t2 - t1)
            add("preview_marching_cubes", t3 - t2)
        t0 = time.perf_counter()
        ex.mesh_at(st, d, 0.777, "final")
        add("export_129", time.perf_counter() - t0)
        t0 = time.perf_counter()
        ex.candidates(st, ex.attribute_direction({ex.attributes[1]: 1.0}), 8, "final")
        add("candidates_8", time.perf_counter() - t0)
        edited = render_sketch(toggle(s, ex.attributes[2]), size=ex.cfg.sketch_size, category=ex.category)
        t0 = time.perf_counter()
        ex.auto_alpha(st, ex.sketch_direction(st, edited), edited, n=16)
        add("auto_alpha", time.perf_counter() - t0)
    return {k: round(float(np.median(v)), 1) for k, v in t.items()}


def machine() -> dict:
    """What the timings were taken on."""
    try:
        load = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        load = None
    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "torch_threads": torch.get_num_threads(),
        "torch": torch.__version__,
        "load_average": load,
    }
