"""The co-optimized codes c̃ of a bundle's demo shapes, shipped so that a demo starts without
co-optimizing (about half a start's time, 1-3 s on 2 cores).

A demo's start is deterministic: the same shape, the same E_I and E_S, the same F and the same
co-optimization settings give the same c̃. The bundle's ``demo_starts.safetensors`` holds, per
demo shape (in the manifest's order), c = E_I(I), z̄ = E_S(S) and c̃ with its loss curve; the
manifest's ``demo_starts`` names the co-optimization settings they were made with. A start uses
a record only where the settings are the engine's and its own c and z̄ match the record's (to
rounding): anything else (another renderer, a retrained tower, a new setting) co-optimizes as
before. ``clipxplore build demo-starts`` writes them into a bundle; ``clipxplore build`` does at
its end.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

STEM = "demo_starts"  # the bundle's file (demo_starts.safetensors) and its manifest field
MATCH_TOLERANCE = 1e-4  # of a code's largest entry: c and z̄ computed now against the record's


def co_optimization_settings(cfg: Any) -> dict[str, float]:
    """The settings of :class:`core.explore.config.ExploreConfig` that c̃ depends on."""
    return {
        "co_opt_lr": float(cfg.co_opt_lr),
        "co_opt_iterations": int(cfg.co_opt_iterations),
        "co_opt_window": int(cfg.co_opt_window),
        "co_opt_min_gain": float(cfg.co_opt_min_gain),
    }


def record_key(record: Mapping[str, Any]) -> str:
    """A demo shape's record (core.shapes.Shape.to_json) as a dictionary key."""
    return json.dumps(record, sort_keys=True)


@dataclass(frozen=True)
class DemoStarts:
    """The shipped starts of one bundle: row i is the manifest's demo shape i."""

    keys: dict[str, int]  # record_key(demo shape) -> row
    clip_codes: np.ndarray  # (N, m) c
    shape_codes: np.ndarray  # (N, d) z̄
    clip_codes_opt: np.ndarray  # (N, m) c̃
    curves: tuple[tuple[float, ...], ...]  # the co-optimization's losses, one per step
    settings: Mapping[str, float]

    @classmethod
    def from_bundle(
        cls, records: Sequence[Mapping[str, Any]], tensors: Mapping[str, torch.Tensor] | None, field: Any
    ) -> DemoStarts | None:
        """The starts of a loaded bundle, or None where it has none (or they do not fit its demos)."""
        if tensors is None or not isinstance(field, Mapping) or not isinstance(field.get("settings"), Mapping):
            return None
        c, z, c_opt, curves = (tensors.get(k) for k in ("clip_codes", "shape_codes", "clip_codes_opt", "curves"))
        if c is None or z is None or c_opt is None or curves is None:
            return None
        n = len(records)
        if not (len(c) == len(z) == len(c_opt) == len(curves) == n) or c.shape != c_opt.shape:
            return None
        rows = curves.float().numpy()
        return cls(
            keys={record_key(r): i for i, r in enumerate(records)},
            clip_codes=c.float().numpy(),
            shape_codes=z.float().numpy(),
            clip_codes_opt=c_opt.float().numpy(),
            curves=tuple(tuple(float(x) for x in row[np.isfinite(row)]) for row in rows),
            settings=dict(field["settings"]),
        )

    def lookup(
        self, record: Mapping[str, Any], c: np.ndarray, z_bar: np.ndarray, cfg: Any
    ) -> tuple[np.ndarray, list[float]] | None:
        """(c̃, its loss curve) of the demo shape ``record`` whose codes now are ``c`` and ``z̄``
        under the settings of ``cfg``; None where the record is not a demo or does not match."""
        row = self.keys.get(record_key(record))
        if row is None or dict(self.settings) != co_optimization_settings(cfg):
            return None
        if not (_close(self.clip_codes[row], c) and _close(self.shape_codes[row], z_bar)):
            return None
        return self.clip_codes_opt[row].copy(), list(self.curves[row])


def _close(recorded: np.ndarray, now: np.ndarray) -> bool:
    now = np.asarray(now, np.float32)
    if recorded.shape != now.shape:
        return False
    scale = max(float(np.abs(recorded).max()), 1e-6)
    return bool(np.abs(recorded - now).max() <= MATCH_TOLERANCE * scale)


def compute(
    records: Sequence[Mapping[str, Any]],
    start_codes: Callable[[Mapping[str, Any]], tuple[np.ndarray, np.ndarray]],
    co_optimize: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, list[float]]],
    cfg: Any,
) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    """The tensors and the manifest field of the starts of ``records``: ``start_codes(record)``
    gives (c, z̄) as a start computes them, ``co_optimize(c, z̄)`` (c̃, curve)."""
    cs, zs, opts, curves = [], [], [], []
    for record in records:
        c, z = start_codes(record)
        c_opt, curve = co_optimize(c, z)
        cs.append(np.asarray(c, np.float32))
        zs.append(np.asarray(z, np.float32))
        opts.append(np.asarray(c_opt, np.float32))
        curves.append(np.asarray(curve, np.float32))
    longest = max((len(k) for k in curves), default=0)
    padded = np.full((len(curves), longest), np.nan, np.float32)
    for i, k in enumerate(curves):
        padded[i, : len(k)] = k
    tensors = {
        "clip_codes": torch.from_numpy(np.stack(cs)),
        "shape_codes": torch.from_numpy(np.stack(zs)),
        "clip_codes_opt": torch.from_numpy(np.stack(opts)),
        "curves": torch.from_numpy(padded),
    }
    return tensors, {"settings": co_optimization_settings(cfg), "shapes": len(records)}
