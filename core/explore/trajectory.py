"""The trajectory c̃ + αΔ: its α range, F and D_S along it (with the decode cache), candidates
and the automatic α."""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import torch
import trimesh

from core.errors import ExploreError, VLError
from core.explore.compose import (
    WEIGHT_RESOLUTION,
    Pair,
    bounds,
    change_weights_of,
    compose_pairs,
    drop_loose_pieces,
    resample_weights,
)
from core.explore.config import ExploreConfig
from core.explore.contract import AUTO_ALPHA_MEASURES, AutoAlpha, Candidate, Direction, Resolution, StartResult, check_mode
from core.explore.input_field import InputField
from core.explore.part_prior import load_boxes, load_gain_shares, part_maps, where
from core.mapper.model import CLIP2Shape
from core.shape_space.meshing import Box
from core.shape_space.space import ShapeSpaceModel
from core.shapes import Shape
from core.shapes.mesh import grid_mesh_with_normals
from core.sketch import drawing_distance, render_sketch
from core.sketch.measure import EditedDrawing
from core.vl.base import VLBackend

CacheKey = tuple[bytes | str, ...]  # the code's bytes, the resolution, and for a local edit the base code and region


class Trajectory:
    """F and D_S of one category along c̃ + αΔ; thread-safe, meshes cached by code.

    A result is the input with the trajectory's change (:mod:`core.explore.compose`) when
    ``whole_shape`` is False (the default) and the start has an :class:`InputField`; with
    ``whole_shape`` it is the paper's D_S(F(c̃ + αΔ)), decoded whole.
    """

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
        self._part_maps: dict[str, np.ndarray] | None = None  # the part prior's maps, read on first use
        self._gain_shares: dict[str, float] | None = None  # each attribute's share of material gained on adding it
        self.whole_shape = not cfg.compose  # the paper's decode everywhere instead of the input edited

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

    def composes(self, start: StartResult) -> bool:
        """Whether results of ``start`` are the input edited (else the whole decoded shape)."""
        return not self.whole_shape and isinstance(start.input_field, InputField)

    def _mesh_of(self, start: StartResult, direction: Direction, code: np.ndarray, resolution: Resolution) -> trimesh.Trimesh:
        if self.composes(start):
            field = start.input_field
            assert isinstance(field, InputField)
            region = b"" if direction.region is None else _digest(direction.region)
            key = (code.tobytes(), str(resolution), field.key, region, repr(direction.parts))
            return self._cached(key, lambda: self._composed_mesh(field, direction, code, resolution))
        if direction.region is None:
            return self.decode(code, resolution)
        return self.decode_local(code, start.clip_code_opt, direction.region, resolution)

    def _composed_mesh(
        self, field: InputField, direction: Direction, code: np.ndarray, resolution: Resolution
    ) -> trimesh.Trimesh:
        grid, info = self.composed_grid(field, direction, code, resolution)
        mesh = grid_mesh_with_normals(grid)
        mesh.metadata.update({k: v for k, v in info.items() if k != "weights"})
        return mesh

    def composed_grid(
        self, field: InputField, direction: Direction, code: np.ndarray, resolution: Resolution
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """The input's grid with the change of D_S along the trajectory at ``code`` composed on it
        (:mod:`core.explore.compose`), and what was done: the weights w (``weights``, the grid's
        shape), the changed share of the cube (w > 0), the loose pieces dropped, what the change
        keeps and which decoded pairs it took.

        The fitted pair D_S(V_fit) → D_S(V_fit + ΔV) gives the losses (they take the input's own
        material). Where the decoded start agrees with the input in the edit's region (IoU ≥
        ``pair_agreement``), the start's own pair D_S(V(F(c̃))) → D_S(V(F(c̃ + αΔ))) gives the gains
        and adds its losses: it shows the thin parts the fitted volume loses. Elsewhere the fitted
        pair gives both."""
        res = self.space.resolution(resolution)
        c = self.cfg.composition
        allowed = self.part_region(tuple(a for a, _ in direction.parts))
        localized = allowed is not None or direction.region is not None
        moved_volume = self.space.volume(self.map(code))
        use_start = c.pair_agreement <= 1.0 and field.start_agreement(allowed, WEIGHT_RESOLUTION) >= c.pair_agreement
        keep = self.change_kind(direction.parts)
        within = None if allowed is None else self._reach(allowed)
        pairs: list[Pair] = []
        if use_start:
            volume = field.start_volume_at(moved_volume, direction.region)
            pairs.append(Pair(field.start_grid(res), self.space.decode_grid(None, res, volume=volume, within=within), keep))
        if keep != "gain" or not use_start:
            volume = field.volume_at(moved_volume, direction.region)
            moved = self.space.decode_grid(None, res, volume=volume, within=within)
            pairs.append(Pair(field.base_grid(res), moved, "loss" if use_start else keep))
        if res <= WEIGHT_RESOLUTION:  # the preview's grid, or a coarser one (thumbnails, soaks): its own weights
            pairs_w = pairs
        else:  # finer grids are the coarse one refined by doubling: its nodes are every step-th fine one
            step = (res - 1) // (WEIGHT_RESOLUTION - 1)
            pairs_w = [Pair(p.base[::step, ::step, ::step], p.moved[::step, ::step, ::step], p.keep) for p in pairs]
        if allowed is not None and allowed.shape[0] != pairs_w[0].base.shape[0]:
            allowed = resample_weights(allowed.astype(np.float32), pairs_w[0].base.shape[0]) > 0.5
        weights = resample_weights(change_weights_of(pairs_w, c, allowed, localized), res)
        grid = compose_pairs(field.input_grid(res), pairs, weights, c.truncation, c.overlap_voxels / (res - 1))
        grid, dropped = drop_loose_pieces(
            grid, weights, c.min_piece, field.input_grid(res), c.drop_detached, c.attach_voxels * (res - 1) // 64
        )
        info = {
            "weights": weights,
            "changed": float(np.mean(weights > 0)),
            "pieces_dropped": dropped,
            "keeps": keep,
            "pairs": "start+fitted" if len(pairs) == 2 else ("start" if use_start else "fitted"),
        }
        return grid, info

    def _reach(self, allowed: np.ndarray) -> Box | None:
        """The box (per axis, in [0, 1] across the cube) that holds every voxel a change kept to
        ``allowed`` can weigh: its cores lie in ``allowed`` and w reaches ``grow_voxels`` +
        2 · ``fade_voxels`` beyond them (a voxel more for the seam). Decodes are exact there."""
        c = self.cfg.composition
        found = bounds(allowed, c.grow_voxels + 2 * c.fade_voxels + 2)
        if found is None:
            return None
        cells = allowed.shape[0] - 1
        x, y, z = ((s.start / cells, (s.stop - 1) / cells) for s in found)
        return x, y, z

    def part_region(self, parts: tuple[str, ...]) -> np.ndarray | None:
        """Where ``parts`` may change (:mod:`core.explore.part_prior`, on the weights' 65³ grid); None: anywhere."""
        if not parts or not self.cfg.part_prior:
            return None
        with self._lock:
            if self._part_maps is None:
                self._part_maps = part_maps(load_boxes(self.category), WEIGHT_RESOLUTION)
            maps = self._part_maps
        return where(maps, {a: 1.0 for a in parts})

    def change_kind(self, parts: tuple[tuple[str, float], ...]) -> str:
        """What a change along ``parts`` may do: "gain" (only add material: adding armrests), "loss" (only
        take it away: removing them, or adding a back hole) or "both", from the attributes' gain shares
        (:func:`core.explore.part_prior.gain_shares`); "both" for a sketch or an unnamed text."""
        if not parts or not self.cfg.part_prior:
            return "both"
        with self._lock:
            if self._gain_shares is None:
                self._gain_shares = load_gain_shares(self.category)
            shares = self._gain_shares
        one_way = self.cfg.composition.one_way_share
        kinds = set()
        for a, sign in parts:
            share = shares.get(a)
            if share is None or 1.0 - one_way < share < one_way:
                return "both"
            adds = (share >= one_way) == (sign > 0)
            kinds.add("gain" if adds else "loss")
        return kinds.pop() if len(kinds) == 1 else "both"

    def grid_at(self, start: StartResult, direction: Direction, alpha: float, resolution: Resolution = "preview") -> np.ndarray:
        """The SDF grid of the shape at α (what ``mesh_at`` meshes), uncached: for judging results."""
        code = self.code_at(start, direction, alpha)
        if self.composes(start):
            assert isinstance(start.input_field, InputField)
            return self.composed_grid(start.input_field, direction, code, resolution)[0]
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
        """The automatic α: render each of ``n`` candidates' sketches and pick the one closest to I'.

        Every measure is computed; ``measure`` (default: the config's ``auto_alpha_measure``) says
        which picks: "edit" (the drawing judged where the edit acts: does the candidate show what
        was drawn and not what was erased, :class:`core.sketch.measure.EditedDrawing`), "drawing"
        (the strokes over the whole drawing) or "vl" (E_I, the paper's)."""
        measure = measure or self.cfg.auto_alpha_measure
        if measure not in AUTO_ALPHA_MEASURES:
            raise ExploreError(f"unknown measure {measure!r} for automatic α: choose {', '.join(AUTO_ALPHA_MEASURES)}")
        try:
            target = self.vl.encode_images(edited_sketch)[0]
        except VLError as exc:
            raise ExploreError(f"the edited sketch cannot be used: {exc}") from None
        edited = np.asarray(edited_sketch)
        original = np.asarray(start.sketch)
        edit = EditedDrawing(original, edited) if original.shape == edited.shape else None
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
        edits = [float("inf")] * len(cands)
        if drawn:
            codes = self.vl.encode_images(np.stack(list(drawn.values())))
            for (i, sketch), s in zip(drawn.items(), codes @ target, strict=True):
                sims[i] = float(s)
                if sketch.shape == edited.shape[:2]:
                    dists[i] = drawing_distance(sketch, edited)
                    if edit is not None:
                        edits[i] = edit.distance(sketch, whole=dists[i])
        by = {"edit": edits, "drawing": dists}
        if measure in by and not np.isfinite(min(by[measure])):
            measure = "drawing" if np.isfinite(min(dists)) else "vl"
        best = int(np.argmax(sims)) if measure == "vl" else plateau_pick(by[measure], self.cfg.auto_alpha_plateau)
        return AutoAlpha(cands[best].alpha, best, cands, sims, dists, measure, edits)


def plateau_pick(distances: list[float], plateau: float) -> int:
    """The last index (the largest α) whose distance is within ``plateau`` × the least of it."""
    d = np.asarray(distances, float)
    least = float(np.min(d))
    return int(np.flatnonzero(d <= least + plateau * abs(least)).max())


def _digest(array: np.ndarray) -> bytes:
    return hashlib.blake2b(np.ascontiguousarray(array).tobytes(), digest_size=16).digest()
