"""The benchmark's output folder: bench.json, report.md and its PNG figures."""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from core.bench.measures import FD_COMPONENTS
from core.bench.run import METHODS, PERTURB_VOXELS, TARGETS
from core.explore.contract import MODES
from core.shapes import toggle
from core.shapes.mesh import grid_to_mesh, shape_mesh

KEY = {"attribute": "success_x_preservation", "text": "success_x_preservation", "sketch": "gt_iou"}
LABEL = {"success_x_preservation": "success × preservation", "gt_iou": "IoU with toggle(S, A)"}


def _fmt(x) -> str:
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float) and math.isnan(x):
        return "–"
    return f"{x:.3f}" if isinstance(x, float) else str(x)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


@contextmanager
def _figure(path: Path, *grid: int, figsize: tuple[float, float]) -> Iterator[tuple]:
    """A figure of ``plt.subplots(*grid)`` at 110 dpi, as (figure, axes); when the block
    ends it is laid out tightly and saved to ``path``, and closed either way."""
    plt = _plt()
    fig, axes = plt.subplots(*grid, figsize=figsize, dpi=110)
    try:
        yield fig, axes
        fig.tight_layout()
        fig.savefig(path)
    finally:
        plt.close(fig)


def bar_charts(bench: dict, out: Path) -> list[str]:
    names = []
    cats = list(bench["categories"])
    for mode in MODES:
        key = KEY[mode]
        methods = METHODS[mode]
        name = f"bars_{mode}.png"
        with _figure(out / name, figsize=(3.2 + 1.6 * len(cats), 3.2)) as (_, ax):
            width = 0.8 / len(methods)
            for i, m in enumerate(methods):
                x = np.arange(len(cats)) + (i - (len(methods) - 1) / 2) * width
                default = [bench["categories"][c][mode][m][key] for c in cats]
                best = [bench["categories"][c][mode][m]["best_alpha"][key] for c in cats]
                ax.bar(x, best, width * 0.92, color=f"C{i}", alpha=0.3)
                ax.bar(x, default, width * 0.92, color=f"C{i}", label=m)
            ax.set_xticks(np.arange(len(cats)), cats)
            ax.set_ylim(0, 1)
            ax.set_ylabel(LABEL[key])
            ax.set_title(f"{mode} mode (solid: default α, light: best α among candidates)", fontsize=9)
            ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        names.append(name)
    return names


def alpha_curves(bench: dict, out: Path) -> list[str]:
    names = []
    for cat, res in bench["categories"].items():
        name = f"alpha_{cat}.png"
        with _figure(out / name, 1, 3, figsize=(10, 3)) as (_, axes):
            for ax, mode in zip(axes, MODES, strict=True):
                key = KEY[mode]
                for i, m in enumerate(METHODS[mode]):
                    curve = res["curves"][mode].get(m)
                    if curve:
                        ax.plot([p["alpha"] for p in curve], [p[key] for p in curve], "o-", color=f"C{i}", label=m)
                    else:  # α-free methods: a level line
                        ax.axhline(res[mode][m][key], color=f"C{i}", ls="--", label=m)
                ax.set_title(f"{cat}: {mode}", fontsize=9)
                ax.set_xlabel("α")
                ax.set_ylabel(LABEL[key], fontsize=8)
                ax.set_ylim(0, 1)
                ax.legend(fontsize=7)
        names.append(name)
    return names


def example_strips(bench: dict, extras: dict, out: Path, size: int = 150) -> list[str]:
    """Per category, one case: input and ground truth, then every method's result at its default α."""
    from core.sketch import render_shaded

    names = []
    for cat, ex in extras.items():
        shape, attr = ex["shape"], ex["attribute"]
        fixed = [
            ("input S", render_shaded(shape_mesh(shape, 96), size=size, category=cat)),
            (f"toggle(S, {attr})", render_shaded(shape_mesh(toggle(shape, attr), 96), size=size, category=cat)),
        ]
        cols = 2 + max(len(v) for v in METHODS.values())
        name = f"examples_{cat}.png"
        with _figure(out / name, len(MODES), cols, figsize=(1.7 * cols, 1.9 * len(MODES))) as (fig, axes):
            for r, mode in enumerate(MODES):
                panels = list(fixed)
                for m in METHODS[mode]:
                    mesh = grid_to_mesh(ex["grids"][mode][m])
                    img = (
                        render_shaded(mesh, size=size, category=cat)
                        if len(mesh.faces)
                        else np.full((size, size, 3), 255, np.uint8)
                    )
                    panels.append((m, img))
                for c in range(cols):
                    ax = axes[r, c]
                    ax.axis("off")
                    if c < len(panels):
                        ax.imshow(panels[c][1])
                        ax.set_title(panels[c][0] if c >= 2 else (f"{mode}: " if c == 0 else "") + panels[c][0], fontsize=7)
            fig.suptitle(f"{cat}: {'add' if ex['add'] else 'remove'} {attr} (seed {shape.seed})", fontsize=9)
        names.append(name)
    return names


def markdown(bench: dict, figures: dict[str, list[str]]) -> str:
    cfg = bench["config"]
    lines = [
        f"# Exploration benchmark{' (quick)' if bench['quick'] else ''}",
        "",
        (
            f"`clipxplore bench{' --quick' if bench['quick'] else ''}`: {cfg['cases']} held-out cases per category "
            f"(half additions, half removals, cycling over attributes), judged exactly against toggle(S, A) at 64³. "
            f"Seed {cfg['seed']}; {bench['seconds']:.0f} s on {bench['machine']['cpus']} CPUs "
            f"(load average at the end {bench['machine']['load_average']})."
        ),
        "",
        (
            "Measures: **success** — the result looks like toggle(S, A) rather than S inside A's part region; "
            "**preservation** — share of the other attributes kept as toggle(S, A) has them (same test, T as reference); "
            "**gt_iou** — IoU with "
            "toggle(S, A); **clip_s** — cosine of the result's sketch embedding with E_T(T') (text) or E_I(I') (sketch); "
            f"**fd** — Fréchet distance between Gaussian fits of VL sketch embeddings of the results and of "
            f"{cfg['fd_reference']} dataset sketches, in the reference's top {FD_COMPONENTS} principal axes (the paper's "
            "FID needs Inception weights, which cannot be had offline; lower is closer to the dataset). "
            f"**best α**: the best of {cfg['alphas']} candidates along the trajectory and the default (what a user picking "
            "among candidates gets; chosen by the exact judge, so it is an upper bound)."
        ),
        "",
        "## Targets",
        "",
    ]
    bars = [(mode, k, v) for mode, b in TARGETS.items() for k, v in b.items()]
    lines += [
        "| category | " + " | ".join(f"{mode} {k} ≥ {v}" for mode, k, v in bars) + " | ours ahead of every baseline |",
        "|---|" + "---|" * (len(bars) + 1),
    ]
    met = 0
    for cat, t in bench["targets"].items():
        ahead = all(v["ahead"] for mode in MODES for v in t[mode]["ahead_of_baselines"].values())
        behind = [f"{mode}/{m}" for mode in MODES for m, v in t[mode]["ahead_of_baselines"].items() if not v["ahead"]]
        cells = [f"{_fmt(t[mode][k]['value'])} {'✓' if t[mode][k]['met'] else '✗'}" for mode, k, _ in bars if k in t[mode]]
        met += sum(bool(t[mode][k]["met"]) for mode, k, _ in bars if k in t[mode])
        lines.append(f"| {cat} | {' | '.join(cells)} | {'✓' if ahead else '✗ behind: ' + ', '.join(behind)} |")
    lines += ["", f"{met} of {len(bars) * len(bench['targets'])} bars met."]
    lines += [
        "",
        "Targets: "
        + "; ".join(f"{m}: " + ", ".join(f"{k} ≥ {v}" for k, v in b.items()) for m, b in TARGETS.items())
        + "; and ours ahead on success × preservation (sketch: gt_iou) of every baseline of its mode.",
        "",
    ]
    autos = {cat: res["auto_alpha"] for cat, res in bench["categories"].items() if "auto_alpha" in res}
    if autos:
        lines += [
            "## Automatic α",
            "",
            "Sketch mode, ours: success at the automatic α against the best single α for every case, over the same "
            "candidates (the bar: automatic α at least as good).",
            "",
            "| category | automatic α | best fixed α | its success | met |",
            "|---|---|---|---|---|",
        ]
        lines += [
            f"| {cat} | {_fmt(a['success'])} | {_fmt(a['best_fixed_alpha'])} | {_fmt(a['best_fixed_success'])} | "
            f"{'✓' if a['met'] else '✗'} |"
            for cat, a in autos.items()
        ]
        lines.append("")
    for cat, res in bench["categories"].items():
        lines += [f"## {cat}", ""]
        if "attribute_basis" in res:
            lines += [
                (
                    "Attribute mode, ours: each attribute's calibrated basis and gain per sign, mostly the "
                    f"{res['attribute_basis']} "
                    "directions (the bundle's calibration chose them); ours_other_basis: the other basis for every attribute, "
                    "one class gap per unit of α, an ablation."
                ),
                "",
            ]
        lines += [
            (
                "Sketch mode, ours: the edit decoded where the drawing changed (F(c̃ + αΔ)'s features there, F(c̃)'s elsewhere); "
                "ours_global: the paper's D_S(F(c̃ + αΔ)) everywhere, with its own automatic α, an ablation; "
                "no_edit: D_S(F(c̃)) unedited, a reference for gt_iou (it does not make the edit), not a baseline."
            ),
            "",
        ]
        lines += [
            "| mode | method | α | success | preservation | s × p | gt_iou | clip_s | fd | best α: s × p | best α: gt_iou |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for mode in MODES:
            for m in METHODS[mode]:
                r = res[mode][m]
                lines.append(
                    f"| {mode} | {m} | {_fmt(r['alpha'])} | {_fmt(r['success'])} | {_fmt(r['preservation'])} | "
                    f"{_fmt(r['success_x_preservation'])} | {_fmt(r['gt_iou'])} | {_fmt(r.get('clip_s'))} | {_fmt(r['fd'])} | "
                    f"{_fmt(r['best_alpha']['success_x_preservation'])} | {_fmt(r['best_alpha']['gt_iou'])} |"
                )
        lines += [
            "",
            "Adding vs removing (ours, default α): "
            + "; ".join(
                f"{mode} "
                + ", ".join(
                    f"{k} success {_fmt(v['success'])} / gt_iou {_fmt(v['gt_iou'])}"
                    for k, v in res[mode]["ours"]["by_direction"].items()
                )
                for mode in MODES
            )
            + ".",
            "",
        ]
        rc = res["recon"]
        lines += [
            (
                f"Model analysis (reconstruction IoU with S): shape space alone D_S(E_S(S)) **{_fmt(rc['shape_space_iou'])}**, "
                f"from c = E_I(I) **{_fmt(rc['mapper_iou'])}**, from c̃ (co-optimized) **{_fmt(rc['coopt_iou'])}**. "
                f"Judge accuracy on the cases' exact shapes S / toggle(S, A) under smooth SDF noise of {PERTURB_VOXELS} voxel: "
                f"**{_fmt(res['judge_accuracy'])}**; on their shape-space reconstructions D_S(E_S(S)) / D_S(E_S(toggle(S, A))): "
                f"**{_fmt(res['judge_accuracy_reconstructed'])}** "
                "(where the shape space loses or blurs the part, no method can show it). "
                f"{res['seconds']:.0f} s."
            ),
            "",
        ]
        for name in figures.get(cat, []):
            lines += [f"![{name}]({name})", ""]
    lines += ["## Figures", ""] + [f"![{n}]({n})" for n in figures.get("_modes", [])] + [""]
    if bench["speed_ms"]:
        s = bench["speed_ms"]
        lines += [
            "## Speed",
            "",
            (
                f"Medians in ms on {bench['speed_category']} shapes ({bench['config']['speed_repeats']} shapes; "
                f"{bench['machine']['cpus']} CPUs, {bench['machine']['torch_threads']} torch threads, "
                f"torch {bench['machine']['torch']}):"
            ),
            "",
            "| stage | ms |",
            "|---|---|",
        ]
        lines += [f"| {k} | {v:.1f} |" for k, v in s.items()]
        lines.append("")
    return "\n".join(lines)


def write_report(bench: dict, extras: dict, out: Path, figures: bool = True) -> Path:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench.json").write_text(json.dumps(bench, indent=1, default=float))
    figs: dict[str, list[str]] = {}
    if figures:
        figs["_modes"] = bar_charts(bench, out)
        alphas = alpha_curves(bench, out)
        strips = example_strips(bench, extras, out)
        for cat in bench["categories"]:
            figs[cat] = [n for n in strips + alphas if n.endswith(f"_{cat}.png")]
    (out / "report.md").write_text(markdown(bench, figs))
    return out
