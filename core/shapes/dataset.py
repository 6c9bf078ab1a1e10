"""Datasets of the shape world: splits, a balanced attribute sampler, an on-disk cache.

A dataset is a list of shape records per split. Records are cheap (no geometry); SDF
grids are computed on demand with both cores and cached beside the records under a cache
folder (``$CLIPXPLORE_CACHE``, else ``~/.cache/clipxplore``), never in the repository.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from core.errors import DatasetError
from core.shapes.world import (
    CATEGORIES,
    GENERATOR_VERSION,
    Shape,
    check_world,
    generate,
    generator,
    sdf_grid,
)

SPLITS = ("train", "val", "test")
SPLIT_FRACTIONS = (0.8, 0.1, 0.1)
SPLIT_SEED_OFFSET = {"train": 0, "val": 3_000_000, "test": 6_000_000}
DATASET_SEED_STRIDE = 10_000_000
PAPER_MIN_PER_ATTRIBUTE = 1000  # the paper trains each attribute SVM on >1,000 per side
BALANCE_WINDOW = 10.0  # an attribute this many shapes behind its target is drawn for sure
DEFAULT_ON_RATE = 0.35  # lets conflicting pairs both reach it and leave room for neither
MANIFEST_VERSION = 1
# Three mutually exclusive parts (a swivel base, rockers, stretchers) must share the
# training shapes, so a guarantee of k per side needs 2.5 k of them.
MIN_TRAIN_PER_GUARANTEE = 2.5
SMALL_SPLIT_DIVISOR = 3


def cache_root() -> Path:
    return Path(os.environ.get("CLIPXPLORE_CACHE", Path.home() / ".cache" / "clipxplore"))


def shape_seed(dataset_seed: int, split: str, index: int) -> int:
    """The generator seed of shape ``index`` of ``split``: splits never share a seed."""
    return int(dataset_seed) * DATASET_SEED_STRIDE + SPLIT_SEED_OFFSET[split] + int(index)


class BalancedSampler:
    """Draws attribute sets so that every attribute is on for a target share of shapes.

    Attributes are visited in a random order per shape; each is switched on with a
    probability that rises when it lags its target count and falls when it leads, unless
    a conflicting attribute is already on. Without this feedback, conflicts (a swivel base
    excludes rockers) would starve some attributes below the paper's 1,000 per side.
    """

    def __init__(self, category: str, on_rate: float = DEFAULT_ON_RATE):
        self.gen = generator(category)
        self.on_rate = float(on_rate)
        self.on = {a: 0 for a in self.gen.attributes}
        self.seen = 0

    def draw(self, rng: np.random.Generator) -> dict[str, bool]:
        attrs = {a: False for a in self.gen.attributes}
        for idx in rng.permutation(len(self.gen.attributes)):
            a = self.gen.attributes[idx]
            if any(attrs[b] for b in self.gen.conflicts.get(a, ())):
                continue
            lag = self.on_rate * (self.seen + 1) - self.on[a]
            p = self.on_rate + lag / BALANCE_WINDOW
            attrs[a] = bool(rng.random() < np.clip(p, 0.0, 1.0))
        for a, v in attrs.items():
            self.on[a] += int(v)
        self.seen += 1
        return attrs


@dataclass
class Dataset:
    """Shape records per split, with their manifest; grids come from :meth:`sdf_grids`."""

    category: str
    seed: int
    splits: dict[str, list[Shape]]
    manifest: dict = field(default_factory=dict)
    path: Path | None = None

    def shapes(self, split: str = "train") -> list[Shape]:
        if split not in self.splits:
            raise DatasetError(f"unknown split {split!r}: choose one of {', '.join(SPLITS)}")
        return self.splits[split]

    def attribute_counts(self, split: str = "train") -> dict[str, dict[str, int]]:
        shapes = self.shapes(split)
        out = {}
        for a in generator(self.category).attributes:
            on = sum(bool(s.attributes[a]) for s in shapes)
            out[a] = {"with": on, "without": len(shapes) - on}
        return out

    def sdf_grids(self, split: str = "train", resolution: int = 32, workers: int = 2, progress: bool = False) -> np.ndarray:
        """TSDF grids (N, R, R, R) float16 of a split, computed once and cached on disk."""
        shapes = self.shapes(split)
        cache = None if self.path is None else self.path / f"grids-{split}-{resolution}.npy"
        if cache is not None and cache.exists():
            grids = np.load(cache, mmap_mode="r", allow_pickle=False)
            if grids.shape == (len(shapes), resolution, resolution, resolution):
                return grids
        grids = compute_grids(shapes, resolution, workers=workers, progress=progress)
        if cache is not None:
            tmp = cache.with_suffix(".tmp.npy")
            np.save(tmp, grids)
            tmp.replace(cache)
        return grids


def _grid_job(args: tuple[dict, int]) -> np.ndarray:
    record, resolution = args
    return sdf_grid(Shape.from_json(record), resolution).astype(np.float16)


def compute_grids(shapes: Sequence[Shape], resolution: int, workers: int = 2, progress: bool = False) -> np.ndarray:
    """SDF grids of many shapes, using ``workers`` processes; deterministic order."""
    out = np.empty((len(shapes), resolution, resolution, resolution), dtype=np.float16)
    jobs = [(s.to_json(), resolution) for s in shapes]
    bar = _progress(len(jobs), f"SDF grids {resolution}³", progress)
    if workers <= 1 or len(jobs) < 8:
        for i, job in enumerate(jobs):
            out[i] = _grid_job(job)
            bar.update(1)
    else:
        with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
            for i, grid in enumerate(pool.map(_grid_job, jobs, chunksize=16)):
                out[i] = grid
                bar.update(1)
    bar.close()
    return out


def _progress(total: int, desc: str, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, disable=not enabled, unit="shape")


def split_sizes(n: int, fractions: Sequence[float] = SPLIT_FRACTIONS) -> dict[str, int]:
    n_val = max(1, round(n * fractions[1]))
    n_test = max(1, round(n * fractions[2]))
    return {"train": n - n_val - n_test, "val": n_val, "test": n_test}


def _records_hash(splits: dict[str, list[Shape]]) -> str:
    h = hashlib.sha256()
    for split in SPLITS:
        for s in splits[split]:
            h.update(json.dumps({"split": split, **s.to_json()}, sort_keys=True).encode())
            h.update(b"\n")
    return h.hexdigest()


def build_dataset(
    category: str,
    n: int,
    seed: int = 0,
    min_per_attribute: int | None = None,
    cache_dir: str | os.PathLike | None = None,
    use_cache: bool = True,
    world: str = GENERATOR_VERSION,
) -> Dataset:
    """``n`` shapes of ``category`` split 80/10/10 into train/val/test, deterministic by seed.

    ``world`` is the shape world the records are drawn from (:data:`core.shapes.WORLDS`).

    The training split holds at least ``min_per_attribute`` shapes with and as many
    without every attribute; the default is the paper's 1,000 where the split is large
    enough (2,500 or more shapes, so n ≥ 3,125), else a third of the split. A request that cannot be met
    raises :class:`DatasetError`.
    """
    if category not in CATEGORIES:
        generator(category)  # raises the user-facing error
    check_world(world)
    n = int(n)
    if n < 3:
        raise DatasetError(f"a dataset needs at least 3 shapes (one per split), got {n}")
    sizes = split_sizes(n)
    if min_per_attribute is None:
        roomy = sizes["train"] >= MIN_TRAIN_PER_GUARANTEE * PAPER_MIN_PER_ATTRIBUTE
        min_per_attribute = PAPER_MIN_PER_ATTRIBUTE if roomy else int(sizes["train"] // SMALL_SPLIT_DIVISOR)
    if MIN_TRAIN_PER_GUARANTEE * min_per_attribute > sizes["train"]:
        need = int(np.ceil(MIN_TRAIN_PER_GUARANTEE * min_per_attribute / SPLIT_FRACTIONS[0]))
        raise DatasetError(
            f"{sizes['train']} training shapes cannot hold {min_per_attribute} with and "
            f"{min_per_attribute} without each attribute (parts that exclude each other share "
            f"the shapes): ask for n ≥ {need}"
        )
    root = Path(cache_dir) if cache_dir is not None else cache_root() / "datasets"
    path = root / f"{category}-n{n}-s{seed}-g{world}"
    if use_cache and (path / "manifest.json").exists():
        ds = _load(path, world)
        if ds is not None and ds.manifest.get("min_per_attribute") == min_per_attribute:
            return ds
    # aim a little above the minimum: the sampler's feedback lags by about a window
    wanted = (min_per_attribute + 2 * BALANCE_WINDOW) / max(sizes["train"], 1)
    on_rate = min(max(DEFAULT_ON_RATE, wanted), 0.5)
    splits: dict[str, list[Shape]] = {}
    for split in SPLITS:
        sampler = BalancedSampler(category, on_rate)
        shapes = []
        for i in range(sizes[split]):
            s = shape_seed(seed, split, i)
            attrs = sampler.draw(np.random.default_rng([CATEGORIES.index(category), s, 1]))
            shapes.append(generate(category, s, attrs, world=world))
        splits[split] = shapes
    ds = Dataset(category, int(seed), splits, path=path)
    counts = ds.attribute_counts("train")
    short = {a: c for a, c in counts.items() if min(c.values()) < min_per_attribute}
    if short:
        raise DatasetError(f"the balanced sampler fell short of {min_per_attribute} per side for {short}")
    ds.manifest = {
        "manifest_version": MANIFEST_VERSION,
        "category": category,
        "n": n,
        "seed": int(seed),
        "generator_version": world,
        "splits": sizes,
        "min_per_attribute": min_per_attribute,
        "attribute_counts_train": counts,
        "records_sha256": _records_hash(splits),
    }
    if use_cache:
        _save(ds, path)
    return ds


def _save(ds: Dataset, path: Path) -> None:
    path.mkdir(parents=True, exist_ok=True)
    with open(path / "records.jsonl", "w") as f:
        for split in SPLITS:
            for s in ds.splits[split]:
                f.write(json.dumps({"split": split, **s.to_json()}, sort_keys=True) + "\n")
    (path / "manifest.json").write_text(json.dumps(ds.manifest, indent=2, sort_keys=True))
    ds.path = path


def _load(path: Path, world: str = GENERATOR_VERSION) -> Dataset | None:
    """A cached dataset, or None when the cache is stale or damaged (it is rebuilt)."""
    try:
        manifest = json.loads((path / "manifest.json").read_text())
        splits: dict[str, list[Shape]] = {s: [] for s in SPLITS}
        for line in (path / "records.jsonl").read_text().splitlines():
            rec = json.loads(line)
            splits[rec.pop("split")].append(Shape.from_json(rec))
    except (OSError, ValueError, KeyError):
        return None
    if manifest.get("generator_version") != world or _records_hash(splits) != manifest.get("records_sha256"):
        return None
    return Dataset(manifest["category"], manifest["seed"], splits, manifest, path)


def iter_shapes(ds: Dataset, splits: Iterable[str] = SPLITS):
    for split in splits:
        for s in ds.shapes(split):
            yield split, s
