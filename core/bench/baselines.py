"""The attribute baselines in the shape space, traced from z̄.

The paper's: a linear SVM on the shape codes z̄ = E_S(S) of the very shapes (and the same
balanced sample, same C, same seed) whose vision-language codes trained the bundle's SVMs;
and, beside it, the toggle-pair direction (the mean z̄ difference over the same training
pairs) that the bundle's own attribute directions use. Each differs from its VL-space
counterpart only in the space it lives in. Tracing is the same: z(α) = z̄ ± α · gap · n,
with the class gap as the unit of α.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.explore.build import BundleBuildConfig, pair_directions, shape_codes, svm_directions
from core.explore.explorer import Explorer
from core.shapes import attributes
from core.shapes.dataset import cache_root, compute_grids
from core.vl.data import VLDataConfig, training_pairs, training_shapes


@dataclass(frozen=True)
class ShapeSpaceSVM:
    names: tuple[str, ...]
    normals: np.ndarray  # (k, 256) unit normals, positive side = has the attribute
    gaps: np.ndarray  # (k,) class gaps along each normal
    offsets: np.ndarray  # (k,) n·z + offset is z's signed distance to each hyperplane
    info: dict
    pair_normals: np.ndarray | None = None  # (k, 256) toggle-pair directions (core.explore.build.pair_directions)
    pair_gaps: np.ndarray | None = None

    def direction(self, attribute: str, sign: float, basis: str = "svm") -> np.ndarray:
        k = self.names.index(attribute)
        normals, gaps = (self.normals, self.gaps) if basis == "svm" else (self.pair_normals, self.pair_gaps)
        if normals is None or gaps is None:
            raise ValueError(f"the shape-space baseline has no {basis!r} directions")
        return (sign * gaps[k] * normals[k]).astype(np.float32)

    def positions(self, z: np.ndarray) -> np.ndarray:
        """Each attribute's reading of shape code(s) z: signed distance to its hyperplane in class
        gaps, positive for the part; (k,) for one code, (n, k) for n."""
        return (np.asarray(z, np.float32) @ self.normals.T + self.offsets) / self.gaps


def _cache_path(ex: Explorer, cfg: VLDataConfig, limit: int | None) -> Path:
    fields: dict[str, object] = {"files": dict(ex.bundle_manifest.shape_space_files), "data": cfg.key(), "limit": limit}
    if limit is not None:  # a limit keeps anchors and their partners (it once kept the first shapes)
        fields["keep"] = "anchors+partners"
    key = json.dumps(fields, sort_keys=True)
    return cache_root() / "bench" / f"shape-codes-{ex.category}-{hashlib.sha256(key.encode()).hexdigest()[:12]}.npy"


def training_shape_codes(
    ex: Explorer, limit: int | None = None, progress: bool = False, workers: int = 2
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(z̄ of the bundle's training shapes, their labels, partner, toggled: the toggle pairs as
    :func:`core.vl.data.training_pairs` gives them); codes cached under $CLIPXPLORE_CACHE/bench.
    ``limit`` keeps that many shapes: the first ``limit // 2`` anchors and their partners."""
    cfg = VLDataConfig(**BundleBuildConfig().data.__dict__)
    shapes, labels = training_shapes(cfg, ex.category)
    partner, toggled = training_pairs(cfg, ex.category)
    if limit is not None and limit < len(shapes):
        anchors = np.arange(min(limit // 2, len(shapes) // 2))
        keep = np.r_[anchors, partner[anchors]]
        shapes, labels, toggled = [shapes[i] for i in keep], labels[keep], toggled[keep]
        partner = np.r_[anchors + len(anchors), anchors]
    path = _cache_path(ex, cfg, limit)
    if path.exists():
        z = np.load(path, allow_pickle=False)
        if len(z) == len(shapes):
            return z, labels, partner, toggled
    grids = compute_grids(
        shapes, ex.space.config.input_resolution, workers=workers if len(shapes) >= 256 else 1, progress=progress
    )
    z = shape_codes(ex.space, grids).astype(np.float32)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp.npy")
    np.save(tmp, z, allow_pickle=False)
    tmp.replace(path)
    return z, labels, partner, toggled


def shape_space_svm(
    ex: Explorer, per_class: int | None = None, limit: int | None = None, progress: bool = False, workers: int = 2
) -> ShapeSpaceSVM:
    """The baseline's directions, trained like the bundle's (``BundleBuildConfig``'s sample size, C, seed)."""
    build = BundleBuildConfig()
    z, labels, partner, toggled = training_shape_codes(ex, limit, progress, workers)
    names = attributes(ex.category)
    normals, gaps, offsets, info = svm_directions(z, labels, names, per_class or build.svm_per_class, build.svm_c, build.seed)
    pair_normals, pair_gaps, _ = pair_directions([z], labels, partner, toggled, names)
    return ShapeSpaceSVM(names, normals, gaps, offsets, info, pair_normals, pair_gaps)
