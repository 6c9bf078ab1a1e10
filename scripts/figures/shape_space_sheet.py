#!/usr/bin/env python
"""Figure of each shipped shape space: inputs vs reconstructions, and an interpolation strip.

Writes docs/shape_space.png (or --out); needs the shipped shape spaces.

    .venv/bin/python scripts/figures/shape_space_sheet.py [--out docs/shape_space.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from figures import picture, plt, save  # figures selects the Agg backend before pyplot loads

from core.shape_space import SHAPE_SPACE_DIR, load_shape_space
from core.shapes import CATEGORIES, primitive_mesh
from core.shapes.dataset import build_dataset
from core.sketch import canonical_view, render_shaded

COLUMNS = 5


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("docs/shape_space.png"))
    parser.add_argument("--size", type=int, default=200)
    args = parser.parse_args()
    cats = [c for c in CATEGORIES if (SHAPE_SPACE_DIR / c / "manifest.json").exists()]
    fig, axes = plt.subplots(3 * len(cats), COLUMNS, figsize=(2.0 * COLUMNS, 2.1 * 3 * len(cats)), squeeze=False)
    for r, category in enumerate(cats):
        space = load_shape_space(category)
        view = canonical_view(category)
        test = build_dataset(
            category, space.manifest["dataset"]["n"], seed=space.manifest["dataset"]["seed"], use_cache=False
        ).shapes("test")
        shapes = test[:COLUMNS]
        codes = [space.encode_shape(s) for s in shapes]
        rows = [
            ([render_shaded(primitive_mesh(s), view, args.size) for s in shapes], "input"),
            ([render_shaded(space.extract_mesh(z, "final"), view, args.size) for z in codes], "D_S(E_S(S))"),
            (
                [
                    render_shaded(space.extract_mesh((1 - t) * codes[0] + t * codes[1], "preview"), view, args.size)
                    for t in np.linspace(0, 1, COLUMNS)
                ],
                "interpolation",
            ),
        ]
        for k, (images, title) in enumerate(rows):
            for c, img in enumerate(images):
                ax = axes[3 * r + k, c]
                picture(ax, img)
                if c == 0:
                    ax.set_ylabel(f"{category}\n{title}", fontsize=8)
                if k == 2:
                    ax.set_title(f"t = {c / (COLUMNS - 1):.2f}", fontsize=7)
    save(fig, args.out, dpi=100, pad=0.3)


if __name__ == "__main__":
    main()
