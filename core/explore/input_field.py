"""The input as the engine edits it: its SDF grids, the fitted start and the decoded start.

One :class:`InputField` per start. It holds the input's own SDF grid at every resolution the
engine asks for (the exact SDF of a procedural shape; the SDF grid of a mesh, as turned to face
the front), computed once each; the start's feature volume V(F(c̃)) and the fitted one
(:mod:`core.explore.fitting`); the decoded fitted start s_0 = D_S(fitted) and the decoded start
before the fit s̃_0 = D_S(V(F(c̃))) per resolution, and how well s̃_0 agrees with the input. The
trajectory (:mod:`core.explore.trajectory`) composes every result onto it
(:mod:`core.explore.compose`).
"""

from __future__ import annotations

import hashlib
import threading
from collections.abc import Callable

import numpy as np
import torch

from core.explore.fitting import DEFAULT_FIT, FitConfig, fit_volume
from core.shape_space.space import ShapeSpaceModel


class InputField:
    """The input's grids, V(F(c̃)), the fitted volume and the decoded start; thread-safe, lazy per resolution."""

    def __init__(
        self,
        space: ShapeSpaceModel,
        input_grid: Callable[[int], np.ndarray],
        start_volume: torch.Tensor,
        fitted_volume: torch.Tensor | None,
        fit_info: dict[str, float] | None = None,
        deferred: tuple[int, FitConfig] | None = None,
    ):
        self.space = space
        self._input_grid = input_grid
        self.start_volume = start_volume  # V(F(c̃))
        self._fitted = fitted_volume
        self._fit_info = dict(fit_info or {})
        self._deferred = deferred if fitted_volume is None else None  # (resolution, cfg) of a fit not yet run
        self._lock = threading.Lock()
        self._fit_lock = threading.Lock()
        self._inputs: dict[int, np.ndarray] = {}
        self._bases: dict[int, np.ndarray] = {}
        self._starts: dict[int, np.ndarray] = {}
        self._agreements: dict[bytes, float] = {}
        self._key: bytes | None = None
        if fitted_volume is None and deferred is None:
            raise ValueError("an InputField needs its fitted volume, or the fit to run later")

    @classmethod
    def fit(
        cls,
        space: ShapeSpaceModel,
        input_grid: Callable[[int], np.ndarray],
        start_volume: torch.Tensor,
        resolution: int,
        cfg: FitConfig = DEFAULT_FIT,
        later: bool = False,
    ) -> InputField:
        """Fit the decoder's volume to the input's grid at ``resolution`` from ``start_volume``;
        ``later``: on first need instead (:meth:`ensure_fitted`, or anything that reads the fitted
        volume), the input's own grids there at once, so that a start can show the input before
        its fit (the result at α = 0 is the input)."""
        out = cls(space, input_grid, start_volume, None, None, deferred=(resolution, cfg))
        if not later:
            out.ensure_fitted()
        return out

    @property
    def fitted(self) -> bool:
        """Whether the fit has run."""
        return self._fitted is not None

    def ensure_fitted(self) -> None:
        """Run the fit if it has not run (once, whichever thread asks first; the others wait)."""
        if self._fitted is not None:
            return
        with self._fit_lock:
            if self._fitted is not None or self._deferred is None:
                return
            resolution, cfg = self._deferred
            grid = self.input_grid(resolution)  # the grid the fit reads, kept for every later use
            fitted, info = fit_volume(self.space.net.decoder, self.start_volume, np.asarray(grid, np.float32), cfg)
            self._fit_info = dict(info)
            self._fitted = fitted

    @property
    def fitted_volume(self) -> torch.Tensor:
        """The fit of the input, the trajectory's origin (fitted now if it was not)."""
        self.ensure_fitted()
        assert self._fitted is not None
        return self._fitted

    @property
    def fit_info(self) -> dict[str, float]:
        """The fit's figures (loss before and after, steps, points); empty before it ran."""
        return dict(self._fit_info)

    @property
    def key(self) -> bytes:
        """Names this start in the decode cache: the fitted volume and V(F(c̃)) (fitted now if it was not)."""
        if self._key is None:
            digest = hashlib.blake2b(digest_size=16)
            digest.update(np.ascontiguousarray(self.fitted_volume.numpy()).tobytes())
            digest.update(np.ascontiguousarray(self.start_volume.numpy()).tobytes())
            self._key = digest.digest()
        return self._key

    def input_grid(self, resolution: int) -> np.ndarray:
        """s_in: the input's SDF grid at ``resolution`` points per axis (computed once; do not modify)."""
        with self._lock:
            grid = self._inputs.get(resolution)
        if grid is None:
            grid = np.asarray(self._input_grid(resolution), np.float32)
            grid.setflags(write=False)
            with self._lock:
                self._inputs.setdefault(resolution, grid)
        return grid

    def base_grid(self, resolution: int) -> np.ndarray:
        """s_0: the decoded fitted start at ``resolution`` (computed once; do not modify)."""
        return self._decoded(self._bases, self.fitted_volume, resolution)

    def start_grid(self, resolution: int) -> np.ndarray:
        """s̃_0: the decoded start before the fit, D_S(V(F(c̃))), at ``resolution`` (computed once; do not modify)."""
        return self._decoded(self._starts, self.start_volume, resolution)

    def _decoded(self, store: dict[int, np.ndarray], volume: torch.Tensor, resolution: int) -> np.ndarray:
        with self._lock:
            grid = store.get(resolution)
        if grid is None:
            grid = self.space.decode_grid(None, resolution, volume=volume)
            grid.setflags(write=False)
            with self._lock:
                grid = store.setdefault(resolution, grid)
        return grid

    def start_agreement(self, zone: np.ndarray | None, resolution: int) -> float:
        """IoU of the inside of s̃_0 with the input's within ``zone`` (bool, ``resolution``³; None:
        the whole cube): how well the decoded start lies on the input where an edit acts. Cached
        by zone."""
        key = b"" if zone is None else hashlib.blake2b(np.packbits(zone).tobytes(), digest_size=16).digest()
        key += str(resolution).encode()
        with self._lock:
            found = self._agreements.get(key)
        if found is not None:
            return found
        a, b = self.input_grid(resolution) < 0, self.start_grid(resolution) < 0
        if zone is not None:
            a, b = a & zone, b & zone
        union = int((a | b).sum())
        value = float((a & b).sum() / union) if union else 1.0
        with self._lock:
            self._agreements[key] = value
        return value

    def start_volume_at(self, moved_volume: torch.Tensor, region: np.ndarray | None = None) -> torch.Tensor:
        """V(F(c̃)) plus the trajectory's change of features where ``region`` allows it (the decoded
        pair's moved volume; without a region, ``moved_volume`` itself)."""
        if region is None:
            return moved_volume
        return self.start_volume + self._change(moved_volume, region)

    def _change(self, moved_volume: torch.Tensor, region: np.ndarray | None) -> torch.Tensor:
        change = moved_volume - self.start_volume
        if region is not None:
            change = change * torch.as_tensor(region, dtype=torch.float32).reshape(1, 1, *change.shape[2:])
        return change

    def volume_at(self, moved_volume: torch.Tensor, region: np.ndarray | None = None) -> torch.Tensor:
        """The fitted volume plus the trajectory's change of features, V(F(c̃ + αΔ)) − V(F(c̃)),
        where ``region`` (V³ weights, a local sketch edit's) allows it; everywhere without one."""
        return self.fitted_volume + self._change(moved_volume, region)
