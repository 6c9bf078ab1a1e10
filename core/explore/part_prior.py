"""Where each attribute's part lives: a map over the unit cube from the training shapes.

A trajectory toward "with armrests" does add armrests, but D_S(F(c̃ + αΔ)) also drifts the
rest of the decoded shape (a back's panel, the legs' length): the VL direction of a part is
correlated with other traits of the shapes that have it. Composing onto the input
(:mod:`core.explore.compose`) keeps what does not change, but a drift of more than a voxel or
two still counts as change. The world knows where each part can be: the generator gives the
box of space every toggle changes (:func:`core.shapes.part_region`). Over a sample of training
shapes (never the held-out ones), the union of those boxes, grown by ``margin``, is where
attribute A may change anything; an attribute (or text) edit changes only there. A sketch edit
has its own region (the strokes, :mod:`core.explore.local`).

Shapes and meshes are normalised into the unit cube the same way (centred, longest side
FIT_EXTENT, y up, facing +z), so the map carries over to loaded meshes, where it is a prior:
generous (the union over many proportions) rather than exact.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from core.errors import ShapeError
from core.shapes import attributes, part_region, sdf_grid, toggle
from core.shapes.dataset import build_dataset


@dataclass(frozen=True)
class PartPriorConfig:
    shapes: int = 200  # training shapes sampled
    margin: float = 0.04  # each part box grown by this (unit-cube units; ~2.5 voxels at 64³)
    dataset: int = 5000  # the shape-space dataset the sample is drawn from (its train split)
    seed: int = 0


Boxes = dict[str, list[list[float]]]  # attribute -> [[lo x, lo y, lo z, hi x, hi y, hi z], ...]
PRIOR_FILE = "part_prior.json"  # in resources/, written by ``python -m core.explore.part_prior``
VERSION = 2


def part_boxes(category: str, cfg: PartPriorConfig = PartPriorConfig()) -> Boxes:
    """Per attribute, the part boxes (grown by ``margin``) of ``cfg.shapes`` training shapes, rounded
    to 1e-3 and without repeats (``part_region`` toggles and compares every primitive: seconds)."""
    shapes = build_dataset(category, cfg.dataset, seed=cfg.seed).shapes("train")[: cfg.shapes]
    out: Boxes = {}
    for a in attributes(category):
        seen: set[tuple[float, ...]] = set()
        for s in shapes:
            try:
                lo, hi = part_region(s, a, margin=cfg.margin)
            except ShapeError:
                continue
            seen.add(tuple(round(float(v), 3) for v in (*lo, *hi)))
        out[a] = [list(b) for b in sorted(seen)]
    return out


def gain_shares(category: str, cfg: PartPriorConfig = PartPriorConfig(), shapes: int = 60) -> dict[str, float]:
    """Per attribute, the share of the material that adding it changes which is gained (the rest is
    lost), over ``shapes`` training shapes at 33³: armrests 1.0, a back hole 0.0, a swivel base
    that replaces legs between."""
    sample = build_dataset(category, cfg.dataset, seed=cfg.seed).shapes("train")[:shapes]
    out: dict[str, float] = {}
    for a in attributes(category):
        gained = lost = 0
        for s in sample:
            other = toggle(s, a)
            on, off = (s, other) if s.attributes[a] else (other, s)
            inside_on, inside_off = sdf_grid(on, 33) < 0, sdf_grid(off, 33) < 0
            gained += int((inside_on & ~inside_off).sum())
            lost += int((inside_off & ~inside_on).sum())
        out[a] = round(gained / max(gained + lost, 1), 4)
    return out


def part_maps(boxes: Boxes, resolution: int) -> dict[str, np.ndarray]:
    """Per attribute, (R, R, R) bool: the union of its boxes on a grid over the unit cube."""
    ax = np.linspace(-0.5, 0.5, resolution)
    maps: dict[str, np.ndarray] = {}
    for a, rows in boxes.items():
        union = np.zeros((resolution,) * 3, bool)
        for b in rows:
            i0, j0, k0 = np.searchsorted(ax, b[:3], side="left")
            i1, j1, k1 = np.searchsorted(ax, b[3:], side="right")
            union[i0:i1, j0:j1, k0:k1] = True
        maps[a] = union
    return maps


def _shipped() -> dict[str, Any]:
    """resources/part_prior.json as read ({} when it is absent or of another version)."""
    import json

    from core.resources import RESOURCES

    path = RESOURCES / PRIOR_FILE
    if not path.is_file():
        return {}
    data: dict[str, Any] = json.loads(path.read_text())
    return data if data.get("version") == VERSION else {}


def load_boxes(category: str) -> Boxes:
    """The shipped boxes of ``category`` (resources/part_prior.json); {} when the file lacks it."""
    boxes: Boxes = _shipped().get("categories", {}).get(category, {})
    return boxes


def load_gain_shares(category: str) -> dict[str, float]:
    """The shipped :func:`gain_shares` of ``category`` (resources/part_prior.json); {} when absent."""
    shares: dict[str, float] = _shipped().get("gain_shares", {}).get(category, {})
    return shares


def where(maps: dict[str, np.ndarray], weights: dict[str, float]) -> np.ndarray | None:
    """The union of the maps of the attributes with a non-zero weight; None when none has a map."""
    chosen = [maps[a] for a, w in weights.items() if w and a in maps]
    if not chosen:
        return None
    out: np.ndarray = np.logical_or.reduce(chosen)
    return out


def main() -> None:
    """Write resources/part_prior.json for every category (about a minute)."""
    import dataclasses
    import json

    from core.resources import RESOURCES
    from core.shapes import CATEGORIES

    cfg = PartPriorConfig()
    data = {
        "version": VERSION,
        "about": "part boxes per attribute of training shapes (core.explore.part_prior)",
        "config": dataclasses.asdict(cfg),
        "categories": {c: part_boxes(c, cfg) for c in CATEGORIES},
        "gain_shares": {c: gain_shares(c, cfg) for c in CATEGORIES},
    }
    path = RESOURCES / PRIOR_FILE
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, separators=(",", ":")) + "\n")
    tmp.replace(path)
    print(f"wrote {path} ({path.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
