"""The headless ``clipxplore`` sub-commands (``clipxplore`` alone opens the app).

Sub-commands: ``dataset``, ``build``, ``explore``, ``bench`` and ``verify``. Errors the user can fix
print one clear line and exit with status 2: the project's own errors, and the system's (a file that
cannot be read, a folder that cannot be written, a full disk, memory running out), each with what
to do.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from core.errors import MEMORY_HINT, ClipXploreError, is_out_of_memory, system_error_message


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="clipxplore",
        description="Explore 3D shapes through a sketch, a sentence or a part. With no sub-command, opens the desktop app.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    ds = sub.add_parser(
        "dataset",
        help="write a dataset of the procedural shape world (meshes, SDF grids, attributes, captions)",
        description="Write shapes of the procedural world for outside tools: OBJ meshes, "
        "SDF grids (npz) and a JSON-lines file of attributes and captions.",
    )
    ds.add_argument("--category", required=True, help="chair, table, airplane or car")
    ds.add_argument("--n", type=int, required=True, help="number of shapes (split 80/10/10)")
    ds.add_argument("--out", required=True, type=Path, help="output folder")
    ds.add_argument("--seed", type=int, default=0)
    ds.add_argument("--resolution", type=int, default=64, help="SDF grid resolution (default 64)")
    ds.add_argument("--mesh-resolution", type=int, default=128, help="marching-cubes resolution of the OBJ meshes")
    ds.add_argument("--no-meshes", action="store_true", help="skip the OBJ meshes")
    ds.add_argument("--captions", type=int, default=6, help="captions per shape")
    ds.set_defaults(func=_cmd_dataset)

    build = sub.add_parser(
        "build",
        help="build a category's engine bundle, or train one model the app ships (resumable)",
        description="`clipxplore build --category chair` runs the whole pipeline (dataset, sketches, "
        "VL codes, shape space if missing, mapper, SVM directions, bundle) and prints its metrics. "
        "`build shape-space` and `build vl` train one model.",
    )
    build.add_argument(
        "--category", dest="bundle_category", metavar="CATEGORY", default=None, help="chair, table, airplane or car"
    )
    build.add_argument("--vl", default="embedded", help='vision-language model: "embedded" or "openai-clip:PATH"')
    build.add_argument(
        "--out",
        dest="bundle_out",
        metavar="DIR",
        type=Path,
        default=None,
        help="bundle folder (default: resources/bundles/CATEGORY)",
    )
    build.add_argument(
        "--mapper-steps", metavar="N", type=int, default=None, help="mapper training steps (default: the shipped schedule)"
    )
    build.add_argument(
        "--extra-anchors",
        metavar="N",
        type=int,
        default=None,
        help="train the mapper on N more training shapes (and toggled partners) than the VL model saw (default 0)",
    )
    build.add_argument(
        "--calibrate-only",
        action="store_true",
        help="only calibrate the existing bundle's default α and each attribute's gain on validation cases (about 4-5 minutes)",
    )
    build.set_defaults(func=_cmd_build_bundle)
    what = build.add_subparsers(dest="model", metavar="MODEL")
    ss = what.add_parser("shape-space", help="train, evaluate and export E_S/D_S of a category")
    ss.add_argument("--category", required=True, help="chair, table, airplane or car")
    ss.add_argument("--steps", type=int, default=None, help="training steps (default: the shipped schedule)")
    ss.add_argument("--out", type=Path, default=None, help="bundle folder (default resources/shape_space/CATEGORY)")
    ss.add_argument("--workdir", type=Path, default=None, help="checkpoints and cached samples (resumes from here)")
    ss.add_argument("--eval-shapes", type=int, default=None, help="held-out shapes to evaluate on (default 200)")
    ss.add_argument("--threads", type=int, default=None, help="torch CPU threads")
    ss.add_argument(
        "--train-sets",
        type=int,
        default=None,
        help="learn from the training splits of this many datasets (seeds 0, 1, ...; default 1)",
    )
    ss.add_argument(
        "--hours",
        type=float,
        default=None,
        help="train at most this long in this call, then pause at a checkpoint (the same command resumes)",
    )
    ss.add_argument(
        "--recipe",
        default="shipped",
        help="the run's configuration: shipped (the 1.1 world's schedule) or sharp (styled world, 64³ features)",
    )
    ss.add_argument(
        "--evaluate-only",
        action="store_true",
        help="only evaluate the built shape space again and write its metrics (no training)",
    )
    ss.set_defaults(func=_cmd_build_shape_space)
    vl = what.add_parser("vl", help="train, evaluate and export the embedded vision-language model (all categories)")
    vl.add_argument("--steps", type=int, default=None, help="training steps (default: the shipped schedule)")
    vl.add_argument("--out", type=Path, default=None, help="bundle folder (default resources/vl/embedded)")
    vl.add_argument("--workdir", type=Path, default=None, help="checkpoints (resumes from here)")
    vl.add_argument("--threads", type=int, default=None, help="torch CPU threads")
    vl.add_argument(
        "--over-prob",
        type=float,
        default=None,
        help="chance a toggled pair's sketch with the part is drawn over the other's (default 0, the shipped model's)",
    )
    vl.set_defaults(func=_cmd_build_vl)
    starts = what.add_parser(
        "demo-starts", help="co-optimize a bundle's demo shapes and ship their codes in it (demos start faster)"
    )
    starts.add_argument("--category", default="all", help="chair, table, airplane, car or all (default)")
    starts.add_argument("--vl", default="embedded", help='vision-language model: "embedded" or "openai-clip:PATH"')
    starts.set_defaults(func=_cmd_build_demo_starts)
    ex = sub.add_parser(
        "explore",
        help="explore from one shape along one direction, headless",
        description="Start from a shape (seed:N or a mesh file), pick one direction (attribute, text or sketch edit) "
        "and write the input, result and candidate meshes, sketches and summary.json to --out.",
    )
    ex.add_argument("--category", required=True, help="chair, table, airplane or car")
    ex.add_argument("--shape", required=True, help="seed:123 for a procedural shape, or a mesh file (OBJ/PLY/STL/OFF/GLB)")
    ex.add_argument(
        "--up",
        default="auto",
        metavar="AXIS",
        help="up axis of a mesh file: auto (guess it), x, y, z, -x, -y or -z (default auto)",
    )
    group = ex.add_mutually_exclusive_group(required=True)
    group.add_argument("--attribute", nargs="+", metavar="A", help="attributes to toggle (+A adds, -A removes)")
    group.add_argument("--text", nargs="+", metavar="T", help="target description, or input and target descriptions")
    group.add_argument("--sketch", nargs="+", metavar="PNG", help="edited sketch, or input and edited sketches")
    ex.add_argument(
        "--alpha",
        type=float,
        default=None,
        help="α along the direction, within the mode's trained range (attribute -1.5 to 1.5, text and sketch 0 to 2; "
        "default: the mode's calibrated α)",
    )
    ex.add_argument("--force", action="store_true", help="accept an α outside the trained range (up to 10× its bound)")
    ex.add_argument(
        "--candidates",
        type=int,
        default=None,
        metavar="N",
        help="write N candidates along the trajectory, 1 to 64 (with --auto-alpha: compare N, default 16)",
    )
    ex.add_argument("--auto-alpha", action="store_true", help="pick α by the paper's sketch similarity (sketch mode)")
    ex.add_argument(
        "--file-units",
        action="store_true",
        help="a mesh file's meshes are written in that file's own axes, position and size (default: the unit cube)",
    )
    ex.add_argument(
        "--whole-shape",
        action="store_true",
        help="regenerate the whole shape, D_S(F(c̃ + αΔ)) (the paper's), instead of the input with the change",
    )
    ex.add_argument("--vl", default="embedded", help='vision-language model: "embedded" or "openai-clip:PATH"')
    ex.add_argument("--out", required=True, type=Path, help="output folder")
    ex.add_argument("--json", action="store_true", help="print the summary as JSON")
    ex.set_defaults(func=_cmd_explore)
    bench = sub.add_parser(
        "bench",
        help="benchmark every exploration mode against the paper's baselines (bench.json + report.md)",
        description="Held-out cases per category (add a part the shape lacks, remove one it has), judged exactly "
        "against the generator's toggle(S, A); baselines, the model analysis and speed. --quick takes under a minute.",
    )
    bench.add_argument("--out", required=True, type=Path, help="output folder (bench.json, report.md, PNG figures)")
    bench.add_argument("--quick", action="store_true", help="two categories, two cases each, small baseline sample")
    bench.add_argument(
        "--categories", nargs="+", default=None, metavar="C", help="categories (default: all four; quick: chair table)"
    )
    bench.add_argument("--cases", type=int, default=None, help="cases per category (default 26; quick 2)")
    bench.add_argument("--speed-repeats", type=int, default=None, help="shapes for the speed section (0 skips it)")
    bench.add_argument("--seed", type=int, default=0)
    bench.add_argument("--workers", type=int, default=None, help="processes the categories are spread over (default 2)")
    bench.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    bench.set_defaults(func=_cmd_bench)
    verify = sub.add_parser(
        "verify",
        help="check every shipped model file against its SHA-256, from content",
        description="Hash every weight file of the shipped bundles (and the text encoder's) and compare it with its "
        "manifest or pinned digest; exit 0 when all match, 2 otherwise.",
    )
    verify.set_defaults(func=_cmd_verify)
    return parser


def _cmd_verify(args: argparse.Namespace) -> int:
    from core.verify import verify_shipped

    checks = verify_shipped()
    for c in checks:
        print(f"{'ok' if c.ok else 'FAILED'}  {c.path}{'' if c.ok else ': ' + c.message}")
    bad = [c for c in checks if not c.ok]
    print(f"{len(checks) - len(bad)} of {len(checks)} files match their SHA-256")
    return 2 if bad else 0


def _check_range(flag: str, value: int, lo: int, hi: int) -> None:
    if not lo <= value <= hi:
        raise ClipXploreError(f"{flag} {value}: give {lo:,} to {hi:,}")


def _cmd_build_bundle(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from core.explore.build import BundleBuildConfig, build_bundle

    if args.bundle_category is None:
        raise ClipXploreError("say which category to build: clipxplore build --category chair (or build shape-space / build vl)")
    if args.calibrate_only:
        from core.explore.build import calibrate_bundle

        manifest = calibrate_bundle(args.bundle_category, args.vl, folder=args.bundle_out)
        print(json.dumps({m: v["alpha"] for m, v in manifest["alphas"].items()}, indent=2))
        return 0
    cfg = BundleBuildConfig()
    if args.mapper_steps:
        cfg = replace(cfg, mapper=replace(cfg.mapper, steps=int(args.mapper_steps)))
    if args.extra_anchors:
        cfg = replace(cfg, mapper=replace(cfg.mapper, extra_anchors=int(args.extra_anchors)))
    manifest = build_bundle(args.bundle_category, args.vl, out=args.bundle_out, cfg=cfg)
    print(json.dumps(manifest["metrics"], indent=2))
    return 0


def _cmd_explore(args: argparse.Namespace) -> int:
    from core.explore.headless import run_explore

    summary = run_explore(
        args.category,
        args.shape,
        args.out,
        attribute=args.attribute,
        text=args.text,
        sketch=args.sketch,
        alpha=args.alpha,
        candidates=args.candidates,
        auto_alpha=args.auto_alpha,
        vl=args.vl,
        up=args.up,
        force=args.force,
        whole_shape=args.whole_shape,
        file_units=args.file_units,
    )
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"wrote {len(summary['files'])} files to {args.out} (α = {summary['alpha']:.3f}, {summary['direction']['label']})")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from core.bench import BenchConfig, write_report
    from core.bench.run import run_bench
    from core.shapes import CATEGORIES

    given = (("cases", args.cases), ("speed_repeats", args.speed_repeats), ("workers", args.workers))
    over = {k: v for k, v in given if v is not None}
    if args.workers is not None:
        _check_range("--workers", args.workers, 1, 64)
    if args.categories:
        unknown = [c for c in args.categories if c not in CATEGORIES]
        if unknown:
            raise ClipXploreError(f"unknown categories {', '.join(unknown)}: choose from {', '.join(CATEGORIES)}")
        over["categories"] = tuple(args.categories)
    if args.cases is not None:
        _check_range("--cases", args.cases, 1, 10_000)
    if args.speed_repeats is not None:
        _check_range("--speed-repeats", args.speed_repeats, 0, 1_000)
    cfg = BenchConfig.quick_run(seed=args.seed, **over) if args.quick else BenchConfig(seed=args.seed, **over)
    bench, extras = run_bench(cfg)
    out = write_report(bench, extras, args.out, figures=not args.no_figures)
    for cat, t in bench["targets"].items():
        got = {mode: {k: round(v["value"], 3) for k, v in t[mode].items() if k != "ahead_of_baselines"} for mode in t}
        print(f"{cat}: {json.dumps(got)}")
    print(f"wrote {out / 'bench.json'} and {out / 'report.md'} in {bench['seconds']:.0f} s")
    return 0


def _cmd_build_demo_starts(args: argparse.Namespace) -> int:
    from core.explore.build import write_demo_starts
    from core.shapes import CATEGORIES

    if args.category != "all" and args.category not in CATEGORIES:
        raise ClipXploreError(f"unknown category {args.category!r}: choose from {', '.join(CATEGORIES)} or all")
    for category in CATEGORIES if args.category == "all" else (args.category,):
        manifest = write_demo_starts(category, args.vl)
        print(f"{category}: {manifest['demo_starts']['shapes']} demo starts written")
    return 0


def _cmd_build_vl(args: argparse.Namespace) -> int:
    from core.vl.build import build_vl
    from core.vl.train import VLTrainConfig

    cfg = None
    if args.over_prob is not None:
        if not 0.0 <= args.over_prob <= 1.0:
            print(f"clipxplore build vl: --over-prob must be in [0, 1], got {args.over_prob}", file=sys.stderr)
            return 2
        cfg = VLTrainConfig(over_prob=float(args.over_prob))
    manifest = build_vl(steps=args.steps, out=args.out, workdir=args.workdir, threads=args.threads, cfg=cfg)
    metrics = {k: v for k, v in manifest["metrics"].items() if k != "per_attribute"}
    print(json.dumps(metrics, indent=2))
    return 0


def _cmd_build_shape_space(args: argparse.Namespace) -> int:
    from core.shape_space.build import build_shape_space, evaluate_shape_space

    if args.evaluate_only:
        manifest = evaluate_shape_space(args.category, folder=args.out, eval_shapes=args.eval_shapes)
        print(json.dumps(manifest["metrics"], indent=2))
        return 0
    manifest = build_shape_space(
        args.category,
        steps=args.steps,
        out=args.out,
        workdir=args.workdir,
        eval_shapes=args.eval_shapes,
        threads=args.threads,
        train_sets=args.train_sets,
        recipe=args.recipe,
        hours=args.hours,
    )
    if "paused_at" in manifest:
        print(f"paused at step {manifest['paused_at']} of {manifest['steps']}: run the same command again to resume")
        return 0
    print(json.dumps(manifest["metrics"], indent=2))
    return 0


def _cmd_dataset(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from core.shapes import captions, sdf_grid
    from core.shapes.dataset import build_dataset, iter_shapes
    from core.shapes.mesh import export_mesh, shape_mesh

    for flag, value, lo, hi in (
        ("--n", args.n, 3, 1_000_000),
        ("--resolution", args.resolution, 8, 256),  # 256³ float32 is 64 MB a shape
        ("--mesh-resolution", args.mesh_resolution, 16, 512),
        ("--captions", args.captions, 0, 100),
    ):
        _check_range(flag, value, lo, hi)
    ds = build_dataset(args.category, args.n, seed=args.seed, use_cache=False)
    out: Path = args.out
    (out / "grids").mkdir(parents=True, exist_ok=True)
    if not args.no_meshes:
        (out / "meshes").mkdir(parents=True, exist_ok=True)
    with open(out / "shapes.jsonl", "w") as f:
        for split, shape in tqdm(list(iter_shapes(ds)), desc=f"{args.category} shapes", unit="shape"):
            name = f"{split}_{shape.seed}"
            grid = sdf_grid(shape, args.resolution)
            np.savez_compressed(out / "grids" / f"{name}.npz", sdf=grid, resolution=args.resolution)
            record = {"name": name, "split": split, **shape.to_json(), "captions": captions(shape, args.captions)}
            if not args.no_meshes:
                export_mesh(shape_mesh(shape, args.mesh_resolution), out / "meshes" / f"{name}.obj")
                record["mesh"] = f"meshes/{name}.obj"
            record["grid"] = f"grids/{name}.npz"
            f.write(json.dumps(record) + "\n")
    (out / "manifest.json").write_text(json.dumps({**ds.manifest, "grid_resolution": args.resolution}, indent=2))
    print(f"wrote {args.n} {args.category} shapes to {out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return int(args.func(args))
    except ClipXploreError as exc:
        message = str(exc)
    except MemoryError:
        message = MEMORY_HINT
    except OSError as exc:
        message = system_error_message(exc)
    except (ImportError, RuntimeError) as exc:  # torch and native libraries report a memory limit so
        if not is_out_of_memory(exc):
            raise
        message = MEMORY_HINT
    print(f"clipxplore {args.command}: {' '.join(message.split())}", file=sys.stderr)
    return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
