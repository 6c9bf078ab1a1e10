"""``clipxplore build --category C``: the whole pipeline to one engine bundle, resumable.

dataset -> sketches (the VL training set's, cached) -> VL codes c_i = E_I(I_i) -> shape
codes z_i = E_S(S_i) (shipped shape space; trained first if missing) -> mapper F ->
attribute directions (toggle pairs; SVMs beside) -> bundle (``resources/bundles/C`` for the embedded backend) ->
metrics on held-out shapes. Every stage caches its output under
``$CLIPXPLORE_CACHE/train/bundle-C-<vl hash>``; a rerun continues where it stopped.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from core.bundle import BundleError, add_bundle_file, save_bundle, update_manifest
from core.explore.bundle import VERSION, bundle_dir, shape_space_files
from core.explore.demos import KIND
from core.mapper.model import CLIP2Shape
from core.mapper.train import MapperPairs, MapperTrainConfig, train_mapper
from core.shape_space.metrics import iou
from core.shape_space.space import SHAPE_SPACE_DIR, ShapeSpaceModel, load_shape_space
from core.shapes import Shape, attributes, sdf_grid
from core.shapes.dataset import build_dataset, cache_root, compute_grids
from core.threads import torch_threads
from core.vl import load as load_vl
from core.vl.base import VLBackend
from core.vl.data import SketchSet, VLDataConfig, concatenate, extension_set, training_set

EVAL_RESOLUTION = 65  # "IoU at 64³", as the shape space reports it


@dataclass(frozen=True)
class BundleBuildConfig:
    data: VLDataConfig = field(default_factory=VLDataConfig)
    # F also learns the attribute step, c(S) ± Δ_A → z(toggle(S, A)) (edit_pair_rows): on 100 validation
    # cases it lifted table attribute success × preservation 0.64 → 0.76 and chair 0.72 → 0.82 (docs/explore.md);
    # and then the steps from the co-optimized codes c̃ (co_optimized_rows): chair attribute 0.82 → 0.89, airplane
    # 0.80 → 0.88, text 0.80 → 0.89 / 0.70 → 0.80, co-optimized IoU ratio 0.97-0.998 → 0.99-1.00 (table flat at 0.76)
    mapper: MapperTrainConfig = field(default_factory=lambda: MapperTrainConfig(edit_pairs=True, coopt_rows=True))
    svm_per_class: int = 1200  # balanced: this many positive and negative codes (paper: > 1,000 each)
    svm_c: float = 1.0
    code_sample: int = 1024  # training codes kept for the confidence figure
    demo_shapes: int = 24
    eval_shapes: int = 50
    calibration_cases: int = 80  # validation additions and as many removals for the default α (0: none)
    seed: int = 0


def _stage(path: Path, make: Callable[[], np.ndarray]) -> np.ndarray:
    """Load ``path`` (.npy) if cached, else compute and save it."""
    if path.exists():
        cached: np.ndarray = np.load(path, allow_pickle=False)
        return cached
    arr = make()
    tmp = path.with_name(path.stem + ".tmp.npy")
    np.save(tmp, arr, allow_pickle=False)
    tmp.replace(path)
    return arr


def clip_codes(vl: VLBackend, images: np.ndarray, batch: int = 256) -> np.ndarray:
    return np.concatenate([vl.encode_images(images[i : i + batch]) for i in range(0, len(images), batch)])


def shape_codes(space: ShapeSpaceModel, grids: np.ndarray, batch: int = 64) -> np.ndarray:
    return np.concatenate([space.encode_grids(np.asarray(grids[i : i + batch], np.float32)) for i in range(0, len(grids), batch)])


def svm_directions(
    codes: np.ndarray, labels: np.ndarray, names: tuple[str, ...], per_class: int, c: float, seed: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, dict[str, Any]]]:
    """Per attribute: unit normal of a linear SVM (positive side = has it), class gap, offset, accuracy."""
    from sklearn.svm import LinearSVC

    normals: list[np.ndarray] = []
    gaps: list[float] = []
    offsets: list[float] = []
    info: dict[str, dict[str, Any]] = {}
    rng = np.random.default_rng([seed, 17])
    for k, name in enumerate(names):
        pos = np.flatnonzero(labels[:, k] > 0.5)
        neg = np.flatnonzero(labels[:, k] < 0.5)
        n = min(per_class, len(pos), len(neg))
        idx = np.concatenate([rng.choice(pos, n, replace=False), rng.choice(neg, n, replace=False)])
        y = np.r_[np.ones(n), np.zeros(n)]
        svm = LinearSVC(C=c, max_iter=20000, random_state=seed).fit(codes[idx], y)
        w = svm.coef_[0]
        norm = float(np.linalg.norm(w))
        unit = (w / norm).astype(np.float32)
        proj = codes[idx] @ unit
        gap = float(proj[:n].mean() - proj[n:].mean())
        normals.append(unit)
        gaps.append(gap)
        offsets.append(float(svm.intercept_[0] / norm))
        info[name] = {"per_class": int(n), "train_accuracy": float(svm.score(codes[idx], y)), "class_gap": gap}
    return np.stack(normals), np.array(gaps, np.float32), np.array(offsets, np.float32), info


def toggle_pairs(
    labels: np.ndarray, partner: np.ndarray, toggled: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The training set's toggle pairs (S, toggle(S, A)), each once: (first rows, their partners,
    the attribute slot toggled, whether the first row has it), in row order."""
    first = np.flatnonzero((partner > np.arange(len(partner))) & (toggled >= 0))
    k = toggled[first]
    return first, partner[first], k, labels[first, k] > 0.5


def pair_directions(
    codes: list[np.ndarray], labels: np.ndarray, partner: np.ndarray, toggled: np.ndarray, names: tuple[str, ...]
) -> tuple[np.ndarray, np.ndarray, dict[str, dict[str, Any]]]:
    """Per attribute A: the mean of c(S with A) − c(S without A) over the training set's toggle
    pairs (S, toggle(S, A)), averaged over the sketch variants in ``codes`` (one (N, m) array each,
    rows in the order of ``labels``); returns its unit vector, its length (the class gap of a pair)
    and the number of pairs.

    The pair differs by A alone, so the mean difference is the effect of adding A with everything
    else held; an SVM on unpaired codes also learns what merely goes with A in the data (on tables
    its normal is 0.77 cosine to this one for stretchers, and it adds fewer of them: docs/explore.md).
    """
    first, second, slot, first_has = toggle_pairs(labels, partner, toggled)
    with_a, without = np.where(first_has, first, second), np.where(first_has, second, first)
    normals, gaps, info = [], [], {}
    for k, name in enumerate(names):
        sel = slot == k
        if not sel.any():
            raise ValueError(f"the training set has no toggle pairs of {name}: it cannot give that attribute's direction")
        diff = np.mean([(c[with_a[sel]] - c[without[sel]]).mean(0) for c in codes], axis=0)
        gap = float(np.linalg.norm(diff))
        normals.append((diff / gap).astype(np.float32))
        gaps.append(gap)
        info[name] = {"pairs": int(sel.sum()), "class_gap": gap}
    return np.stack(normals), np.array(gaps, np.float32), info


def edit_pair_rows(
    codes: list[np.ndarray], z: np.ndarray, labels: np.ndarray, partner: np.ndarray, toggled: np.ndarray, deltas: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Mapper rows that teach F the attribute step: for each toggle pair (S, S') of attribute A,
    c(S) ± Δ_A → z(S') and c(S') ∓ Δ_A → z(S), the sign toward S' having A or not; Δ_A = ``deltas[A]``
    (the pair direction times its gap), for every sketch variant in ``codes``."""
    first, second, slot, first_has = toggle_pairs(labels, partner, toggled)
    step = np.where(first_has, -1.0, 1.0).astype(np.float32)[:, None] * deltas[slot]
    c_out = [x for c in codes for x in (c[first] + step, c[second] - step)]
    z_out = [x for _ in codes for x in (z[second], z[first])]
    return np.concatenate(c_out), np.concatenate(z_out)


def co_optimized_rows(
    c_opt: np.ndarray,
    c_clean: np.ndarray,
    codes: list[np.ndarray],
    z: np.ndarray,
    labels: np.ndarray,
    partner: np.ndarray,
    toggled: np.ndarray,
    deltas: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Mapper rows that start where the engine starts, at the co-optimized code c̃(S) of each
    training shape (``c_opt``, from its clean sketch code ``c_clean``): c̃(S) → z(S); and for each
    toggle pair (S, S') of attribute A, both ways, the sketch step c̃(S) + (c(S') − c(S)) → z(S')
    with c(S') from every sketch variant in ``codes`` (I' drawn clean or by hand) and the attribute
    step c̃(S) ± Δ_A → z(S') (``deltas`` as in :func:`edit_pair_rows`).

    F otherwise only sees steps from the sketch codes c, while every edit in the app steps from c̃,
    which co-optimization moved off them along what F is most sensitive to."""
    first, second, slot, first_has = toggle_pairs(labels, partner, toggled)
    step = np.where(first_has, -1.0, 1.0).astype(np.float32)[:, None] * deltas[slot]
    c_out, z_out = [c_opt], [z]
    for c in codes:
        c_out += [c_opt[first] + c[second] - c_clean[first], c_opt[second] + c[first] - c_clean[second]]
        z_out += [z[second], z[first]]
    c_out += [c_opt[first] + step, c_opt[second] - step]
    z_out += [z[second], z[first]]
    return np.concatenate(c_out), np.concatenate(z_out)


def build_bundle(
    category: str,
    vl_spec: str = "embedded",
    out: Path | None = None,
    workdir: Path | None = None,
    cfg: BundleBuildConfig = BundleBuildConfig(),
    progress: bool = True,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    vl = load_vl(vl_spec)
    out = Path(out) if out is not None else bundle_dir(category, vl)
    workdir = (
        Path(workdir)
        if workdir is not None
        else cache_root() / "train" / f"bundle-{category}-{vl.content_hash[:12]}-{cfg.data.key()}"
    )
    workdir.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    if not (SHAPE_SPACE_DIR / category / "manifest.json").exists():
        from core.shape_space.build import build_shape_space

        log(f"[{category}] no shipped shape space: training one first")
        build_shape_space(category)
    space = load_shape_space(category)
    # the shape codes and the mapper depend on the shape space: their stages are keyed by its
    # weights, so a retrained shape space never meets the codes or the mapper of the one before
    space_files = shape_space_files(category)
    space_key = hashlib.sha256(json.dumps(space_files, sort_keys=True).encode()).hexdigest()[:12]
    r = space.config.input_resolution

    def codes_of(ss: SketchSet, tag: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Clean and hand-drawn sketch codes and shape codes of a sketch set, each stage cached."""
        log(f"[{category}] vision-language codes of {2 * len(ss)} sketches{tag}")
        c_clean = _stage(workdir / f"c_clean{tag}.npy", lambda: clip_codes(vl, ss.clean))
        c_hand = _stage(workdir / f"c_hand{tag}.npy", lambda: clip_codes(vl, ss.hand))
        log(f"[{category}] shape codes of {len(ss)} shapes{tag}")
        grids = _stage(workdir / f"grids{r}{tag}.npy", lambda: compute_grids(ss.shapes, r, workers=2, progress=progress))
        return c_clean, c_hand, _stage(workdir / f"z-{space_key}{tag}.npy", lambda: shape_codes(space, grids))

    log(f"[{category}] sketches of the training shapes")
    ss = training_set(cfg.data, category)
    c_clean, c_hand, z = codes_of(ss, "")
    if cfg.mapper.extra_anchors:  # more shapes for F alone, after the VL training set's
        extra = extension_set(cfg.data, category, cfg.mapper.extra_anchors)
        more = codes_of(extra, f"-extension{cfg.mapper.extra_anchors}")
        ss = concatenate(ss, extra)
        c_clean, c_hand, z = (np.concatenate(pair) for pair in zip((c_clean, c_hand, z), more, strict=True))
    names = attributes(category)
    labels = ss.attrs[:, : len(names)]
    normals, gaps, pair_info = pair_directions([c_clean, c_hand], labels, ss.partner, ss.toggled, names)
    mcfg = MapperTrainConfig(
        **{
            **cfg.mapper.__dict__,
            "mapper": type(cfg.mapper.mapper)(**{**cfg.mapper.mapper.__dict__, "in_dim": vl.dim, "out_dim": z.shape[1]}),
        }
    )
    deltas = normals * gaps[:, None]
    c_in, z_out = [c_clean, c_hand], [z, z]
    if mcfg.edit_pairs:
        c_edit, z_edit = edit_pair_rows([c_clean, c_hand], z, labels, ss.partner, ss.toggled, deltas)
        c_in.append(c_edit)
        z_out.append(z_edit)
    first_cfg = dataclasses.replace(mcfg, coopt_rows=False)  # F of the first pass, whose c̃ the rows start from

    def fit(
        train_cfg: MapperTrainConfig, c_rows: list[np.ndarray], z_rows: list[np.ndarray], desc: str
    ) -> tuple[CLIP2Shape, list[dict[str, float]], float, int]:
        pairs = MapperPairs(np.concatenate(c_rows).astype(np.float32), np.concatenate(z_rows).astype(np.float32))
        # one thread: a 512-wide MLP on batches of 256 gains little from a second core and
        # crawls when anything else runs (measured: 60 -> 2 steps/s)
        with torch_threads(1):
            return (
                *train_mapper(train_cfg, pairs, workdir / f"mapper-{train_cfg.key()}-{space_key}", progress=progress, desc=desc),
                len(pairs.clip_codes),
            )

    mapper, curve, seconds, n_rows = fit(first_cfg, c_in, z_out, f"mapper {category}")
    if mcfg.coopt_rows:
        from core.explore.start import co_optimize_batch

        log(f"[{category}] co-optimized codes of the {len(ss)} training shapes")
        with torch_threads(2):
            c_opt = _stage(
                workdir / f"c_opt-{first_cfg.key()}-{space_key}.npy",
                lambda: co_optimize_batch(mapper, c_clean, z, progress=progress, desc=f"co-optimize {category}")[0],
            )
        c_rows, z_rows = co_optimized_rows(c_opt, c_clean, [c_clean, c_hand], z, labels, ss.partner, ss.toggled, deltas)
        first_seconds = seconds
        mapper, curve, seconds, n_rows = fit(mcfg, [*c_in, c_rows], [*z_out, z_rows], f"mapper {category} (from c̃)")
        seconds += first_seconds
    svm_normals, svm_gaps, offsets, svm_info = svm_directions(c_clean, labels, names, cfg.svm_per_class, cfg.svm_c, cfg.seed)
    for k, name in enumerate(names):
        pair_info[name]["cos_svm"] = float(normals[k] @ svm_normals[k])
    rng = np.random.default_rng([cfg.seed, 19])
    sample = c_clean[rng.choice(len(c_clean), min(cfg.code_sample, len(c_clean)), replace=False)]
    ds = build_dataset(category, cfg.data.dataset_n, seed=cfg.data.dataset_seed)
    test = ds.shapes("test")
    metrics = evaluate_bundle(category, vl, space, mapper, test[: cfg.eval_shapes], sample, progress=progress)
    metrics["svm"] = svm_info
    metrics["pairs"] = pair_info
    tensors = {
        "mapper": {k: v.half() for k, v in mapper.state_dict().items()},
        # the engine's attribute directions (toggle pairs), and the SVM hyperplanes beside them
        "directions": {
            "normals": torch.from_numpy(normals),
            "gaps": torch.from_numpy(gaps),
            "svm_normals": torch.from_numpy(svm_normals),
            "svm_gaps": torch.from_numpy(svm_gaps),
            "svm_offsets": torch.from_numpy(offsets),
        },
        "codes": {"train_sample": torch.from_numpy(sample).half()},
    }
    manifest = {
        "kind": KIND,
        "version": VERSION,
        "category": category,
        "dims": {"clip": vl.dim, "shape": int(z.shape[1])},
        "vl": vl.describe(),
        "shape_space": {"folder": f"shape_space/{category}", "files": space_files},
        "mapper": {
            "config": mcfg.mapper.to_json(),
            "train": {"config": mcfg.to_json(), "seconds": round(seconds, 1), "curve": curve, "pairs": n_rows},
        },
        "directions": list(names),
        "attribute_directions": "toggle_pairs",
        "demo_shapes": [s.to_json() for s in test[-cfg.demo_shapes :]],
        "data": {
            "vl_data_key": cfg.data.key(),
            "shapes": len(ss),
            "dataset": {k: ds.manifest[k] for k in ("n", "seed", "records_sha256", "generator_version")},
        },
        "metrics": metrics,
        "build_seconds": round(time.perf_counter() - t_start, 1),
    }
    save_bundle(out, tensors, manifest)
    (workdir / "metrics.json").write_text(json.dumps(metrics, indent=2))
    if cfg.calibration_cases:
        log(f"[{category}] default α on {2 * cfg.calibration_cases} validation cases")
        manifest = calibrate_bundle(category, vl, out, cfg.calibration_cases)
    log(f"[{category}] the demo shapes' co-optimized codes")
    return write_demo_starts(category, vl, out)


def write_demo_starts(category: str, vl: str | VLBackend = "embedded", folder: Path | None = None) -> dict[str, Any]:
    """Co-optimize the bundle's demo shapes and write their c̃ into it (core.explore.demo_starts),
    so that a demo starts without co-optimizing; the other weights are untouched. Returns the
    new manifest."""
    from core.explore import demo_starts
    from core.explore.config import DEFAULT_CONFIG
    from core.explore.explorer import load_explorer

    vl = load_vl(vl) if isinstance(vl, str) else vl
    folder = Path(folder) if folder is not None else bundle_dir(category, vl)
    cfg = dataclasses.replace(DEFAULT_CONFIG, shipped_demo_starts=False)
    starter = load_explorer(category, vl, folder=folder, cfg=cfg)._starter
    records = list(starter._manifest.demo_shapes)
    if not records:
        raise BundleError(f"the bundle at {folder} lists no demo shapes: there is nothing to start")
    tensors, entry = demo_starts.compute(
        records,
        lambda record: starter.shape_codes(Shape.from_json(record)),
        lambda c, z: starter.co_optimize(c, z),
        cfg,
    )
    return add_bundle_file(folder, demo_starts.STEM, tensors, **{demo_starts.STEM: entry})


def calibrate_bundle(category: str, vl: str | VLBackend = "embedded", folder: Path | None = None, n: int = 80) -> dict[str, Any]:
    """Calibrate the default α of each mode on validation cases and write them into the
    bundle's manifest (``alphas``); the weights are untouched. Returns the new manifest."""
    from core.explore.evaluate import calibrate_alphas
    from core.explore.explorer import load_explorer

    vl = load_vl(vl) if isinstance(vl, str) else vl
    folder = Path(folder) if folder is not None else bundle_dir(category, vl)
    ex = load_explorer(category, vl, folder=folder)
    t0 = time.perf_counter()
    alphas = calibrate_alphas(ex, n=n)
    for entry in alphas.values():
        entry["seconds"] = round(time.perf_counter() - t0, 1)
    return update_manifest(folder, alphas=alphas)


def evaluate_bundle(
    category: str,
    vl: VLBackend,
    space: ShapeSpaceModel,
    mapper: CLIP2Shape,
    shapes: Sequence[Shape],
    train_codes: np.ndarray,
    progress: bool = False,
) -> dict[str, Any]:
    """Co-optimization ablation on held-out shapes: IoU of D_S(E_S(S)), D_S(F(c)), D_S(F(c̃)) with S.

    The engine is made before the bundle exists, so its manifest holds no metrics yet: the
    confidence figure every start computes gets a placeholder typical IoU (its value is not
    part of what is measured here)."""
    from tqdm import tqdm

    from core.explore.config import ExploreConfig
    from core.explore.explorer import Explorer

    tensors = {
        "directions": {"normals": torch.zeros(1, vl.dim), "gaps": torch.ones(1)},
        "codes": {"train_sample": torch.from_numpy(np.asarray(train_codes, np.float32))},
    }
    manifest: dict[str, Any] = {"directions": ["_"], "metrics": {"iou_co_optimized": 1.0}}
    ex = Explorer(category, vl, space, mapper, manifest, tensors, ExploreConfig())

    def grid(z: np.ndarray) -> np.ndarray:
        return space.decode_grid(z, EVAL_RESOLUTION)

    rows = []
    for s in tqdm(shapes, desc=f"evaluate {category} bundle", disable=not progress):
        truth = sdf_grid(s, EVAL_RESOLUTION)
        t0 = time.perf_counter()
        st = ex.start(s)
        start_s = time.perf_counter() - t0
        rows.append(
            {
                "encoder": iou(grid(st.shape_code), truth),
                "mapped": iou(grid(ex.map(st.clip_code)), truth),
                "co_optimized": iou(grid(ex.map(st.clip_code_opt)), truth),
                "iterations": st.iterations,
                "start_s": start_s,
            }
        )

    def mean(k: str) -> float:
        return float(np.mean([r[k] for r in rows]))

    return {
        "eval_shapes": len(rows),
        "iou_encoder": mean("encoder"),
        "iou_mapped": mean("mapped"),
        "iou_co_optimized": mean("co_optimized"),
        "co_optimized_over_encoder": mean("co_optimized") / max(mean("encoder"), 1e-9),
        "co_opt_iterations_mean": mean("iterations"),
        "start_seconds_median": float(np.median([r["start_s"] for r in rows])),
    }
