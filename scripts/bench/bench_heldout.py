#!/usr/bin/env python
"""The held-out pens and phrasings (core.bench.heldout) on the shipped bundles: JSON and a summary.

OMP_NUM_THREADS=1 .venv/bin/python scripts/bench/bench_heldout.py --shapes 8 --out /tmp/heldout.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))


def main(argv: list[str] | None = None) -> int:
    from core.bench.heldout import heldout_shapes, load_phrasings, pen_rows, phrasing_rows, summarise
    from core.explore import load_explorer
    from core.shapes import CATEGORIES
    from core.threads import torch_threads

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--shapes", type=int, default=8, help="held-out test shapes per category (default 8)")
    parser.add_argument("--categories", nargs="*", default=list(CATEGORIES))
    parser.add_argument("--only", choices=("pens", "phrasings"), default=None)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    phrasings = load_phrasings()
    result: dict = {"shapes": args.shapes, "categories": {}}
    t0 = time.perf_counter()
    with torch_threads(1):
        for cat in args.categories:
            ex = load_explorer(cat)
            shapes = heldout_shapes(cat, args.shapes)
            rows_p = [] if args.only == "pens" else phrasing_rows(ex, shapes, phrasings[cat], print)
            rows_s = [] if args.only == "phrasings" else pen_rows(ex, shapes, print)
            result["categories"][cat] = {"summary": summarise(rows_p, rows_s), "phrasings": rows_p, "pens": rows_s}
            print(cat, json.dumps(result["categories"][cat]["summary"]), flush=True)
    result["seconds"] = round(time.perf_counter() - t0, 1)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    print(f"wrote {args.out} in {result['seconds']:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
