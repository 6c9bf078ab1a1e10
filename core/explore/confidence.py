"""How far to trust an exploration: the confidence figure of a start.

The paper's third limitation: a shape the shape space cannot represent, or whose code lies
far from the training codes, is explored poorly, and edits may not follow the direction.
Two measures say so, each against what the bundle's own data give:

* **fit**: IoU at 64³ of the reconstruction D_S(F(c̃)) with the input's SDF grid, against
  the mean IoU the bundle measured on its held-out test shapes when it was built (its
  manifest's ``iou_co_optimized``). At or above that mean the score is 1; it falls
  linearly to 0 at ``poor_iou_fraction`` of it.
* **distance**: distance of the input's sketch code c to its nearest training code (the
  bundle's sample of them), against the same distance of each training code to its
  nearest other one. Up to their ``edge_percentile`` the score is 1; beyond, it falls as
  (edge / distance)², so twice as far scores 0.25. (The distance of c̃ is reported too but
  not scored: co-optimization moves c̃ off the training codes even for held-out shapes,
  to 4-6 times the distance of their c.)

The figure is the geometric mean of the two scores (each in [0, 1]): one bad measure is
enough to pull it down. Its level is ``high``, ``medium`` or ``low``, and a sentence says
in plain words what it means for the user.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

LEVELS = ("high", "medium", "low")


@dataclass(frozen=True)
class ConfidenceConfig:
    high: float = 0.7  # figure at or above: "high"
    low: float = 0.4  # figure below: "low"
    poor_iou_fraction: float = 0.4  # fit score 0 at this fraction of the held-out mean IoU
    edge_percentile: float = 95.0  # of the training codes' nearest-neighbour distances
    fit_resolution: int = 65  # "IoU at 64³", as the bundles report it
    piece_cost: float = 0.1  # fit score lost per loose piece of the fitted start beyond the input's


@dataclass(frozen=True)
class Calibration:
    """What the bundle's own data give (read from it at run time, no shape is measured)."""

    iou_typical: float  # mean IoU of D_S(F(c̃)) on the held-out shapes (the manifest's metrics)
    distance_median: float  # of a training code to its nearest other training code
    distance_edge: float  # that distance's edge_percentile
    codes: int  # training codes in the sample

    def to_json(self) -> dict[str, Any]:
        return {k: round(float(v), 4) if isinstance(v, float) else v for k, v in asdict(self).items()}


def calibrate(iou_typical: float, train_codes: np.ndarray, cfg: ConfidenceConfig = ConfidenceConfig()) -> Calibration:
    """A calibration from the held-out mean IoU and the sample of training codes."""
    codes = np.asarray(train_codes, np.float32)
    sq = (codes**2).sum(axis=1)
    d2 = np.maximum(sq[:, None] + sq[None, :] - 2.0 * codes @ codes.T, 0.0)
    np.fill_diagonal(d2, np.inf)
    nearest = np.sqrt(d2.min(axis=1))
    return Calibration(
        float(iou_typical), float(np.median(nearest)), float(np.percentile(nearest, cfg.edge_percentile)), len(codes)
    )


@dataclass(frozen=True)
class Confidence:
    value: float  # in [0, 1]
    level: str  # "high" | "medium" | "low"
    message: str  # one plain sentence for the user
    fit_score: float  # in [0, 1]
    distance_score: float  # in [0, 1]
    reconstruction_iou: float  # IoU of D_S(F(c̃)) with the input's grid at 64³
    encoder_iou: float  # IoU of D_S(z̄): what the shape space itself can hold
    code_distance: float  # of the sketch code c to the nearest training code
    calibration: Calibration
    start_iou: float | None = None  # IoU of the fitted start (what results are composed on) with the input
    extra_pieces: int = 0  # loose pieces the fitted start has beyond the input's

    def to_json(self) -> dict[str, Any]:
        out = {k: (round(float(v), 4) if isinstance(v, float) else v) for k, v in asdict(self).items() if k != "calibration"}
        out["calibration"] = self.calibration.to_json()
        return out


def fit_score(iou: float, cal: Calibration, cfg: ConfidenceConfig = ConfidenceConfig()) -> float:
    """1 at or above the held-out mean IoU, 0 at ``poor_iou_fraction`` of it, linear between."""
    top = max(cal.iou_typical, 1e-6)
    floor = cfg.poor_iou_fraction * top
    return float(np.clip((iou - floor) / max(top - floor, 1e-6), 0.0, 1.0))


def distance_score(distance: float, cal: Calibration, cfg: ConfidenceConfig = ConfidenceConfig()) -> float:
    """1 up to the training codes' edge distance, (edge / distance)² beyond it."""
    if not distance > cal.distance_edge:
        return 1.0
    return float((cal.distance_edge / distance) ** 2)


def confidence(
    category: str,
    reconstruction_iou: float,
    encoder_iou: float,
    code_distance: float,
    cal: Calibration,
    cfg: ConfidenceConfig = ConfidenceConfig(),
    start_iou: float | None = None,
    extra_pieces: int = 0,
) -> Confidence:
    """The confidence figure of a start from its measures and the bundle's calibration.

    With a fitted start (``start_iou``, the start results are composed on), the fit scores that
    start, less ``piece_cost`` per loose piece it has beyond the input's; else D_S(F(c̃)).
    """
    held = reconstruction_iou if start_iou is None else start_iou
    fit = max(0.0, fit_score(held, cal, cfg) - cfg.piece_cost * max(0, int(extra_pieces)))
    near = distance_score(code_distance, cal, cfg)
    value = float(np.sqrt(fit * near))
    level = "high" if value >= cfg.high else ("medium" if value >= cfg.low else "low")
    return Confidence(
        value,
        level,
        _message(category, level, fit, near, held, encoder_iou, extra_pieces),
        fit,
        near,
        float(reconstruction_iou),
        float(encoder_iou),
        float(code_distance),
        cal,
        None if start_iou is None else float(start_iou),
        int(extra_pieces),
    )


def _message(category: str, level: str, fit: float, near: float, iou: float, encoder_iou: float, pieces: int = 0) -> str:
    plural = f"{category}s"
    loose = f" Its fit has {pieces} loose piece{'s' if pieces != 1 else ''} the input lacks." if pieces > 0 else ""
    if level == "high":
        return f"This shape is like the {plural} the model was trained on: results should follow your edits.{loose}"
    far = near < fit
    if far:
        what = f"This shape is far from the {plural} the model was trained on"
    elif encoder_iou < iou + 0.05:
        what = f"The model's shape space cannot hold this shape closely (its rebuild overlaps it by {iou:.0%})"
    else:
        what = f"The model rebuilds this shape only roughly (its rebuild overlaps it by {iou:.0%})"
    if level == "low":
        return f"{what}; results may not look like it and may not follow your edit.{loose}"
    return f"{what}; results may drift from it and follow your edit only partly.{loose}"
