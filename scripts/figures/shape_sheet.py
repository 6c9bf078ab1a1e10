#!/usr/bin/env python
"""Contact sheet of the shape world: a grid of shaded shapes per category, attributes as captions.

Writes docs/shape_world.png (or --out). Rendered by the project's own rasteriser, so it
needs no display.

    .venv/bin/python scripts/figures/shape_sheet.py [--out docs/shape_world.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from figures import picture, plt, save  # figures selects the Agg backend before pyplot loads

from core.shapes import CATEGORIES, generate, primitive_mesh
from core.sketch import canonical_view, render_shaded


def label(shape) -> str:
    on = [a.replace("_", " ") for a, v in shape.attributes.items() if v]
    lines, line = [], ""
    for word in on or ["(no optional parts)"]:
        if len(line) + len(word) > 26:
            lines.append(line.rstrip(", "))
            line = ""
        line += word + ", "
    lines.append(line.rstrip(", "))
    return f"seed {shape.seed}\n" + "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("docs/shape_world.png"))
    parser.add_argument("--per-category", type=int, default=8)
    parser.add_argument("--size", type=int, default=256)
    args = parser.parse_args()
    cols = args.per_category
    fig, axes = plt.subplots(len(CATEGORIES), cols, figsize=(2.1 * cols, 2.55 * len(CATEGORIES)))
    for r, category in enumerate(CATEGORIES):
        for c in range(cols):
            shape = generate(category, c)
            img = render_shaded(primitive_mesh(shape), canonical_view(category), args.size)
            ax = axes[r, c]
            picture(ax, img)
            ax.set_title(label(shape), fontsize=6.5, loc="left")
            if c == 0:
                ax.set_ylabel(category, fontsize=11)
    save(fig, args.out, dpi=110, pad=0.4)


if __name__ == "__main__":
    main()
