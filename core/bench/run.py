"""``clipxplore bench``: every mode against its baselines on held-out cases, judged exactly.

A case is a held-out test shape S and an attribute A to add (S lacks it) or remove (S has
it); the ground truth is toggle(S, A). From one start (co-optimization) per case:

- attribute: ours, c̃ + α·Δ_A (Δ_A in the VL space, on the attribute basis the bundle's
  calibration chose: the SVM normal or the toggle-pair difference) → F → D_S, against the
  paper's baseline, a linear SVM in the shape space traced from z̄, and the toggle-pair
  direction in the shape space (:mod:`core.bench.baselines`); ours on the other basis is
  reported beside as an ablation (``ours_other_basis``);
- text: ours, c̃ + α·(E_T(T') − E_T(T)), against F(E_T(T')) (the CLIP-Forge-like route, no
  exploration) and against ours from c instead of c̃ (no co-optimization);
- sketch: ours with the automatic α (the candidate whose rendered drawing is nearest I'),
  changing the shape only where the drawing changed (core.explore.local), against ours with
  the paper's pick (nearest in E_I), F(E_I(I')) (reconstruction from the edited sketch alone)
  and ours without co-optimization; beside them ours decoded everywhere (``ours_global``, the
  paper's straight D_S(F(c̃ + αΔ)), an ablation) and the unedited D_S(F(c̃)) (``no_edit``),
  the reference for what keeping S scores.

Every method is judged at its default α and at its best α among ``alphas`` candidates
along the trajectory (the candidate a user would pick: best success × preservation, in
sketch mode best gt_iou, by the exact judge). See docs/bench/README.md for the reading.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

from core.bench.baselines import ShapeSpaceSVM, shape_space_svm
from core.bench.measures import FrechetReference, cosine
from core.bench.speed import machine, speed
from core.explore.config import ExploreConfig
from core.explore.contract import MODES
from core.explore.evaluate import Case, cases
from core.explore.explorer import Explorer, load_explorer
from core.explore.judge import JUDGE_RESOLUTION, CaseJudge
from core.shapes import CATEGORIES, toggle
from core.shapes.dataset import build_dataset
from core.shapes.mesh import grid_to_mesh
from core.sketch import EmptySketchWarning, render_sketch
from core.threads import torch_threads
from core.vl.prompts import attribute_prompt_pair

VERSION = 1
METHODS = {
    "attribute": ("ours", "ours_global", "ours_other_basis", "svm_shape_space", "pairs_shape_space"),
    "text": ("ours", "ours_global", "mapper_direct", "no_coopt"),
    "sketch": ("ours", "ours_global", "ours_vl_pick", "edited_sketch_recon", "no_coopt", "no_edit"),
}
# ours with the attribute basis the calibration did not choose, and sketch edits decoded everywhere
# rather than where the drawing changed: ablations, not baselines to lead
ABLATIONS = {"ours_other_basis", "ours_global"}
# D_S(F(c̃)) unedited: what the whole-shape gt_iou gives for keeping S (a part is a small share of the
# volume, so not editing scores high: chairs 0.754 on the protocol), a reference, not a baseline
REFERENCES = {"no_edit"}
TARGETS = {  # the bars of "Your shape, edited" (results composed onto the input)
    "attribute": {"success": 0.88, "preservation": 0.95, "gt_iou": 0.85},
    "text": {"success": 0.77, "preservation": 0.95, "gt_iou": 0.80},
    "sketch": {"success": 0.85, "preservation": 0.95, "gt_iou": 0.88},
}


@dataclass(frozen=True)
class BenchConfig:
    categories: tuple[str, ...] = CATEGORIES
    cases: int = 26  # per category, half additions and half removals, cycling over attributes
    alphas: int = 4  # candidates along each trajectory for the best-α figures
    auto_n: int = 16  # candidates the automatic α chooses from (the app's default)
    svm_per_class: int | None = None  # shape-space baseline sample (None: the bundle's, 1,200)
    svm_limit: int | None = (
        None  # training shapes the baselines may use: the first limit / 2 anchors and their partners (None: all)
    )
    fd_reference: int = 200  # dataset sketches for the Fréchet reference
    speed_category: str = "chair"
    speed_repeats: int = 5
    co_opt_iterations: int | None = None  # None: the engine's (the paper's 2,000)
    workers: int = 2  # processes the categories are spread over
    threads: int = 1  # torch threads per process for the cases (the speed section uses the default)
    quick: bool = False
    seed: int = 0

    def explore_config(self) -> ExploreConfig:
        return ExploreConfig() if self.co_opt_iterations is None else ExploreConfig(co_opt_iterations=self.co_opt_iterations)

    @classmethod
    def quick_run(cls, **kw) -> BenchConfig:
        """Under a minute on 2 cores: two categories, two cases each, smaller baseline and reference."""
        base = {
            "categories": ("chair", "table"),
            "cases": 2,
            "svm_per_class": 200,
            "svm_limit": 600,
            "fd_reference": 32,
            "speed_repeats": 1,
            "quick": True,
        }
        return cls(**{**base, **kw})


@dataclass
class _Judged:
    alpha: float | None
    grid: np.ndarray
    scores: dict = field(default_factory=dict)


def _score(mode: str, s: dict) -> tuple:
    return (s["gt_iou"],) if mode == "sketch" else (s["success"] * s["preservation"], s["gt_iou"])


class _CaseRun:
    """One case: the start, a decode cache and the judge."""

    def __init__(self, ex: Explorer, case: Case):
        self.ex, self.case = ex, case
        self.judge = CaseJudge(case.shape, case.attribute)
        self._grids: dict[bytes, np.ndarray] = {}
        t0 = time.perf_counter()
        self.start = ex.start(case.shape)
        self.start_s = time.perf_counter() - t0

    def grid(self, z: np.ndarray) -> np.ndarray:
        """D_S(z) at the judge's resolution, cached; a (R, R, R) array is a decoded grid already."""
        if np.ndim(z) == 3:
            return z
        key = np.asarray(z, np.float32).tobytes()
        if key not in self._grids:
            self._grids[key] = self.ex.space.decode_grid(z, JUDGE_RESOLUTION)
        return self._grids[key]

    def judged(self, z: np.ndarray, alpha: float | None) -> _Judged:
        g = self.grid(z)
        return _Judged(alpha, g, self.judge.judge(g))

    def trajectory(self, mode: str, z_of_alpha, default_alpha: float, alphas) -> dict:
        """Judge z(α) at the default α and along the candidates; keep the default and the best."""
        points = sorted({float(default_alpha), *(float(a) for a in alphas)})
        judged = {a: self.judged(z_of_alpha(a), a) for a in points}
        best = max(points, key=lambda a: (_score(mode, judged[a].scores), -abs(a - default_alpha)))
        return {
            "default": judged[float(default_alpha)],
            "best": judged[best],
            "curve": [{"alpha": a, **judged[a].scores} for a in points],
        }

    def single(self, z: np.ndarray) -> dict:
        j = self.judged(z, None)
        return {"default": j, "best": j, "curve": []}


def _sketch_code(ex: Explorer, grid: np.ndarray) -> np.ndarray | None:
    """E_I of the rendered sketch of a result grid; None when the result is empty."""
    mesh = grid_to_mesh(grid)
    if len(mesh.faces) == 0:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", EmptySketchWarning)
        sketch = ex.render_sketch(mesh)
    if int((sketch < 128).sum()) < 4:
        return None
    return ex.vl.encode_images(sketch)[0]


def run_case(ex: Explorer, svm: ShapeSpaceSVM, case: Case, cfg: BenchConfig) -> dict:
    """All modes and methods on one case; per method the default-α and best-α judgements."""
    run = _CaseRun(ex, case)
    st, a = run.start, case.attribute
    sign = 1.0 if case.add else -1.0
    F = ex.map
    out: dict = {"seed": case.shape.seed, "attribute": a, "add": case.add, "start_s": run.start_s, "iterations": st.iterations}
    results: dict = {}

    d = ex.attribute_direction({a: sign})
    other = [b for b in ex.attribute_bases if b != ex.attribute_basis]
    d_other = ex.attribute_direction({a: sign}, basis=other[0]) if other else d
    grid_a = ex.candidate_alphas("attribute", cfg.alphas)
    dz, dz_pairs = svm.direction(a, sign), svm.direction(a, sign, basis="pairs")
    alpha_a = ex.default_alpha("attribute")
    results["attribute"] = {
        "ours": run.trajectory("attribute", lambda al: ex.grid_at(st, d, al, JUDGE_RESOLUTION), alpha_a, grid_a),
        "ours_global": run.trajectory("attribute", lambda al: F(ex.code_at(st, d, al)), alpha_a, grid_a),
        "ours_other_basis": run.trajectory(
            "attribute", lambda al: ex.grid_at(st, d_other, al, JUDGE_RESOLUTION), alpha_a, grid_a
        ),
        "svm_shape_space": run.trajectory("attribute", lambda al: st.shape_code + al * dz, alpha_a, grid_a),
        "pairs_shape_space": run.trajectory("attribute", lambda al: st.shape_code + al * dz_pairs, alpha_a, grid_a),
    }

    pos, neg = attribute_prompt_pair(ex.category, a)
    src, dst = (neg, pos) if case.add else (pos, neg)
    d = ex.text_direction(dst, src)
    grid_t = ex.candidate_alphas("text", cfg.alphas)
    target_text = ex.vl.encode_texts([dst])[0]
    results["text"] = {
        "ours": run.trajectory("text", lambda al: ex.grid_at(st, d, al, JUDGE_RESOLUTION), ex.default_alpha("text"), grid_t),
        "ours_global": run.trajectory("text", lambda al: F(st.clip_code_opt + al * d.vector), ex.default_alpha("text"), grid_t),
        "mapper_direct": run.single(F(target_text)),
        "no_coopt": run.trajectory("text", lambda al: F(st.clip_code + al * d.vector), ex.default_alpha("text"), grid_t),
    }

    edited = render_sketch(toggle(case.shape, a), size=ex.cfg.sketch_size, category=ex.category)
    target_sketch = ex.vl.encode_images(edited)[0]
    d = ex.sketch_direction(st, edited)
    grid_s = ex.candidate_alphas("sketch", cfg.alphas)
    t0 = time.perf_counter()
    auto = ex.auto_alpha(st, d, edited, n=cfg.auto_n)
    out["auto_alpha_s"] = time.perf_counter() - t0
    st_raw = dataclasses.replace(st, clip_code_opt=st.clip_code, input_field=None)  # no co-optimization, no fit
    auto_raw = ex.auto_alpha(st_raw, d, edited, n=cfg.auto_n)
    d_global = dataclasses.replace(d, region=None)
    auto_global = ex.auto_alpha(st, d_global, edited, n=cfg.auto_n)

    @functools.cache  # the auto-α row and the trajectory judge some α both: decode each once
    def ours(al: float) -> np.ndarray:
        return ex.grid_at(st, d, al, JUDGE_RESOLUTION)

    # every candidate automatic α chose from, judged: what each fixed α would have scored
    out["auto_alpha"] = {
        "alphas": [float(c.alpha) for c in auto.candidates],
        "success": [bool(run.judged(ours(c.alpha), c.alpha).scores["success"]) for c in auto.candidates],
        "index": int(auto.index),
        "measure": auto.measure,
    }

    results["sketch"] = {
        "ours": run.trajectory("sketch", ours, auto.alpha, grid_s),
        "ours_global": run.trajectory("sketch", lambda al: F(st.clip_code_opt + al * d.vector), auto_global.alpha, grid_s),
        "ours_vl_pick": run.trajectory("sketch", ours, auto.candidates[int(np.argmax(auto.similarities))].alpha, grid_s),
        "edited_sketch_recon": run.single(F(target_sketch)),
        "no_coopt": run.trajectory("sketch", lambda al: ex.grid_at(st_raw, d, al, JUDGE_RESOLUTION), auto_raw.alpha, grid_s),
        "no_edit": run.single(F(st.clip_code_opt)),
    }

    # CLIP similarity and the embeddings the Fréchet distance needs (default and best α)
    targets = {"attribute": None, "text": target_text, "sketch": target_sketch}
    for mode, methods in results.items():
        for r in methods.values():
            for which in ("default", "best"):
                j: _Judged = r[which]
                if "embedding" not in j.scores:
                    emb = _sketch_code(ex, j.grid)
                    j.scores["embedding"] = emb
                    if targets[mode] is not None:
                        j.scores["clip_s"] = 0.0 if emb is None else cosine(emb, targets[mode])

    # the model analysis: reconstruction from c, from c̃, and of the shape space alone
    def recon_iou(z: np.ndarray) -> float:
        return run.judge.source_iou(run.grid(z))

    out["recon"] = {
        "shape_space_iou": recon_iou(st.shape_code),
        "mapper_iou": recon_iou(F(st.clip_code)),
        "coopt_iou": recon_iou(F(st.clip_code_opt)),
    }
    # the judge on reconstructions: D_S(E_S(S)) is not edited, D_S(E_S(toggle(S, A))) is
    z_t = ex.space.encode_shape(toggle(case.shape, a))
    out["judge"] = {
        "reconstructed": [not run.judge.shows_edit(run.grid(st.shape_code)), bool(run.judge.shows_edit(run.grid(z_t)))],
        "perturbed": _judge_perturbed(run.judge, case, cfg.seed),
    }
    out["results"] = results
    out["shape"] = case.shape
    return out


PERTURB_VOXELS = 0.75  # standard deviation of the smooth SDF noise, in voxels at 64³
PERTURB_TRIALS = 3


def _judge_perturbed(judge: CaseJudge, case: Case, seed: int) -> list[bool]:
    """The judge on exact held-out shapes under decoder-like noise: S and toggle(S, A) with a
    smooth random SDF offset (σ = PERTURB_VOXELS voxels, correlated over ~2 voxels) must be
    judged not edited and edited."""
    from scipy.ndimage import gaussian_filter

    from core.shapes import sdf_grid

    rng = np.random.default_rng([seed, int(case.shape.seed), 23])
    right = []
    for shape, edited in ((case.shape, False), (toggle(case.shape, case.attribute), True)):
        base = sdf_grid(shape, JUDGE_RESOLUTION)
        for _ in range(PERTURB_TRIALS):
            noise = gaussian_filter(rng.normal(size=base.shape), 2.0)
            noise *= PERTURB_VOXELS / (JUDGE_RESOLUTION - 1) / max(float(noise.std()), 1e-12)
            right.append(bool(judge.shows_edit(base + noise.astype(np.float32))) == edited)
    return right


def _mean(xs) -> float:
    xs = [float(x) for x in xs]
    return float(np.mean(xs)) if xs else float("nan")


def _summary(mode: str, judged: list[dict], reference: FrechetReference) -> dict:
    s = {
        "n": len(judged),
        "success": _mean(j["success"] for j in judged),
        "preservation": _mean(j["preservation"] for j in judged),
        "gt_iou": _mean(j["gt_iou"] for j in judged),
    }
    s["success_x_preservation"] = _mean(j["success"] * j["preservation"] for j in judged)
    if mode != "attribute":
        s["clip_s"] = _mean(j["clip_s"] for j in judged)
    embs = [j["embedding"] for j in judged if j["embedding"] is not None]
    s["fd"] = reference.distance(np.stack(embs)) if len(embs) >= 2 else float("nan")
    s["empty_results"] = len(judged) - len(embs)
    return s


def summarise_category(rows: list[dict], reference: FrechetReference) -> dict:
    out: dict = {}
    for mode in MODES:
        out[mode] = {}
        for method in METHODS[mode]:
            default = [r["results"][mode][method]["default"].scores for r in rows]
            best = [r["results"][mode][method]["best"].scores for r in rows]
            m = _summary(mode, default, reference)
            m["best_alpha"] = _summary(mode, best, reference)
            m["by_direction"] = {
                k: _summary(mode, [r["results"][mode][method]["default"].scores for r in rows if r["add"] == add], reference)
                for k, add in (("add", True), ("remove", False))
                if any(r["add"] == add for r in rows)
            }
            alphas = [r["results"][mode][method]["default"].alpha for r in rows]
            m["alpha"] = None if alphas[0] is None else _mean(alphas)
            out[mode][method] = m
    out["recon"] = {k: _mean(r["recon"][k] for r in rows) for k in ("shape_space_iou", "mapper_iou", "coopt_iou")}
    out["judge_accuracy"] = _mean(x for r in rows for x in r["judge"]["perturbed"])
    out["judge_accuracy_reconstructed"] = _mean(x for r in rows for x in r["judge"]["reconstructed"])
    out["auto_alpha"] = auto_alpha_summary([r["auto_alpha"] for r in rows])
    out["curves"] = {
        mode: {method: _curve(rows, mode, method) for method in METHODS[mode] if rows[0]["results"][mode][method]["curve"]}
        for mode in MODES
    }
    return out


def auto_alpha_summary(rows: list[dict]) -> dict:
    """Sketch mode: automatic α's success against each fixed α's over the same candidates (the
    bar: automatic α at least as good as the best fixed α)."""
    success = np.array([r["success"] for r in rows], float)
    picked = float(np.mean([r["success"][r["index"]] for r in rows]))
    fixed = success.mean(axis=0)
    best = int(np.argmax(fixed))
    return {
        "success": picked,
        "fixed": [{"alpha": a, "success": float(v)} for a, v in zip(rows[0]["alphas"], fixed, strict=True)],
        "best_fixed_alpha": float(rows[0]["alphas"][best]),
        "best_fixed_success": float(fixed[best]),
        "met": bool(picked >= fixed[best] - 1e-9),
    }


def _curve(rows: list[dict], mode: str, method: str) -> list[dict]:
    """Mean score against α over the candidate grid (the default α, which varies by case in sketch mode, left out)."""
    by_alpha: dict[float, list[dict]] = {}
    for r in rows:
        default = r["results"][mode][method]["default"].alpha
        for p in r["results"][mode][method]["curve"]:
            if p["alpha"] != default or mode != "sketch":
                by_alpha.setdefault(round(p["alpha"], 4), []).append(p)
    return [
        {
            "alpha": a,
            "n": len(ps),
            **{k: _mean(p[k] for p in ps) for k in ("success", "preservation", "gt_iou")},
            "success_x_preservation": _mean(p["success"] * p["preservation"] for p in ps),
        }
        for a, ps in sorted(by_alpha.items())
    ]


def fd_reference(ex: Explorer, n: int, seed: int = 0) -> FrechetReference:
    """Embeddings of ``n`` held-out dataset sketches (the test split's last shapes, apart from the cases' first ones)."""
    test = build_dataset(ex.category, 5000, seed=seed).shapes("test")[-n:]
    sketches = np.stack([render_sketch(s, size=ex.cfg.sketch_size, category=ex.category) for s in test])
    return FrechetReference(np.concatenate([ex.vl.encode_images(sketches[i : i + 64]) for i in range(0, len(sketches), 64)]))


def targets_met(categories: dict) -> dict:
    """The issue's targets per category, and whether ours leads every baseline of its mode."""
    out = {}
    for cat, res in categories.items():
        t = {}
        for mode, bars in TARGETS.items():
            ours = res[mode]["ours"]
            t[mode] = {k: {"target": v, "value": ours[k], "met": bool(ours[k] >= v)} for k, v in bars.items()}
            key = "gt_iou" if mode == "sketch" else "success_x_preservation"
            t[mode]["ahead_of_baselines"] = {
                m: {"ours": ours[key], "baseline": res[mode][m][key], "ahead": bool(ours[key] > res[mode][m][key])}
                for m in METHODS[mode]
                if m != "ours" and m not in ABLATIONS | REFERENCES
            }
        out[cat] = t
    return out


def _run_category(cat: str, cfg: BenchConfig, case_list: list[Case], done=None) -> tuple[str, dict, dict, list[dict]]:
    """One category's cases on ``cfg.threads`` torch threads; ``done`` (a queue) hears of each case."""
    t_cat = time.perf_counter()
    with torch_threads(cfg.threads):
        ex = load_explorer(cat, cfg=cfg.explore_config())
        svm = shape_space_svm(ex, cfg.svm_per_class, cfg.svm_limit, workers=1 if done is not None else 2)
        reference = fd_reference(ex, cfg.fd_reference, cfg.seed)
        rows = []
        for case in case_list:
            rows.append(run_case(ex, svm, case, cfg))
            if done is not None:
                done.put(cat)
        res = summarise_category(rows, reference)
    res["svm_shape_space_info"] = svm.info
    res["attribute_basis"] = ex.attribute_basis  # ours; ours_other_basis is the other one
    res["seconds"] = round(time.perf_counter() - t_cat, 1)
    return cat, res, _example(rows), [_row_json(r) for r in rows]


def _run_parallel(cfg: BenchConfig, plan: dict, bar) -> list[tuple]:
    """Categories spread over ``cfg.workers`` processes (spawned; one torch thread each)."""
    import queue as queue_mod
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import Manager, get_context

    with Manager() as manager, ProcessPoolExecutor(cfg.workers, mp_context=get_context("spawn")) as pool:
        done = manager.Queue()
        futures = [pool.submit(_run_category, cat, cfg, plan[cat], done) for cat in cfg.categories]
        while not all(f.done() for f in futures):
            try:
                bar.set_postfix_str(done.get(timeout=0.5))
                bar.update(1)
            except queue_mod.Empty:
                pass
        return [f.result() for f in futures]


def run_bench(cfg: BenchConfig = BenchConfig(), progress: bool = True, log=print) -> tuple[dict, dict]:
    """The benchmark: (bench.json content, extras for the report: example grids per category)."""
    t_all = time.perf_counter()
    n_add = math.ceil(cfg.cases / 2)
    plan = {c: cases(c, n_add, cfg.cases - n_add, seed=cfg.seed) for c in cfg.categories}
    bar = tqdm(total=sum(len(v) for v in plan.values()), desc="bench cases", unit="case", disable=not progress)
    if cfg.workers > 1 and len(cfg.categories) > 1:
        results = _run_parallel(cfg, plan, bar)
    else:
        results = []
        for cat in cfg.categories:
            bar.set_postfix_str(cat)
            results.append(_run_category(cat, cfg, plan[cat]))
            bar.update(len(plan[cat]))
    bar.n = bar.total
    bar.close()
    categories = {cat: res for cat, res, _, _ in results}
    extras = {cat: ex for cat, _, ex, _ in results}
    rows_out = {cat: rows for cat, _, _, rows in results}
    speed_ms = {}
    if cfg.speed_repeats:
        log(f"speed: {cfg.speed_repeats} shapes of {cfg.speed_category}")
        speed_ms = speed(load_explorer(cfg.speed_category, cfg=cfg.explore_config()), cfg.speed_repeats)
    bench = {
        "version": VERSION,
        "quick": cfg.quick,
        "config": dataclasses.asdict(cfg),
        "categories": categories,
        "targets": targets_met(categories),
        "speed_ms": speed_ms,
        "speed_category": cfg.speed_category,
        "machine": machine(),
        "seconds": round(time.perf_counter() - t_all, 1),
        "cases": rows_out,
    }
    return bench, extras


def _row_json(r: dict) -> dict:
    res = {
        mode: {
            m: {
                w: {"alpha": v[w].alpha, **{k: x for k, x in v[w].scores.items() if k != "embedding"}}
                for w in ("default", "best")
            }
            for m, v in methods.items()
        }
        for mode, methods in r["results"].items()
    }
    return {**{k: v for k, v in r.items() if k not in ("results", "shape")}, "results": res}


def _example(rows: list[dict]) -> dict:
    """The first addition case's shapes (result grids at 64³) for the report's example strips."""
    r = next((r for r in rows if r["add"]), rows[0])
    return {
        "shape": r["shape"],
        "attribute": r["attribute"],
        "add": r["add"],
        "grids": {mode: {m: v["default"].grid for m, v in methods.items()} for mode, methods in r["results"].items()},
    }
