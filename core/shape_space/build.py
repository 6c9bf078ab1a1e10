"""``clipxplore build shape-space``: train, evaluate on held-out shapes, export the bundle."""

from __future__ import annotations

import json
import platform
import time
from dataclasses import replace
from pathlib import Path

import torch

from core.bundle import update_manifest
from core.shape_space.evaluate import evaluate
from core.shape_space.space import SHAPE_SPACE_DIR, export_bundle, load_shape_space
from core.shape_space.train import TrainConfig, recipe_config, train, training_datasets
from core.shapes import GENERATOR_VERSION
from core.shapes.dataset import build_dataset, cache_root


def build_shape_space(
    category: str,
    steps: int | None = None,
    out: Path | None = None,
    workdir: Path | None = None,
    eval_shapes: int | None = None,
    progress: bool = True,
    threads: int | None = None,
    train_sets: int | None = None,
    recipe: str = "shipped",
    hours: float | None = None,
) -> dict:
    """Train (resuming if a checkpoint exists), evaluate, export; returns the manifest.

    ``recipe`` names the run's configuration (:data:`core.shape_space.train.RECIPES`); a
    recipe other than the shipped one exports beside the shipped bundles (under the cache)
    unless ``out`` says where. ``hours`` caps this call's training: when the schedule is not
    done by then, the run pauses at a checkpoint and nothing is exported; the returned
    ``{"paused_at": step, "steps": total}`` says so, and the same call resumes it."""
    if threads:
        torch.set_num_threads(threads)
    cfg = recipe_config(recipe, category)
    if steps is not None:
        cfg = replace(cfg, steps=int(steps))
    if eval_shapes is not None:
        cfg = replace(cfg, eval_shapes=int(eval_shapes))
    if train_sets is not None:
        cfg = replace(cfg, train_sets=int(train_sets))
    suffix = "" if recipe == "shipped" else f"-{recipe}"
    workdir = workdir or cache_root() / "train" / f"shape_space-{category}-s{cfg.seed}{suffix}"
    workdir.mkdir(parents=True, exist_ok=True)
    cfg = replanned(cfg, workdir)
    (workdir / "config.json").write_text(json.dumps(cfg.to_json(), indent=2))
    ds = build_dataset(category, cfg.n_shapes, seed=cfg.seed, world=cfg.world)
    t0 = time.perf_counter()
    budget = None if hours is None else float(hours) * 3600.0
    net, curve, seconds = train(cfg, workdir, progress=progress, budget_s=budget)
    reached = int(json.loads((workdir / "checkpoint.json").read_text())["step"])
    if reached < cfg.steps:
        return {"paused_at": reached, "steps": cfg.steps, "workdir": str(workdir), "training_seconds": round(seconds, 1)}
    beside = cache_root() / "built" / f"shape_space-{recipe}" / category
    out = out or (SHAPE_SPACE_DIR / category if recipe == "shipped" else beside)
    manifest = {
        "category": category,
        "train": cfg.to_json(),
        "dataset": {k: ds.manifest[k] for k in ("n", "seed", "splits", "records_sha256", "generator_version")},
        "training_data": [{k: d.manifest[k] for k in ("n", "seed", "records_sha256")} for d in training_datasets(cfg)],
        "generator_version": cfg.world,
        "recipe": recipe,
        "training_curve": curve,
        "training_seconds": round(seconds, 1),
        "device": str(next(net.parameters()).device) if torch.cuda.is_available() else f"cpu ({torch.get_num_threads()} threads)",
        "torch": torch.__version__,
        "python": platform.python_version(),
    }
    export_bundle(net, out, manifest)
    # evaluate what ships: the fp16 weights as loaded back (the weights are written once)
    evaluate_shape_space(category, out, cfg.eval_shapes, progress=progress)
    update_manifest(out, build_seconds=round(time.perf_counter() - t0, 1))
    return load_shape_space(out).manifest


def replanned(cfg: TrainConfig, workdir: Path) -> TrainConfig:
    """``cfg`` for a run resumed in ``workdir``: when its checkpoint was made under another horizon
    (steps), the change is recorded as a replan at the checkpoint's step (the learning rate anneals
    from there, :func:`core.checkpoint.planned_lr`), together with the run's earlier replans."""
    config, checkpoint = workdir / "config.json", workdir / "checkpoint.json"
    if not (config.is_file() and checkpoint.is_file()):
        return cfg
    old = json.loads(config.read_text())
    replans = tuple((int(a), int(b)) for a, b in old.get("replans", ()))
    if int(old.get("steps", cfg.steps)) == cfg.steps:
        return replace(cfg, replans=replans)
    step = int(json.loads(checkpoint.read_text())["step"])
    if step >= cfg.steps:
        raise ValueError(f"the run in {workdir} is at step {step:,} already: ask for more than {cfg.steps:,} steps")
    print(f"re-planned: {int(old['steps']):,} -> {cfg.steps:,} steps from step {step:,} (the learning rate anneals from there)")
    return replace(cfg, replans=(*replans, (step, int(old["steps"]))))


def evaluate_shape_space(
    category: str, folder: Path | None = None, eval_shapes: int | None = None, progress: bool = True
) -> dict:
    """Evaluate a built shape space again (after the metrics grew) and write the metrics into
    its manifest; the weights, and so every bundle that pins them, are untouched."""
    folder = Path(folder) if folder is not None else SHAPE_SPACE_DIR / category
    space = load_shape_space(folder)
    cfg = TrainConfig(category=category)
    world = space.manifest.get("generator_version", GENERATOR_VERSION)
    ds = build_dataset(category, cfg.n_shapes, seed=cfg.seed, world=world)
    metrics = evaluate(space, ds.shapes("test")[: eval_shapes or cfg.eval_shapes], progress=progress)
    return update_manifest(folder, metrics=metrics)
