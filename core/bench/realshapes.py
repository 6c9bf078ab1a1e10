"""What the real-mesh run (``scripts/bench/bench_realshapes.py``) does to each file, shared
with its test (``tests/reliability/test_realshapes.py``): the edits every real mesh is
explored along and how a result is judged against the input.

- :func:`edited_sketch`: the rendered sketch with its lowest quarter of ink erased and a bar
  drawn across the middle, a stand-in for a designer's edit;
- :func:`mode_specs`: one direction per mode: attribute (the category's first attribute
  toggled), text ("a <category> with <first attribute>" from the start's own description) and
  sketch (:func:`edited_sketch`);
- :func:`edit_specs`: the run's three edits: the category's first two attributes, each toggled
  (removed where the start reads it present, else added), and the first attribute's prompt pair
  toward the opposite of what the start reads;
- :func:`facing_right`: a start's quarter turns against the truth file's "front"/"front_also";
- :func:`start_fit`: IoU at 64³ and Chamfer-L1 with the input of the old start D_S(F(c̃)) and
  of the fitted start;
- :func:`measure_edit`: one edit at an α, composed onto the input (``Explorer.result_at``):
  IoU with the input outside the changed region and over the whole cube, the changed share,
  the share of the input kept, the pieces dropped and left, the time; errors recorded, never raised.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import trimesh
from scipy import ndimage

from core.explore.compose import loose_pieces
from core.explore.contract import DirectionSpec, ExplorerProtocol, Mode, StartResult
from core.explore.explorer import Explorer
from core.shape_space.metrics import chamfer_l1, iou
from core.shapes.mesh import grid_mesh_with_normals
from core.vl.prompts import attribute_prompt_pair

GRID = 65  # "IoU at 64³": 64 cells per axis, the grid the change region is found on
OUTSIDE_BAR = 0.97  # IoU with the input outside the changed region a result should keep
ADDITION_BAR = 0.85  # whole-result IoU with the input an addition should keep


def edited_sketch(sketch: np.ndarray) -> np.ndarray:
    """A deterministic edit: the lowest quarter of the ink erased, a bar drawn across the middle."""
    out = sketch.copy()
    rows = np.nonzero((sketch < 128).any(axis=1))[0]
    cols = np.nonzero((sketch < 128).any(axis=0))[0]
    if len(rows) == 0:
        return out
    top, bottom = int(rows[0]), int(rows[-1])
    out[bottom - (bottom - top) // 4 : bottom + 1] = 255
    mid = (top + bottom) // 2
    cv2.line(out, (int(cols[0]), mid), (int(cols[-1]), mid), 0, 3)
    return out


def mode_specs(ex: ExplorerProtocol, start: StartResult) -> dict[Mode, DirectionSpec]:
    """One direction per mode for ``start``: its first attribute toggled, its text, its sketch edited."""
    first = ex.attributes[0]
    sign = -1.0 if start.present.get(first) else 1.0
    return {
        "attribute": DirectionSpec("attribute", weights={first: sign}),
        "text": DirectionSpec("text", target=attribute_prompt_pair(ex.category, first)[0]),
        "sketch": DirectionSpec("sketch", sketch=edited_sketch(start.sketch)),
    }


@dataclass(frozen=True)
class Edit:
    """One edit of the run: a label ("+armrests", "−stretchers", "text: …"), its direction and
    whether it adds (the attribute, or the "with" prompt) or removes."""

    label: str
    spec: DirectionSpec
    adds: bool

    @property
    def mode(self) -> Mode:
        return self.spec.mode


def edit_specs(ex: ExplorerProtocol, start: StartResult) -> list[Edit]:
    """The category's first two attributes, each toggled against ``start.present``, and the first
    attribute's prompt pair ("a chair with armrests" / "… without …") from what the start reads
    toward its opposite."""
    out = []
    for a in ex.attributes[:2]:
        adds = not start.present.get(a, False)
        out.append(Edit(("+" if adds else "−") + a, DirectionSpec("attribute", weights={a: 1.0 if adds else -1.0}), adds))
    first = ex.attributes[0]
    with_, without = attribute_prompt_pair(ex.category, first)
    adds = not start.present.get(first, False)
    source, target = (without, with_) if adds else (with_, without)
    out.append(Edit(f"text: {target}", DirectionSpec("text", target=target, source=source), adds))
    return out


def facing_right(turns: int, truth: Mapping[str, Any]) -> bool | None:
    """Whether ``turns`` is the truth's "front" or one of its "front_also"; None without a truth."""
    if truth.get("front") is None:
        return None
    return int(turns) % 4 in {int(truth["front"]) % 4, *(int(k) % 4 for k in truth.get("front_also") or ())}


def _chamfer(a: np.ndarray, b_mesh: trimesh.Trimesh) -> float:
    mesh = grid_mesh_with_normals(a)
    return round(chamfer_l1(mesh, b_mesh), 5) if len(mesh.faces) else float("inf")


def start_fit(ex: Explorer, start: StartResult) -> dict[str, Any]:
    """IoU at 64³ and Chamfer-L1 (surface samples of the 65³ grids' meshes) with the input's grid
    of the old start D_S(F(c̃)) (``*_before``) and the fitted start (``*_after``), and the pieces
    of each (largest plus the loose ones of at least the composition's ``min_piece``)."""
    field = start.input_field
    truth = field.input_grid(GRID)
    before = ex.space.decode_grid(ex.map(start.clip_code_opt), GRID)
    after = field.base_grid(GRID)
    truth_mesh = grid_mesh_with_normals(truth)
    return {
        "iou_before": round(iou(before, truth), 4),
        "iou_after": round(iou(after, truth), 4),
        "chamfer_before": _chamfer(before, truth_mesh),
        "chamfer_after": _chamfer(after, truth_mesh),
        "pieces_input": loose_pieces(truth) + 1,
        "pieces_before": loose_pieces(before) + 1,
        "pieces_after": loose_pieces(after) + 1,
    }


def kept_and_gained(result: np.ndarray, truth: np.ndarray) -> dict[str, Any]:
    """How much of the input a result keeps: the share of the input's inside it keeps
    (``input_kept``), what it adds in units of the input's inside (``gained``), and how many of
    the input's pieces (26-neighbours) it loses entirely (``input_pieces_lost``)."""
    inp, res = truth < 0, result < 0
    n = max(int(inp.sum()), 1)
    labels, count = ndimage.label(inp, structure=np.ones((3, 3, 3), bool))
    kept = np.unique(labels[inp & res])
    return {
        "input_kept": round(float((inp & res).sum() / n), 4),
        "gained": round(float((res & ~inp).sum() / n), 4),
        "input_pieces_lost": int(count - np.count_nonzero(kept)),
    }


def measure_edit(
    ex: Explorer, start: StartResult, edit: Edit, alpha: float | None = None, mesh: bool = True
) -> tuple[dict[str, Any], trimesh.Trimesh | None]:
    """``edit`` at ``alpha`` (default: the mode's default α) composed onto the input: the figures
    (IoU with the input outside the changed region, w = 0, and over the whole 65³ grid; the changed
    share; pieces dropped and the result's pieces; times) and, with ``mesh``, the preview mesh
    ``Explorer.mesh_at`` gives (what the app shows). Errors go in the figures' ``error``."""
    out: dict[str, Any] = {"label": edit.label, "mode": edit.mode, "adds": edit.adds}
    shown = None
    try:
        t0 = time.perf_counter()
        direction = ex.direction(edit.spec, start)
        a = ex.default_alpha(edit.mode) if alpha is None else float(alpha)
        out["alpha"] = round(float(a), 4)
        out["direction_s"] = round(time.perf_counter() - t0, 3)
        t1 = time.perf_counter()
        grid, info = ex.result_at(start, direction, a, GRID)
        out["result_s"] = round(time.perf_counter() - t1, 3)
        truth = start.input_field.input_grid(GRID)
        changed = np.asarray(info["weights"]) > 0
        out.update(
            {
                "outside_iou": round(iou(grid, truth, region=~changed), 4),
                "whole_iou": round(iou(grid, truth), 4),
                "changed": round(float(changed.mean()), 5),
                "pieces_dropped": int(info["pieces_dropped"]),
                "pairs": info.get("pairs"),
                "pieces": loose_pieces(grid) + 1,
                "inside_share": round(float((grid < 0).mean()), 5),
                **kept_and_gained(grid, truth),
            }
        )
        if mesh:
            t2 = time.perf_counter()
            shown = ex.mesh_at(start, direction, a, "preview")
            out["mesh_s"] = round(time.perf_counter() - t2, 3)
            out["faces"] = len(shown.faces)
        out["seconds"] = round(time.perf_counter() - t0, 3)
    except Exception as exc:  # recorded: the run reports every failure
        out["error"] = f"{type(exc).__name__}: {exc}"
    return out, shown
