#!/usr/bin/env python
"""Engine soak: thousands of α changes and hundreds of mode switches, with the memory curve.

Loads the shipped chair and table explorers and runs ``core.bench.soak.run_soak`` on them
(its docstring says what a run does and how the memory is measured); writes the JSON record
and the curve as a PNG.

    .venv/bin/python scripts/bench/soak_engine.py                  # docs/reliability_soak.json + .png
    .venv/bin/python scripts/bench/soak_engine.py --alpha-changes 400 --mode-switches 40 --json /tmp/s.json

tests/reliability/test_soak.py runs the same soak and checks its figures.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from core.bench.soak import MAX_GROWTH_MB, load_explorers, run_soak  # noqa: E402  (the repository on the path first)


def plot(record: dict, out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curve = record["curve"]
    steps = [p["step"] for p in curve]
    fig, ax = plt.subplots(figsize=(7.0, 3.6))
    ax.plot(steps, [p["rss_mb"] for p in curve], marker="o", markersize=2.5, color="#3366aa", label="RSS after malloc_trim")
    if "rss_untrimmed_mb" in curve[-1]:
        ax.plot(
            steps,
            [p["rss_untrimmed_mb"] for p in curve],
            linestyle="--",
            color="#7799cc",
            linewidth=1,
            label="RSS before the trim (with the free heap glibc keeps)",
        )
    if "anon_mb" in curve[-1]:
        ax.plot(
            steps,
            [p["anon_mb"] for p in curve],
            marker="o",
            markersize=2.5,
            color="#cc6633",
            label="anonymous RSS (the criterion)",
        )
    warm = record["warmup_mb"]
    ax.axvline(record["warmup_steps"], color="#999999", linestyle=":", label="end of warm-up")
    ax.axhspan(
        warm,
        warm + record["max_growth_mb"],
        color="#55aa55",
        alpha=0.15,
        label=f"allowed growth ({record['max_growth_mb']:.0f} MB)",
    )
    ax.set_xlabel(f"α changes (mode switch every {record['alpha_changes'] // record['mode_switches']})")
    ax.set_ylabel("MB")
    ax.set_title(
        f"Engine soak: {record['alpha_changes']} α changes, {record['mode_switches']} mode switches, "
        f"growth after warm-up {record['growth_mb']:+.1f} MB\n(criterion: {record['measure']})",
        fontsize=9,
    )
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--alpha-changes", type=int, default=2000)
    p.add_argument("--mode-switches", type=int, default=200)
    p.add_argument("--low-resolution", type=int, default=33)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-trim", action="store_true", help="measure RSS as glibc leaves it (no malloc_trim before each sample)")
    p.add_argument("--json", type=Path, default=REPO / "docs" / "reliability_soak.json")
    p.add_argument("--png", type=Path, default=REPO / "docs" / "reliability_soak.png")
    p.add_argument("--replot", action="store_true", help="only redraw the PNG from the JSON record")
    args = p.parse_args(argv)
    if args.replot:
        print(f"wrote {plot(json.loads(args.json.read_text()), args.png)}")
        return 0
    explorers = load_explorers()
    record = run_soak(
        explorers,
        args.alpha_changes,
        args.mode_switches,
        low_resolution=args.low_resolution,
        seed=args.seed,
        trim=not args.no_trim,
        log=print,
    )
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(record, indent=1) + "\n")
    print(f"wrote {args.json}")
    if args.png:
        print(f"wrote {plot(record, args.png)}")
    print(
        f"{record['measure']}: {record['warmup_mb']:.1f} MB after warm-up, {record['end_mb']:.1f} MB at the end, "
        f"growth {record['growth_mb']:+.1f} MB (limit {MAX_GROWTH_MB:.0f} MB); total RSS {record['rss_warmup_mb']:.1f} -> "
        f"{record['rss_end_mb']:.1f} MB; soak {record['soak_s']:.0f} s"
    )
    return 0 if record["growth_mb"] < MAX_GROWTH_MB else 1


if __name__ == "__main__":
    raise SystemExit(main())
