"""Training and evaluation data of the embedded vision-language model.

Per category: the first ``train_per_category`` training shapes of the shape-space dataset
(same shapes, same splits as :mod:`core.shape_space`, so the mapper can reuse the
sketches) plus, for each, a *partner* that differs by one toggled attribute (a hard
negative, and a pair for the direction loss). Every shape gets its canonical sketch,
a hand-drawn variant and its generated captions. Sketches are rendered at 256 px, as
the app shows them, and stored at the tower's input size. Everything is cached on disk
under ``$CLIPXPLORE_CACHE/vl`` (never committed) and deterministic by seed.
"""

from __future__ import annotations

import hashlib
import json
import math
import multiprocessing
import warnings
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from core.shapes import (
    CATEGORIES,
    GENERATOR_VERSION,
    Shape,
    attributes,
    captions,
    toggle,
)
from core.shapes.dataset import build_dataset, cache_root
from core.sketch import hand_drawn, render_sketch
from core.vl.sketch_tower import downsample_u8

MAX_ATTRS = max(len(attributes(c)) for c in CATEGORIES)
DATA_VERSION = 1


@dataclass(frozen=True)
class VLDataConfig:
    categories: tuple[str, ...] = CATEGORIES
    dataset_n: int = 5000  # the shape-space dataset these shapes come from
    dataset_seed: int = 0
    train_per_category: int = 2500
    test_per_category: int = 300
    pairs_per_attribute: int = 30  # held-out (S, toggle(S, A)) pairs per attribute for the coupling measure
    render_size: int = 256
    size: int = 128
    captions_per_shape: int = 6
    hand_strength: float = 1.0
    seed: int = 0

    def key(self) -> str:
        d = asdict(self)
        d["version"] = DATA_VERSION
        d["generator"] = GENERATOR_VERSION
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:12]


@dataclass
class SketchSet:
    """Shapes with their sketches (clean and hand-drawn), labels and captions."""

    shapes: list[Shape]
    clean: np.ndarray  # (N, S, S) uint8
    hand: np.ndarray  # (N, S, S) uint8
    category: np.ndarray  # (N,) int64 index into CATEGORIES
    attrs: np.ndarray  # (N, MAX_ATTRS) float32 0/1, padded
    attr_mask: np.ndarray  # (N, MAX_ATTRS) bool: which slots are real attributes
    partner: np.ndarray  # (N,) index of the shape differing by one toggle, -1 if none
    toggled: np.ndarray  # (N,) slot of the attribute toggled to make the pair, -1 if none
    captions: list[list[str]]

    def __len__(self) -> int:
        return len(self.shapes)


def _labels(shape: Shape) -> tuple[np.ndarray, np.ndarray]:
    names = attributes(shape.category)
    vec = np.zeros(MAX_ATTRS, np.float32)
    mask = np.zeros(MAX_ATTRS, bool)
    for i, a in enumerate(names):
        vec[i] = float(shape.attributes[a])
        mask[i] = True
    return vec, mask


def _render_job(job: tuple) -> tuple[np.ndarray, np.ndarray]:
    shape_json, hand_seed, render_size, size, strength = job
    shape = Shape.from_json(shape_json)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        img = render_sketch(shape, size=render_size)
        hand = hand_drawn(img, hand_seed, strength=strength)
    return downsample_u8(img, size), downsample_u8(hand, size)


def _init_worker() -> None:
    cv2.setNumThreads(1)


def render_set(
    shapes: list[Shape], seeds: list[int], cfg: VLDataConfig, workers: int = 2, desc: str = "sketches"
) -> tuple[np.ndarray, np.ndarray]:
    """Clean and hand-drawn sketches of ``shapes`` at ``cfg.size``, in order."""
    jobs = [(s.to_json(), int(k), cfg.render_size, cfg.size, cfg.hand_strength) for s, k in zip(shapes, seeds, strict=True)]
    clean = np.empty((len(jobs), cfg.size, cfg.size), np.uint8)
    hand = np.empty_like(clean)
    bar = tqdm(total=len(jobs), desc=desc, unit="sketch", leave=False, disable=len(jobs) < 64)
    if workers <= 1 or len(jobs) < 64:
        results = map(_render_job, jobs)
        for i, (c, h) in enumerate(results):
            clean[i], hand[i] = c, h
            bar.update()
    else:
        ctx = multiprocessing.get_context("spawn")
        chunk = max(1, math.ceil(len(jobs) / (workers * 16)))
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker) as pool:
            for i, (c, h) in enumerate(pool.map(_render_job, jobs, chunksize=chunk)):
                clean[i], hand[i] = c, h
                bar.update()
    bar.close()
    return clean, hand


def _pairs(anchors: list[Shape], rng: np.random.Generator) -> list[tuple[Shape, int]]:
    """For each anchor, a partner with one attribute toggled (chosen at random)."""
    out = []
    for s in anchors:
        names = attributes(s.category)
        a = names[int(rng.integers(len(names)))]
        out.append((toggle(s, a), names.index(a)))
    return out


def _assemble(shapes: list[Shape], partner: list[int], toggled: list[int], clean, hand, n_captions: int) -> SketchSet:
    vecs, masks = zip(*(_labels(s) for s in shapes), strict=True)
    return SketchSet(
        shapes=shapes,
        clean=clean,
        hand=hand,
        category=np.array([CATEGORIES.index(s.category) for s in shapes], np.int64),
        attrs=np.stack(vecs),
        attr_mask=np.stack(masks),
        partner=np.array(partner, np.int64),
        toggled=np.array(toggled, np.int64),
        captions=[captions(s, n_captions) for s in shapes],
    )


def _save(path: Path, ss: SketchSet) -> None:
    path.mkdir(parents=True, exist_ok=True)
    for name in ("clean", "hand", "category", "attrs", "attr_mask", "partner", "toggled"):
        np.save(path / f"{name}.npy", getattr(ss, name), allow_pickle=False)
    (path / "shapes.json").write_text(json.dumps({"shapes": [s.to_json() for s in ss.shapes], "captions": ss.captions}))


def _load(path: Path) -> SketchSet | None:
    try:
        meta = json.loads((path / "shapes.json").read_text())
        arrays = {
            n: np.load(path / f"{n}.npy", allow_pickle=False)
            for n in ("clean", "hand", "category", "attrs", "attr_mask", "partner", "toggled")
        }
    except (OSError, ValueError):
        return None
    return SketchSet(shapes=[Shape.from_json(s) for s in meta["shapes"]], captions=meta["captions"], **arrays)


def _cached(path: Path, make) -> SketchSet:
    if (path / "shapes.json").exists():
        ss = _load(path)
        if ss is not None:
            return ss
    ss = make()
    tmp = path.with_name(path.name + ".tmp")
    _save(tmp, ss)
    if path.exists():
        import shutil

        shutil.rmtree(path)
    tmp.rename(path)
    return ss


def data_root(cfg: VLDataConfig) -> Path:
    return cache_root() / "vl" / f"data-{cfg.key()}"


def _anchored(cfg: VLDataConfig, category: str, first: int, count: int, stream: int):
    """Training anchors ``first`` to ``first + count`` of the shape-space dataset, then a toggled
    partner for each (random stream ``stream``): shapes, partner and toggled slot per row, and the
    stream's generator, left where the partners' draws end."""
    ds = build_dataset(category, cfg.dataset_n, seed=cfg.dataset_seed)
    anchors = ds.shapes("train")[first : first + count]
    rng = np.random.default_rng([cfg.seed, CATEGORIES.index(category), stream])
    pairs = _pairs(anchors, rng)
    n = len(anchors)
    shapes = anchors + [p for p, _ in pairs]
    partner = list(range(n, 2 * n)) + list(range(n))
    toggled = [k for _, k in pairs] * 2
    return shapes, partner, toggled, rng


def _training_shapes(cfg: VLDataConfig, category: str):
    return _anchored(cfg, category, 0, cfg.train_per_category, 11)


def _sketched(cfg: VLDataConfig, category: str, anchored, workers: int, desc: str) -> SketchSet:
    """An :func:`_anchored` set with its sketches (hand-drawn seeds from the same stream) and labels."""
    shapes, partner, toggled, rng = anchored
    seeds = [int(x) for x in rng.integers(0, 2**31, len(shapes))]
    clean, hand = render_set(shapes, seeds, cfg, workers, desc=f"{category} {desc} sketches")
    return _assemble(shapes, partner, toggled, clean, hand, cfg.captions_per_shape)


def training_shapes(cfg: VLDataConfig, category: str) -> tuple[list[Shape], np.ndarray]:
    """The training set's shapes and their attribute labels (one row per shape), without sketches."""
    shapes = _training_shapes(cfg, category)[0]
    return shapes, np.stack([_labels(s)[0] for s in shapes])[:, : len(attributes(category))]


def training_pairs(cfg: VLDataConfig, category: str) -> tuple[np.ndarray, np.ndarray]:
    """(partner, toggled) of the training set's shapes, in :func:`training_shapes`' order."""
    _, partner, toggled, _ = _training_shapes(cfg, category)
    return np.array(partner, np.int64), np.array(toggled, np.int64)


def training_set(cfg: VLDataConfig, category: str, workers: int = 2) -> SketchSet:
    """Anchors (first training shapes of the shape-space dataset) and their toggled partners."""

    return _cached(
        data_root(cfg) / f"train-{category}",
        lambda: _sketched(cfg, category, _training_shapes(cfg, category), workers, "training"),
    )


def extension_set(cfg: VLDataConfig, category: str, count: int, workers: int = 2) -> SketchSet:
    """The ``count`` training anchors after the training set's (the shape-space training split
    from ``train_per_category`` on) with toggled partners of their own, sketched as the training
    set is: shapes E_I never saw, for the mapper only (``MapperTrainConfig.extra_anchors``).
    Partner indices point inside this set."""

    def make() -> SketchSet:
        anchored = _anchored(cfg, category, cfg.train_per_category, count, 12)
        if len(anchored[0]) < 2 * count:
            held = cfg.train_per_category + len(anchored[0]) // 2
            raise ValueError(
                f"the {category} training split holds {held} shapes: "
                f"it has no {count} beyond the training set's {cfg.train_per_category}"
            )
        return _sketched(cfg, category, anchored, workers, "extension")

    return _cached(data_root(cfg) / f"extension-{category}-{count}", make)


def concatenate(a: SketchSet, b: SketchSet) -> SketchSet:
    """``a`` then ``b``, with ``b``'s partner indices moved past ``a``'s rows."""
    partner = np.where(b.partner >= 0, b.partner + len(a), -1)
    return SketchSet(
        shapes=a.shapes + b.shapes,
        clean=np.concatenate([a.clean, b.clean]),
        hand=np.concatenate([a.hand, b.hand]),
        category=np.concatenate([a.category, b.category]),
        attrs=np.concatenate([a.attrs, b.attrs]),
        attr_mask=np.concatenate([a.attr_mask, b.attr_mask]),
        partner=np.concatenate([a.partner, partner]),
        toggled=np.concatenate([a.toggled, b.toggled]),
        captions=a.captions + b.captions,
    )


def test_set(cfg: VLDataConfig, category: str, workers: int = 2) -> SketchSet:
    """Held-out test shapes, then for every attribute ``pairs_per_attribute`` (S, toggle(S, A))
    pairs with S lacking A (the coupling measure), from the test split."""

    def make() -> SketchSet:
        ds = build_dataset(category, cfg.dataset_n, seed=cfg.dataset_seed)
        test = ds.shapes("test")
        base = test[: cfg.test_per_category]
        shapes, partner, toggled = list(base), [-1] * len(base), [-1] * len(base)
        names = attributes(category)
        for k, a in enumerate(names):
            lacking = [s for s in test if not s.attributes[a]][: cfg.pairs_per_attribute]
            for s in lacking:
                i = len(shapes)
                shapes += [s, toggle(s, a)]
                partner += [i + 1, i]
                toggled += [k, k]
        rng = np.random.default_rng([cfg.seed, CATEGORIES.index(category), 13])
        seeds = [int(x) for x in rng.integers(0, 2**31, len(shapes))]
        clean, hand = render_set(shapes, seeds, cfg, workers, desc=f"{category} test sketches")
        return _assemble(shapes, partner, toggled, clean, hand, cfg.captions_per_shape)

    return _cached(data_root(cfg) / f"test-{category}", make)
