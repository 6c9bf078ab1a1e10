"""Engine soak: thousands of α changes and hundreds of mode switches, with the memory curve.

:func:`run_soak` drives loaded explorers (the shipped chair and table ones, say) through
``alpha_changes`` α values in blocks of ``alpha_changes // mode_switches``: each block
begins with a mode switch (attribute, text and sketch directions in turn, rotating over the
started shapes of both categories), its first α is decoded at the preview resolution, the
others at a coarser grid (``low_resolution``, 33³ by default, to keep the run short), and
its last α goes back to an earlier one of the block (a decode-cache hit, as when the slider
returns).

Memory is sampled every ``record_every`` steps after ``gc.collect()`` and glibc's
``malloc_trim(0)``. The criterion is the growth of the process's anonymous resident
memory (``RssAnon``: heap and buffers, what a leak grows) from the sample after
``warmup`` steps (the decode caches are full by then) to the last one. Recorded beside
it: total RSS (``/proc/self/statm``; its file-backed part is libraries and mapped weights,
which the kernel may drop and fault back in at any time), RSS before the trim (it also
counts the free heap pages glibc keeps for reuse: they grew 14-54 MB over the first few
hundred changes of a run, then stayed put), glibc's heap in use and free, and the
number of Python objects.

scripts/bench/soak_engine.py runs it from the command line (JSON record and PNG curve);
tests/reliability/test_soak.py runs it and checks its figures.
"""

from __future__ import annotations

import ctypes
import gc
import os
import platform
import time
from collections.abc import Callable, Iterable, Mapping
from typing import TYPE_CHECKING, Any

import cv2
import numpy as np

from core.explore.contract import MODES, Direction, DirectionSpec, Mode, StartResult

if TYPE_CHECKING:
    from core.explore.explorer import Explorer

MAX_GROWTH_MB = 50.0


def rss_mb() -> float:
    """This process's resident set size in MB (Linux ``/proc/self/statm``)."""
    with open("/proc/self/statm") as fh:
        resident_pages = int(fh.read().split()[1])
    return resident_pages * os.sysconf("SC_PAGE_SIZE") / 2**20


class _MallInfo2(ctypes.Structure):
    _names = ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks", "fordblks", "keepcost")
    _fields_ = [(n, ctypes.c_size_t) for n in _names]


def heap_mb() -> dict[str, float]:
    """glibc's view of the C heap (``mallinfo2``): bytes in use and bytes freed but kept; {} elsewhere.

    RSS growth with flat in-use bytes is the allocator keeping freed pages (fragmentation),
    not a leak.
    """
    try:
        libc = ctypes.CDLL(None)
        libc.mallinfo2.restype = _MallInfo2
    except (OSError, AttributeError):
        return {}
    info = libc.mallinfo2()
    return {"heap_in_use_mb": round((info.uordblks + info.hblkhd) / 2**20, 2), "heap_free_mb": round(info.fordblks / 2**20, 2)}


def rss_parts_mb() -> dict[str, float]:
    """The resident set split as the kernel counts it (``/proc/self/status``): anonymous
    memory (the heap: what a leak grows) and file-backed pages (libraries, mapped weights,
    which the kernel may drop and fault back in at any time)."""
    parts = {}
    with open("/proc/self/status") as fh:
        for line in fh:
            key, _, value = line.partition(":")
            if key in ("RssAnon", "RssFile", "RssShmem"):
                parts[f"{key[3:].lower()}_mb"] = round(int(value.split()[0]) / 1024, 2)
    return parts


def _malloc_trim() -> bool:
    """Give the pages glibc holds as free heap back to the system (``malloc_trim(0)``)."""
    try:
        return bool(ctypes.CDLL(None).malloc_trim(0))
    except (OSError, AttributeError):
        return False


def _point(step: int, trim: bool = True) -> dict[str, Any]:
    """One sample of the curve: RSS as the allocator left it (``rss_untrimmed_mb``), then, after
    ``malloc_trim``, what the process holds (``rss_mb``, the soak's measure), with its parts."""
    gc.collect()
    untrimmed = rss_mb()
    if trim:
        _malloc_trim()
    return {
        "step": step,
        "rss_mb": round(rss_mb(), 2),
        "rss_untrimmed_mb": round(untrimmed, 2),
        **rss_parts_mb(),
        **heap_mb(),
        "python_objects": len(gc.get_objects()),
    }


def _text_target(ex: Explorer, start: StartResult, rng: np.random.Generator) -> str:
    """A target sentence that differs from the start's description (so T != T')."""
    from core.vl.prompts import category_prompt, phrases

    table = phrases(ex.category)
    names = list(table)
    rng.shuffle(names)
    for a in names:
        has, lacks = table[a]
        phrase = lacks[0] if start.present.get(a) else has[0]
        joiner = " " if phrase.startswith("without ") else " with "
        target = category_prompt(ex.category) + joiner + phrase
        if target.strip().lower() != start.description.strip().lower():
            return target
    return f"a tall {ex.category}"


def _edited_sketch(start: StartResult, rng: np.random.Generator) -> np.ndarray:
    """The start's sketch with one random ink stroke added."""
    sketch = start.sketch.copy()
    size = sketch.shape[0]
    p0 = tuple(int(v) for v in rng.integers(size // 8, size - size // 8, 2))
    p1 = tuple(int(v) for v in rng.integers(size // 8, size - size // 8, 2))
    cv2.line(sketch, p0, p1, 0, 3)
    return sketch


def _spec(ex: Explorer, start: StartResult, mode: Mode, rng: np.random.Generator) -> DirectionSpec:
    """A random request in ``mode``: one or two attributes, a target sentence, or a stroke added."""
    if mode == "attribute":
        k = int(rng.integers(1, 3))
        chosen = rng.choice(len(ex.attributes), size=k, replace=False)
        weights = {ex.attributes[i]: float(rng.choice([-1.0, -0.5, 0.5, 1.0])) for i in chosen}
        return DirectionSpec("attribute", weights=weights)
    if mode == "text":
        return DirectionSpec("text", target=_text_target(ex, start, rng))
    return DirectionSpec("sketch", sketch=_edited_sketch(start, rng))


def _direction(ex: Explorer, start: StartResult, mode: Mode, rng: np.random.Generator) -> Direction:
    return ex.direction(_spec(ex, start, mode, rng), start)


def load_explorers(categories: Iterable[str] = ("chair", "table")) -> dict[str, Explorer]:
    from core.explore import load_explorer

    return {c: load_explorer(c) for c in categories}


def run_soak(
    explorers: Mapping[str, Explorer],
    alpha_changes: int = 2000,
    mode_switches: int = 200,
    shapes_per_category: int = 2,
    warmup: int = 200,
    record_every: int = 100,
    low_resolution: int = 33,
    seed: int = 0,
    trim: bool = True,
    log: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Drive the explorers through the soak; the figures as a JSON-ready dict.

    Raises whatever the engine raises: a soak step never swallows an error.
    """
    if mode_switches < 1 or alpha_changes < mode_switches:
        raise ValueError("need at least one mode switch and one α change per switch")
    rng = np.random.default_rng(seed)
    t_begin = time.perf_counter()
    starts = []
    for ex in explorers.values():
        for shape in ex.demo_shapes(shapes_per_category):
            starts.append((ex, ex.start(shape)))
    setup_s = time.perf_counter() - t_begin
    per_block = alpha_changes // mode_switches
    curve = [_point(0, trim)]
    counts = {"preview": 0, "low": 0, "cache_hits": 0, "empty_meshes": 0}
    switches = {m: 0 for m in MODES}
    categories_seen: dict[str, int] = {}
    step = 0
    t0 = time.perf_counter()
    for block in range(mode_switches):
        ex, start = starts[block % len(starts)]
        mode = MODES[block % len(MODES)]
        direction = _direction(ex, start, mode, rng)
        switches[mode] += 1
        categories_seen[ex.category] = categories_seen.get(ex.category, 0) + 1
        lo, hi = ex.alpha_range(mode)
        n = per_block if block < mode_switches - 1 else alpha_changes - step  # the last block takes the rest
        alphas = [float(a) for a in rng.uniform(lo, hi, n)]
        if n >= 3:
            alphas[-1] = alphas[1]  # back to an earlier α: served from the decode cache
        for j, alpha in enumerate(alphas):
            resolution = "preview" if j == 0 else low_resolution
            hit = j == n - 1 and n >= 3
            mesh = ex.mesh_at(start, direction, alpha, resolution)
            if not np.all(np.isfinite(mesh.vertices)):
                raise AssertionError(f"step {step}: non-finite vertices at α={alpha}")
            counts["preview" if resolution == "preview" else "low"] += 1
            counts["cache_hits"] += int(hit)
            counts["empty_meshes"] += int(len(mesh.faces) == 0)
            step += 1
            if step % record_every == 0 or step == alpha_changes:
                curve.append(_point(step, trim))
                if log is not None:
                    log(_log_line(curve[-1], time.perf_counter() - t0))
    soak_s = time.perf_counter() - t0
    key = "anon_mb" if "anon_mb" in curve[-1] else "rss_mb"  # the criterion: the process's own memory
    at_warmup = next(p[key] for p in curve if p["step"] >= warmup)
    end = curve[-1][key]
    cache = {c: {"entries": len(ex._cache), "limit": ex.cfg.cache_size} for c, ex in explorers.items()}
    return {
        "alpha_changes": step,
        "mode_switches": sum(switches.values()),
        "switches_by_mode": switches,
        "switches_by_category": categories_seen,
        "starts": len(starts),
        "resolutions": {"first_of_block": "preview", "others": low_resolution},
        "counts": counts,
        "warmup_steps": warmup,
        "measure": ("anonymous RSS (RssAnon)" if key == "anon_mb" else "RSS")
        + (" after gc.collect() and malloc_trim(0)" if trim else " after gc.collect()"),
        "warmup_mb": at_warmup,
        "end_mb": end,
        "max_after_warmup_mb": max(p[key] for p in curve if p["step"] >= warmup),
        "growth_mb": round(end - at_warmup, 2),
        "rss_start_mb": curve[0]["rss_mb"],
        "rss_warmup_mb": next(p["rss_mb"] for p in curve if p["step"] >= warmup),
        "rss_end_mb": curve[-1]["rss_mb"],
        "rss_growth_mb": _growth(curve, warmup, "rss_mb"),
        "file_growth_mb": _growth(curve, warmup, "file_mb"),
        "untrimmed_growth_mb": _growth(curve, warmup, "rss_untrimmed_mb"),
        "untrimmed_max_after_warmup_mb": max(p["rss_untrimmed_mb"] for p in curve if p["step"] >= warmup),
        "heap_in_use_growth_mb": _growth(curve, warmup, "heap_in_use_mb"),
        "python_objects_growth": _growth(curve, warmup, "python_objects"),
        "max_growth_mb": MAX_GROWTH_MB,
        "decode_cache": cache,
        "setup_s": round(setup_s, 1),
        "soak_s": round(soak_s, 1),
        "curve": curve,
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "omp_threads": os.environ.get("OMP_NUM_THREADS"),
        },
        "seed": seed,
    }


def _log_line(p: dict[str, Any], seconds: float) -> str:
    nan = float("nan")
    return (
        f"step {p['step']:5d}  rss {p['rss_mb']:8.1f} MB (anon {p.get('anon_mb', nan):7.1f}, file {p.get('file_mb', nan):6.1f})  "
        f"heap in use {p.get('heap_in_use_mb', nan):8.1f} MB  free {p.get('heap_free_mb', nan):7.1f} MB  "
        f"objects {p['python_objects']:8d}  {seconds:6.1f} s"
    )


def _growth(curve: list[dict[str, Any]], warmup: int, key: str) -> float | None:
    if key not in curve[-1]:
        return None
    at_warmup = next(p[key] for p in curve if p["step"] >= warmup)
    return round(curve[-1][key] - at_warmup, 2)
