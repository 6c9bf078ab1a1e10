#!/usr/bin/env python
"""Write docs/sketch_sheet.png: a few shapes per category, shaded render next to its sketch.

Shapes of the procedural world (``core.shapes.generate``); ``--hand-drawn`` adds the hand-drawn
training augmentation of each sketch.

    .venv/bin/python scripts/figures/sketch_sheet.py [--seeds 0 1 2] [--hand-drawn] [--out PATH]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from core.sketch import hand_drawn, render_shaded, render_sketch  # noqa: E402

CATEGORIES = ("chair", "table", "airplane", "car")
LABEL_PX = 22  # height of the caption strip under each panel
GUTTER_PX = 12  # space between shapes
FONT_SCALE = 0.45
CAPTION_GREY = (60, 60, 60)


def _shapes(category: str, seeds: list[int]):
    from core.shapes import generate

    out = []
    for seed in seeds:
        shape = generate(category, seed)
        on = [a for a, v in shape.attributes.items() if v]
        out.append((f"{category} {seed}: " + ", ".join(on[:3]) + ("..." if len(on) > 3 else ""), shape))
    return out


def _panel(img: np.ndarray, caption: str) -> np.ndarray:
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, axis=2)
    strip = np.full((LABEL_PX, img.shape[1], 3), 255, np.uint8)
    cv2.putText(strip, caption[:40], (4, LABEL_PX - 7), cv2.FONT_HERSHEY_SIMPLEX, FONT_SCALE, CAPTION_GREY, 1, cv2.LINE_AA)
    return np.concatenate([img, strip], axis=0)


def build_sheet(seeds: list[int], size: int, with_hand_drawn: bool) -> np.ndarray:
    rows = []
    for category in CATEGORIES:
        cells = []
        for caption, shape in _shapes(category, seeds):
            sketch = render_sketch(shape, size=size, category=category)
            group = [_panel(render_shaded(shape, size=size, category=category), caption), _panel(sketch, "sketch")]
            if with_hand_drawn:
                group.append(_panel(hand_drawn(sketch, len(cells)), "hand-drawn augmentation"))
            cells.append(np.concatenate(group, axis=1))
            cells.append(np.full((cells[-1].shape[0], GUTTER_PX, 3), 255, np.uint8))
        row = np.concatenate(cells[:-1], axis=1)
        rows.append(row)
        rows.append(np.full((GUTTER_PX, row.shape[1], 3), 255, np.uint8))
    width = max(r.shape[1] for r in rows)
    rows = [np.pad(r, ((0, 0), (0, width - r.shape[1]), (0, 0)), constant_values=255) for r in rows[:-1]]
    return np.concatenate(rows, axis=0)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--hand-drawn", action="store_true", help="add the hand-drawn augmentation of each sketch")
    ap.add_argument("--out", type=Path, default=REPO / "docs" / "sketch_sheet.png")
    args = ap.parse_args(argv)
    sheet = build_sheet(args.seeds, args.size, args.hand_drawn)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(args.out), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR))
    print(f"wrote {args.out} ({sheet.shape[1]}x{sheet.shape[0]})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
