"""The trajectory c̃ + αΔ: its α range, F and D_S along it (with the decode cache), candidates
and the automatic α."""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from collections.abc import Callable, Mapping

import numpy as np
import torch
import trimesh

from core.errors import ExploreError, VLError
from core.explore.config import ExploreConfig
from core.explore.contract import AutoAlpha, Candidate, Direction, Resolution, StartResult, check_mode
from core.mapper.model import CLIP2Shape
from core.shape_space.space import ShapeSpaceModel
from core.shapes import Shape
from core.sketch import drawing_distance, render_sketch
from core.vl.base import VLBackend

CacheKey = tuple[bytes | str, ...]  # the code's bytes, the resolution, and for a local edit the base code and region


class Trajectory:
    """F and D_S of one category along c̃ + αΔ; thread-safe, meshes cached by code."""

    def __init__(
        self,
        category: str,
        vl: VLBackend,
        space: ShapeSpaceModel,
        mapper: CLIP2Shape,
        cfg: ExploreConfig,
        mode_alphas: Mapping[str, float],
    ):
        self.category = category
        self.vl = vl
        self.space = space
        self.mapper = mapper
        self.cfg = cfg
        self._mode_alphas = mode_alphas  # the bundle's calibrated default α per mode
        self._lock = threading.RLock()
        self.cache: OrderedDict[CacheKey, trimesh.Trimesh] = OrderedDict()
        self._keep_volumes: OrderedDict[bytes, torch.Tensor] = OrderedDict()  # V(F(c̃)) of recent starts, for local edits

    # --- α --------------------------------------------------------------------------------
    def alpha_range(self, mode: str) -> tuple[float, float]:
        return dict(self.cfg.alpha_ranges)[check_mode(mode)]

    def default_alpha(self, mode: str) -> float:
        """The bundle's calibrated default (validation split) where it has one, else the config's."""
        calibrated = self._mode_alphas.get(check_mode(mode))
        if calibrated is not None:
            lo, hi = self.alpha_range(mode)
            return float(min(max(calibrated, lo), hi))
        return dict(self.cfg.default_alphas)[mode]

    def candidate_alphas(self, mode: str, n: int) -> np.ndarray:
        hi = self.alpha_range(mode)[1]
        return np.linspace(hi / n, hi, n)

    # --- the mapper and the decoder -------------------------------------------------------
    def map(self, clip_code: np.ndarray) -> np.ndarray:
        """z = F(c)."""
        c = np.asarray(clip_code, np.float32).reshape(1, -1)
        if not np.all(np.isfinite(c)):
            raise ExploreError("the code to map has NaN or infinite values")
        with torch.inference_mode():
            z: np.ndarray = self.mapper(torch.from_numpy(c))[0].numpy()
            return z

    def decode(self, clip_code: np.ndarray, resolution: Resolution = "preview") -> trimesh.Trimesh:
        """D_S(F(c)) as a mesh, cached by (code, resolution)."""
        code = np.asarray(clip_code, np.float32)
        return self._cached((code.tobytes(), str(resolution)), lambda: self.space.extract_mesh(self.map(code), resolution))

    def decode_local(
        self, clip_code: np.ndarray, base_code: np.ndarray, region: np.ndarray, resolution: Resolution = "preview"
    ) -> trimesh.Trimesh:
        """D_S of F(c)'s features where ``region`` is 1 and F(``base_code``)'s elsewhere
        (core.explore.local), as a mesh, cached by (code, base, region, resolution)."""
        code = np.asarray(clip_code, np.float32)
        key = (code.tobytes(), str(resolution), np.asarray(base_code, np.float32).tobytes(), _digest(region))
        return self._cached(
            key, lambda: self.space.extract_mesh(None, resolution, volume=self._local_volume(code, base_code, region))
        )

    def _local_volume(self, code: np.ndarray, base_code: np.ndarray, region: np.ndarray) -> torch.Tensor:
        base = np.asarray(base_code, np.float32)
        with self._lock:
            keep = self._keep_volumes.get(base.tobytes())
        if keep is None:
            keep = self.space.volume(self.map(base))
            with self._lock:
                self._keep_volumes[base.tobytes()] = keep
                while len(self._keep_volumes) > 4:
                    self._keep_volumes.popitem(last=False)
        return self.space.blend(self.map(code), keep, torch.as_tensor(region))

    def _cached(self, key: CacheKey, make: Callable[[], trimesh.Trimesh]) -> trimesh.Trimesh:
        with self._lock:
            if key in self.cache:
                self.cache.move_to_end(key)
                return self.cache[key]
        mesh = make()
        with self._lock:
            self.cache[key] = mesh
            while len(self.cache) > self.cfg.cache_size:
                self.cache.popitem(last=False)
        return mesh

    # --- along a direction -------------------------------------------------------------------
    def code_at(self, start: StartResult, direction: Direction, alpha: float) -> np.ndarray:
        if not np.isfinite(alpha):
            raise ExploreError("α is not a number")
        code: np.ndarray = (start.clip_code_opt + float(alpha) * direction.vector).astype(np.float32)
        return code

    def mesh_at(
        self, start: StartResult, direction: Direction, alpha: float, resolution: Resolution = "preview"
    ) -> trimesh.Trimesh:
        return self._mesh_of(start, direction, self.code_at(start, direction, alpha), resolution)

    def _mesh_of(self, start: StartResult, direction: Direction, code: np.ndarray, resolution: Resolution) -> trimesh.Trimesh:
        if direction.region is None:
            return self.decode(code, resolution)
        return self.decode_local(code, start.clip_code_opt, direction.region, resolution)

    def grid_at(self, start: StartResult, direction: Direction, alpha: float, resolution: Resolution = "preview") -> np.ndarray:
        """The SDF grid of the shape at α (what ``mesh_at`` meshes), uncached: for judging results."""
        code = self.code_at(start, direction, alpha)
        if direction.region is None:
            return self.space.decode_grid(self.map(code), resolution)
        return self.space.decode_grid(None, resolution, volume=self._local_volume(code, start.clip_code_opt, direction.region))

    def candidates(
        self, start: StartResult, direction: Direction, n: int = 8, resolution: Resolution = "preview"
    ) -> list[Candidate]:
        """``n`` shapes at uniformly spaced α in (0, α_max] of the direction's mode."""
        if n < 1:
            raise ExploreError("ask for at least one candidate")
        out = []
        for a in self.candidate_alphas(direction.mode, int(n)):
            code = self.code_at(start, direction, a)
            out.append(Candidate(float(a), self._mesh_of(start, direction, code, resolution), code))
        return out

    def render_sketch(self, mesh: trimesh.Trimesh | Shape | np.ndarray) -> np.ndarray:
        return render_sketch(mesh, size=self.cfg.sketch_size, category=self.category)

    def auto_alpha(
        self, start: StartResult, direction: Direction, edited_sketch: np.ndarray, n: int = 16, measure: str | None = None
    ) -> AutoAlpha:
        """The paper's automatic α: render each of ``n`` candidates' sketches and pick the one
        closest to I'. Both measures are computed; ``measure`` (default: the config's
        ``auto_alpha_measure``) says which picks: "drawing" (the strokes) or "vl" (E_I, the paper's)."""
        measure = measure or self.cfg.auto_alpha_measure
        if measure not in ("drawing", "vl"):
            raise ExploreError(f"unknown measure {measure!r} for automatic α: choose drawing or vl")
        try:
            target = self.vl.encode_images(edited_sketch)[0]
        except VLError as exc:
            raise ExploreError(f"the edited sketch cannot be used: {exc}") from None
        edited = np.asarray(edited_sketch)
        cands = self.candidates(start, direction, n, "preview")
        sketches: list[np.ndarray | None] = []
        for cand in cands:
            if len(cand.mesh.faces) == 0:
                sketches.append(None)
                continue
            sketches.append(self.render_sketch(cand.mesh))
        drawn = {i: s for i, s in enumerate(sketches) if s is not None and (s < 128).sum() >= 4}
        sims = [-1.0] * len(cands)
        dists = [float("inf")] * len(cands)
        if drawn:
            codes = self.vl.encode_images(np.stack(list(drawn.values())))
            for (i, sketch), s in zip(drawn.items(), codes @ target, strict=True):
                sims[i] = float(s)
                if sketch.shape == edited.shape[:2]:
                    dists[i] = drawing_distance(sketch, edited)
        if measure == "drawing" and np.isfinite(min(dists)):
            best = int(np.argmin(dists))
        else:
            best, measure = int(np.argmax(sims)), "vl"
        return AutoAlpha(cands[best].alpha, best, cands, sims, dists, measure)


def _digest(array: np.ndarray) -> bytes:
    return hashlib.blake2b(np.ascontiguousarray(array).tobytes(), digest_size=16).digest()
