"""Evaluation of a shape space on held-out shapes: reconstruction, thin parts, smoothness."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from core.shape_space.metrics import PartRegions, chamfer_l1, dominant_component_fraction, iou, region_mask
from core.shape_space.space import ShapeSpaceModel
from core.shapes import Shape, attributes, part_region, sdf_grid
from core.shapes.mesh import grid_to_mesh

EVAL_RESOLUTION = 65  # 64 cells per axis: the "IoU at 64³"
DOMINANT_COMPONENT = 0.9
PART_IOU_BAR = 0.6
CHAMFER_SHAPES = 50  # Chamfer needs meshes and samples: a subset keeps evaluation quick


def evaluate(space: ShapeSpaceModel, shapes: Sequence[Shape], progress: bool = False) -> dict:
    """Metrics of D_S(E_S(S)) against S on ``shapes`` (held-out test shapes)."""
    from tqdm import tqdm

    category = shapes[0].category
    codes = np.stack([space.encode_shape(s) for s in shapes])
    ious, chamfers = [], []
    part_ious: dict[str, list[float]] = {a: [] for a in attributes(category)}
    part_shown: dict[str, list[bool]] = {a: [] for a in attributes(category)}
    for i, shape in enumerate(tqdm(shapes, desc=f"evaluate {category}", disable=not progress)):
        truth = sdf_grid(shape, EVAL_RESOLUTION)
        pred = space.decode_grid(codes[i], EVAL_RESOLUTION)
        ious.append(iou(pred, truth))
        if i < CHAMFER_SHAPES:
            chamfers.append(chamfer_l1(grid_to_mesh(pred), grid_to_mesh(truth)))
        # the part-region test (the bench's judge's): inside the part's grown box, is the
        # reconstruction closer to the shape than to the shape without the part?
        regions = PartRegions(shape, EVAL_RESOLUTION, inside=truth < 0)
        for a in attributes(category):
            if shape.attributes[a]:
                lo, hi = part_region(shape, a)
                part_ious[a].append(iou(pred, truth, region_mask(lo, hi, EVAL_RESOLUTION)))
                if regions.toggled(a) is not None:
                    with_part, without = regions.region_scores(pred < 0, a)
                    part_shown[a].append(with_part > without)
    rng = np.random.default_rng(0)
    pairs = rng.choice(len(shapes), size=(min(50, len(shapes)), 2))
    dominant = [dominant_component_fraction(space.decode_grid((codes[a] + codes[b]) / 2, EVAL_RESOLUTION)) for a, b in pairs]
    return {
        "shapes": len(shapes),
        "resolution": EVAL_RESOLUTION - 1,
        "iou_mean": float(np.mean(ious)),
        "iou_median": float(np.median(ious)),
        "iou_min": float(np.min(ious)),
        "chamfer_l1_mean": float(np.mean(chamfers)),
        "chamfer_shapes": len(chamfers),
        "part_iou_mean": {a: float(np.mean(v)) if v else None for a, v in part_ious.items()},
        "part_iou_shapes": {a: len(v) for a, v in part_ious.items()},
        "part_shown_fraction": {a: float(np.mean(v)) if v else None for a, v in part_shown.items()},
        "part_shown_shapes": {a: len(v) for a, v in part_shown.items()},
        "midpoint_pairs": len(dominant),
        "midpoint_single_component_fraction": float(np.mean(np.array(dominant) >= DOMINANT_COMPONENT)),
        "midpoint_dominant_mean": float(np.mean(dominant)),
    }
