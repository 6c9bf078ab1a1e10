#!/usr/bin/env python
"""Contact sheet of the styled world: one shaded shape per option of every style, per category.

Each row is one category's style parameter; each picture forces one option on a record of
the styled world (a different seed per picture, so the other styles and parts vary too).
Writes docs/shape_world_styled.png (or --out) with the project's own rasteriser.

    .venv/bin/python scripts/figures/style_sheet.py [--out docs/shape_world_styled.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from figures import picture, plt, save  # figures selects the Agg backend before pyplot loads

from core.shapes import CATEGORIES, STYLED_WORLD, generate, generator, primitive_mesh, with_style
from core.sketch import canonical_view, render_shaded

# parts that replace what a style shapes (a swivel base replaces any legs), kept off so the
# sheet shows the style itself
HIDES_STYLE = {"chair": ("swivel_base", "rockers"), "table": ("pedestal",), "car": ("pickup_bed", "open_top"), "airplane": ()}


# other styles a row fixes so that its own shows (leg profiles need legs to stand on)
CONTEXT = {("chair", "leg_profile"): {"base_style": "legs"}, ("table", "leg_profile"): {"base": "legs", "desk": "none"}}


def rows() -> list[tuple[str, str, tuple[str, ...]]]:
    return [(c, name, options) for c in CATEGORIES for name, options in generator(c).styles.items()]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("docs/shape_world_styled.png"))
    parser.add_argument("--size", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0, help="first record's seed")
    args = parser.parse_args()
    table = rows()
    cols = max(len(options) for _, _, options in table)
    fig, axes = plt.subplots(len(table), cols, figsize=(1.7 * cols, 1.95 * len(table)), squeeze=False)
    for r, (category, name, options) in enumerate(table):
        for c in range(cols):
            ax = axes[r, c]
            if c >= len(options):
                ax.axis("off")
                continue
            seed = args.seed + 7 * r + c
            off = dict.fromkeys(HIDES_STYLE[category], False)
            shape = with_style(
                generate(category, seed, off, world=STYLED_WORLD), **{**CONTEXT.get((category, name), {}), name: options[c]}
            )
            picture(ax, render_shaded(primitive_mesh(shape), canonical_view(category), args.size))
            ax.set_title(f"{options[c]} (seed {seed})", fontsize=6.5, loc="left")
            if c == 0:
                ax.set_ylabel(f"{category}\n{name.replace('_', ' ')}", fontsize=8)
    save(fig, args.out, dpi=110, pad=0.3)


if __name__ == "__main__":
    main()
