"""Training data of the shape space: TSDF inputs and SDF point samples from the exact SDF.

Per shape: a TSDF grid at the encoder's resolution, and points dense near the surface
(surface samples of the shape's primitives jittered at two scales) plus uniform points,
each with its exact signed distance. Both are computed with both cores and cached under
the dataset's cache folder (never committed).
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from core.shapes import Shape, primitive_mesh, sdf, sdf_grid


@dataclass(frozen=True)
class PointSampling:
    """Where training points go: fractions near the surface (two jitter scales) and uniform."""

    points_per_shape: int = 16384
    near_fraction: float = 0.45
    mid_fraction: float = 0.3  # the rest is uniform in the cube
    near_sigma: float = 0.006
    mid_sigma: float = 0.03
    # share of the surface samples spread evenly over the shape's primitives instead of by
    # area, so a thin stretcher or strut gets as many samples as a table top (0: by area only)
    per_primitive: float = 0.0


def _sample_points(shape: Shape, sampling: PointSampling, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n = sampling.points_per_shape
    n_near = int(n * sampling.near_fraction)
    n_mid = int(n * sampling.mid_fraction)
    n_uni = n - n_near - n_mid
    mesh = primitive_mesh(shape)
    # exact surface samples of the union would need a boolean; primitives' surfaces that
    # fall inside another primitive just give extra inside points
    n_even = int((n_near + n_mid) * sampling.per_primitive)
    surf = _surface_samples(mesh.triangles, mesh.area_faces, n_near + n_mid - n_even, rng)
    if n_even:
        prims = shape.primitives
        counts = np.bincount(rng.integers(0, len(prims), n_even), minlength=len(prims))
        meshes = [(p.mesh(), int(k)) for p, k in zip(prims, counts, strict=True) if k]
        even = [_surface_samples(m.triangles, m.area_faces, k, rng) for m, k in meshes]
        # interleaved by a shuffle, so near and mid jitter both reach every primitive
        surf = np.concatenate([surf, *even])[rng.permutation(n_near + n_mid)]
    sigma = np.concatenate([np.full(n_near, sampling.near_sigma), np.full(n_mid, sampling.mid_sigma)])
    pts = np.concatenate([surf + rng.normal(size=surf.shape) * sigma[:, None], rng.uniform(-0.5, 0.5, (n_uni, 3))])
    return np.clip(pts, -0.5, 0.5).astype(np.float32)


def _surface_samples(triangles: np.ndarray, areas: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points uniform by area on a triangle soup."""
    face = rng.choice(len(areas), size=n, p=areas / areas.sum())
    r1, r2 = rng.random(n), rng.random(n)
    flip = r1 + r2 > 1
    r1[flip], r2[flip] = 1 - r1[flip], 1 - r2[flip]
    tri = triangles[face]
    return tri[:, 0] + r1[:, None] * (tri[:, 1] - tri[:, 0]) + r2[:, None] * (tri[:, 2] - tri[:, 0])


def _job(args) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    record, resolution, sampling, seed = args
    shape = Shape.from_json(record)
    pts = _sample_points(shape, sampling, seed)
    return (
        sdf_grid(shape, resolution).astype(np.float16),
        pts.astype(np.float16),
        sdf(shape, pts).astype(np.float16),
    )


@dataclass
class ShapeSamples:
    """Arrays for training: grids (N, R, R, R), points (N, P, 3), sdf (N, P); float16."""

    grids: np.ndarray
    points: np.ndarray
    sdf: np.ndarray

    def __len__(self) -> int:
        return len(self.grids)


def make_samples(
    shapes: Sequence[Shape],
    resolution: int,
    sampling: PointSampling = PointSampling(),
    seed: int = 0,
    workers: int | None = None,
    cache: Path | None = None,
    progress: bool = False,
) -> ShapeSamples:
    """Training samples of ``shapes``, cached in ``cache`` (an .npz path) when given; computed
    by ``workers`` processes (default: one per core)."""
    workers = workers or os.cpu_count() or 1
    if cache is not None and cache.exists():
        with np.load(cache, allow_pickle=False) as data:
            if len(data["grids"]) == len(shapes) and data["points"].shape[1] == sampling.points_per_shape:
                return ShapeSamples(data["grids"], data["points"], data["sdf"])
    from tqdm import tqdm

    jobs = [(s.to_json(), resolution, sampling, seed * 1_000_003 + i) for i, s in enumerate(shapes)]
    n, p = len(jobs), sampling.points_per_shape
    grids = np.empty((n, resolution, resolution, resolution), np.float16)
    points = np.empty((n, p, 3), np.float16)
    values = np.empty((n, p), np.float16)
    bar = tqdm(total=n, desc="shape-space samples", unit="shape", disable=not progress)
    results: Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]
    if workers <= 1 or n < 8:
        results = map(_job, jobs)
    else:
        pool = ProcessPoolExecutor(workers, mp_context=get_context("spawn"))
        results = pool.map(_job, jobs, chunksize=8)
    for i, (g, pt, v) in enumerate(results):
        grids[i], points[i], values[i] = g, pt, v
        bar.update(1)
    bar.close()
    if workers > 1 and n >= 8:
        pool.shutdown()
    if cache is not None:
        cache.parent.mkdir(parents=True, exist_ok=True)
        tmp = cache.with_name(cache.stem + ".tmp.npz")
        np.savez(tmp, grids=grids, points=points, sdf=values)
        tmp.replace(cache)
    return ShapeSamples(grids, points, values)
