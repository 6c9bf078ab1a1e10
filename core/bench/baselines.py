"""The paper's attribute baseline: a linear SVM in the shape space, traced from z̄.

Trained on the shape codes z̄ = E_S(S) of the very shapes (and the same balanced sample,
same C, same seed) whose vision-language codes trained the bundle's own directions, so
the two methods differ only in the space the hyperplane lives in. Tracing is the same:
z(α) = z̄ ± α · gap · n, with the class gap as the unit of α.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.explore.build import BundleBuildConfig, shape_codes, svm_directions
from core.explore.explorer import Explorer
from core.shapes import attributes
from core.shapes.dataset import cache_root, compute_grids
from core.vl.data import VLDataConfig, training_shapes


@dataclass(frozen=True)
class ShapeSpaceSVM:
    names: tuple[str, ...]
    normals: np.ndarray  # (k, 256) unit normals, positive side = has the attribute
    gaps: np.ndarray  # (k,) class gaps along each normal
    offsets: np.ndarray  # (k,) n·z + offset is z's signed distance to each hyperplane
    info: dict

    def direction(self, attribute: str, sign: float) -> np.ndarray:
        k = self.names.index(attribute)
        return (sign * self.gaps[k] * self.normals[k]).astype(np.float32)

    def positions(self, z: np.ndarray) -> np.ndarray:
        """Each attribute's reading of shape code(s) z: signed distance to its hyperplane in class
        gaps, positive for the part; (k,) for one code, (n, k) for n."""
        return (np.asarray(z, np.float32) @ self.normals.T + self.offsets) / self.gaps


def _cache_path(ex: Explorer, cfg: VLDataConfig, limit: int | None) -> Path:
    key = json.dumps({"files": ex.manifest["shape_space"]["files"], "data": cfg.key(), "limit": limit}, sort_keys=True)
    return cache_root() / "bench" / f"shape-codes-{ex.category}-{hashlib.sha256(key.encode()).hexdigest()[:12]}.npy"


def training_shape_codes(ex: Explorer, limit: int | None = None, progress: bool = False, workers: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """(z̄ of the bundle's training shapes, their labels); codes cached under $CLIPXPLORE_CACHE/bench."""
    cfg = VLDataConfig(**BundleBuildConfig().data.__dict__)
    shapes, labels = training_shapes(cfg, ex.category)
    if limit is not None:
        shapes, labels = shapes[:limit], labels[:limit]
    path = _cache_path(ex, cfg, limit)
    if path.exists():
        z = np.load(path, allow_pickle=False)
        if len(z) == len(shapes):
            return z, labels
    grids = compute_grids(shapes, ex.space.config.input_resolution, workers=workers if len(shapes) >= 256 else 1, progress=progress)
    z = shape_codes(ex.space, grids).astype(np.float32)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp.npy")
    np.save(tmp, z, allow_pickle=False)
    tmp.replace(path)
    return z, labels


def shape_space_svm(ex: Explorer, per_class: int | None = None, limit: int | None = None, progress: bool = False,
                    workers: int = 2) -> ShapeSpaceSVM:
    """The baseline's directions, trained like the bundle's (``BundleBuildConfig``'s sample size, C, seed)."""
    build = BundleBuildConfig()
    z, labels = training_shape_codes(ex, limit, progress, workers)
    names = attributes(ex.category)
    normals, gaps, offsets, info = svm_directions(z, labels, names, per_class or build.svm_per_class, build.svm_c, build.seed)
    return ShapeSpaceSVM(names, normals, gaps, offsets, info)
