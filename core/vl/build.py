"""``clipxplore build vl``: data, training, evaluation and export of the embedded VL model."""

from __future__ import annotations

import copy
import json
import time
from pathlib import Path

import numpy as np
import torch

from core.shapes import CATEGORIES
from core.shapes.dataset import cache_root
from core.vl.data import test_set
from core.vl.embedded import EMBEDDED_DIR, EmbeddedBackend, EmbeddedVL, export_embedded, ships_as_fp16
from core.vl.evaluate import evaluate, load_paraphrases
from core.vl.text_tower import TextTower
from core.vl.train import VLTrainConfig, load_training_data, train


def as_shipped(model: EmbeddedVL) -> EmbeddedVL:
    """A copy with the weights rounded to fp16 as the bundle stores them."""
    m = copy.deepcopy(model).eval()
    with torch.no_grad():
        for k, v in m.state_dict().items():
            if ships_as_fp16(k, v):
                v.copy_(v.half().float())
    return m


def speed(backend: EmbeddedBackend, sketch: np.ndarray, repeats: int = 30) -> dict:
    """Medians in ms: one sketch, one text, batches of 64."""

    def median(fn, n=repeats):
        fn()
        ts = []
        for _ in range(n):
            t0 = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t0)
        return round(1000 * float(np.median(ts)), 2)

    batch = np.repeat(sketch[None], 64, 0)
    texts = [f"a chair with armrests and a tall back number {i}" for i in range(64)]
    return {
        "one_sketch_ms": median(lambda: backend.encode_images(sketch)),
        "one_text_ms": median(lambda: backend.encode_texts("a chair with armrests and a tall back")),
        "sketches_64_ms": median(lambda: backend.encode_images(batch), 10),
        "texts_64_ms": median(lambda: backend.encode_texts(texts), 10),
        "threads": torch.get_num_threads(),
    }


def build_vl(
    steps: int | None = None,
    out: Path | None = None,
    workdir: Path | None = None,
    threads: int | None = None,
    cfg: VLTrainConfig | None = None,
    progress: bool = True,
) -> dict:
    cfg = cfg or VLTrainConfig()
    if steps is not None:
        cfg = VLTrainConfig(**{**cfg.__dict__, "steps": int(steps)})
    if threads:
        torch.set_num_threads(int(threads))
    out = Path(out) if out is not None else EMBEDDED_DIR
    recipe = f"-over{cfg.over_prob:g}" if cfg.over_prob > 0 else ""  # another recipe's checkpoints apart
    workdir = Path(workdir) if workdir is not None else cache_root() / "train" / f"vl-s{cfg.seed}-{cfg.data.key()}{recipe}"
    workdir.mkdir(parents=True, exist_ok=True)
    data = load_training_data(cfg)
    model, curve, seconds = train(cfg, workdir, data, progress=progress)
    shipped = as_shipped(model)
    text = TextTower()
    backend = EmbeddedBackend(shipped, text, {}, "unsaved")
    sets = {c: test_set(cfg.data, c) for c in cfg.data.categories}
    metrics = evaluate(backend, sets, load_paraphrases())
    metrics["speed"] = speed(
        backend, sets[CATEGORIES[0]].clean[0] if CATEGORIES[0] in sets else next(iter(sets.values())).clean[0]
    )
    manifest = {
        "train": {
            "config": cfg.to_json(),
            "steps": cfg.steps,
            "seconds": round(seconds, 1),
            "device": "cpu",
            "torch_threads": torch.get_num_threads(),
            "curve": curve,
        },
        "metrics": metrics,
    }
    export_embedded(model, out, manifest)
    (workdir / "metrics.json").write_text(json.dumps(metrics, indent=2))
    return manifest


def refresh_metrics(folder: Path | None = None, cfg: VLTrainConfig | None = None) -> dict:
    """Re-measure a built model on the current test sets and paraphrase file; the weights stay as they are."""
    from core.bundle import load_bundle, save_bundle
    from core.vl.embedded import KIND, load_embedded

    folder = Path(folder) if folder is not None else EMBEDDED_DIR
    cfg = cfg or VLTrainConfig()
    backend = load_embedded(folder)
    manifest, tensors = load_bundle(folder, KIND)
    sets = {c: test_set(cfg.data, c) for c in cfg.data.categories}
    metrics = evaluate(backend, sets, load_paraphrases())
    metrics["speed"] = manifest["metrics"].get("speed")
    manifest = {k: v for k, v in manifest.items() if k not in ("files", "bundle_format")}
    manifest["metrics"] = metrics
    save_bundle(folder, tensors, manifest)
    return metrics
