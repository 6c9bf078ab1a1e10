"""The Explorer: start (sketch, encode, co-optimize), directions, trajectory, candidates, auto α.

Units of α. Attribute directions are the SVM's unit normal times that attribute's *class
gap* (the distance between the mean codes of shapes with and without it, along the
normal), so α = 1 moves a code by about what separates the two groups; a negative weight
removes the part. Each attribute and sign has its calibrated basis and gain
(``attribute_calibration``: the basis and α that suited it on validation shapes, the gain that α
over the mode's), so at the default α every attribute moves as suits it. Text directions
E_T(T') - E_T(T) are rescaled to the bundle's median class gap, so α means the same as in
attribute mode. Sketch directions
E_I(I') - E_I(I) are used as they are: α = 1 moves c̃ by exactly the edit, and the shape changes
only where the drawing did (``local_sketch_edits``, core.explore.local).
"""

from __future__ import annotations

import hashlib
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch
import trimesh

from core.bundle import BundleError, build_module
from core.errors import ExploreCancelled, ExploreError, VLError
from core.explore.bundle import load_explorer_bundle
from core.explore.confidence import Calibration, Confidence, ConfidenceConfig, calibrate
from core.explore.confidence import confidence as confidence_figure
from core.explore.contract import MODES, AutoAlpha, Candidate, Direction, DirectionSpec, StartResult
from core.explore.local import edit_region, region_weights
from core.mapper.model import CLIP2Shape, InputGradient, MapperConfig
from core.shape_space.metrics import iou
from core.shape_space.space import ShapeSpaceModel, load_shape_space
from core.shapes import CATEGORIES, Shape, sdf_grid
from core.shapes.mesh import MeshSDFConfig, mesh_to_sdf_grid
from core.sketch import drawing_distance, render_sketch
from core.sketch.views import canonical_view
from core.threads import torch_threads
from core.vl import load as load_vl
from core.vl.base import VLBackend, check_sketches, clean_text
from core.vl.prompts import attribute_prompt_pair, category_prompt, describe_attributes



@dataclass(frozen=True)
class ExploreConfig:
    sketch_size: int = 256
    co_opt_lr: float = 2e-4  # the paper's
    co_opt_iterations: int = 2000  # the paper's (an upper bound: it stops early once the loss stalls)
    # The loss stalls once it fell by less than co_opt_min_gain (a fraction) over the last
    # co_opt_window steps. It never stops falling altogether, but past that point the fit does
    # not change: on 12 held-out chairs IoU(D_S(F(c̃)), S) is 0.828 at 500 steps and 0.835
    # at 2,000 (tables 0.659 / 0.664), while c̃ keeps drifting from the sketch codes.
    co_opt_window: int = 100
    co_opt_min_gain: float = 0.10
    progress_every: int = 50
    alpha_ranges: tuple = (("attribute", (-1.5, 1.5)), ("text", (0.0, 2.0)), ("sketch", (0.0, 2.0)))
    default_alphas: tuple = (("attribute", 1.0), ("text", 1.0), ("sketch", 1.0))
    category_temperature: float = 0.02
    cache_size: int = 96
    # a mesh is turned about its up axis by the quarter turn E_S rebuilds best (files face
    # any way; the shape space knows shapes facing +z), if that beats no turn by this IoU
    face_front: bool = True
    face_front_margin: float = 0.02
    # automatic α picks the candidate whose rendered sketch is closest to I': "drawing" (the
    # strokes, by drawing_distance) or "vl" (the paper's, cos of E_I). On 20 validation edits
    # per category, IoU with the true edit at the pick: drawing 0.582/0.591/0.626/0.882,
    # vl 0.497/0.530/0.498/0.827 (chair/table/airplane/car); E_I rates sketches that overshoot
    # the edit as close.
    auto_alpha_measure: str = "drawing"
    # a text direction keeps to the span of the training sketch codes' top text_axes principal
    # axes (0: all of it). E_T(T') - E_T(T) also moves along axes sketch codes never vary on,
    # which F never saw. On 20 validation cases per category at α = 1, success 0.70/0.45/0.70/
    # 0.80 -> 0.70/0.60/0.75/0.80, IoU with the true edit 0.435/0.322/0.485/0.764 -> 0.467/0.320/
    # 0.525/0.818 (chair/table/airplane/car; 16, 32 or 64 axes gained less).
    text_axes: int = 8
    # a sketch edit changes the shape where the drawing changed: D_S reads F(c̃ + αΔ)'s features
    # on the voxels seen through the edited region (the changed strokes widened by
    # sketch_region_pad px and what they enclose) and F(c̃)'s elsewhere (core.explore.local). On 50
    # validation edits per category, IoU with the true edit at the automatic α 0.704/0.654/0.756/0.925
    # -> 0.830/0.763/0.844/0.948 (chair/table/airplane/car; tables at 4 px 0.766, 12 px 0.756, with
    # fewer additions shown: 0.72 and 0.76 against 0.84)
    local_sketch_edits: bool = True
    sketch_region_pad: int = 8
    confidence: ConfidenceConfig = field(default_factory=ConfidenceConfig)


class Explorer:
    """One category's engine: the VL backend, mapper F, shape space (E_S, D_S) and directions."""

    def __init__(self, category: str, vl: VLBackend, space: ShapeSpaceModel, mapper: CLIP2Shape,
                 manifest: dict, tensors: dict, cfg: ExploreConfig = ExploreConfig()):
        self.category = category
        self.vl = vl
        self.space = space
        self.mapper = mapper.eval()
        for p in self.mapper.parameters():
            p.requires_grad_(False)
        self.manifest = manifest
        self.cfg = cfg
        d = tensors["directions"]
        self.attributes: tuple[str, ...] = tuple(manifest["directions"])
        # attribute directions, unit vectors and class gaps per basis: "svm" (the SVM normals, the
        # paper's) and, where the bundle has them, "pairs" (the mean difference over the training
        # set's toggle pairs); the calibration picks the basis (manifest alphas.attribute.basis)
        arr = lambda key: d[key].float().numpy()
        self._bases = {"svm": (arr("svm_normals"), arr("svm_gaps"))} if "svm_normals" in d else {"svm": (arr("normals"), arr("gaps"))}
        if manifest.get("attribute_directions") == "toggle_pairs":
            self._bases["pairs"] = (arr("normals"), arr("gaps"))
        self.attribute_basis: str = manifest.get("alphas", {}).get("attribute", {}).get("basis") or ("pairs" if "pairs" in self._bases else "svm")
        # each attribute's calibrated basis and gain per sign (alphas.attribute.by_attribute): the gain
        # is its own α over the mode's, so the mode's default α moves each attribute by its own
        self._attribute_calibrations = {
            (a, sign == "add"): (v.get("basis", self.attribute_basis), float(v["gain"]))
            for a, signs in manifest.get("alphas", {}).get("attribute", {}).get("by_attribute", {}).items()
            for sign, v in signs.items()}
        # n·c + offset is a code's signed distance to each SVM hyperplane (svm_positions)
        offsets = d.get("svm_offsets", d.get("offsets"))
        self._offsets = offsets.float().numpy() if offsets is not None else np.zeros(len(self.attributes), np.float32)
        self.text_scale = float(np.median(self._bases["svm"][1]))
        self._train_codes = tensors["codes"]["train_sample"].float().numpy()
        self._code_axes: np.ndarray | None = None  # made by the first text direction (code_axes)
        self._input_gradient = InputGradient(self.mapper)
        self._lock = threading.RLock()
        self._cache: OrderedDict = OrderedDict()
        self._keep_volumes: OrderedDict = OrderedDict()  # V(F(c̃)) of recent starts, for local edits
        self._last_start: StartResult | None = None
        self._category_codes: np.ndarray | None = None
        self._pair_codes: np.ndarray | None = None
        self._calibration: Calibration | None = None

    # --- facts --------------------------------------------------------------------------
    def alpha_range(self, mode: str) -> tuple[float, float]:
        return dict(self.cfg.alpha_ranges)[self._mode(mode)]

    def default_alpha(self, mode: str) -> float:
        """The bundle's calibrated default (validation split) where it has one, else the config's."""
        calibrated = self.manifest.get("alphas", {}).get(self._mode(mode))
        if calibrated is not None:
            lo, hi = self.alpha_range(mode)
            return float(min(max(calibrated["alpha"], lo), hi))
        return dict(self.cfg.default_alphas)[mode]

    def _mode(self, mode: str) -> str:
        if mode not in MODES:
            raise ExploreError(f"unknown mode {mode!r}: choose one of {', '.join(MODES)}")
        return mode

    def demo_shapes(self, n: int = 24) -> list[Shape]:
        return [Shape.from_json(s) for s in self.manifest.get("demo_shapes", [])[:n]]

    def render_sketch(self, mesh) -> np.ndarray:
        return render_sketch(mesh, size=self.cfg.sketch_size, category=self.category)

    def guess_category(self, sketch: np.ndarray) -> dict[str, float]:
        """Zero-shot category probabilities of a sketch (softmax over "a chair", "a table"...)."""
        if self._category_codes is None:
            self._category_codes = self.vl.encode_texts([category_prompt(c) for c in CATEGORIES])
        sims = self.vl.encode_images(sketch)[0] @ self._category_codes.T
        p = np.exp((sims - sims.max()) / self.cfg.category_temperature)
        p /= p.sum()
        return {c: float(v) for c, v in zip(CATEGORIES, p)}

    def read_attributes(self, clip_code: np.ndarray) -> dict[str, bool]:
        """Zero-shot part presence from a sketch code: closer to "with A" than "without A"."""
        if self._pair_codes is None:  # (A, 2, m): every "with A" / "without A" prompt, encoded once
            prompts = [p for a in self.attributes for p in attribute_prompt_pair(self.category, a)]
            self._pair_codes = self.vl.encode_texts(prompts).reshape(len(self.attributes), 2, -1)
        sims = self._pair_codes @ np.asarray(clip_code, np.float32)
        return {a: bool(s[0] > s[1]) for a, s in zip(self.attributes, sims)}

    # --- the mapper and the decoder -------------------------------------------------------
    def map(self, clip_code: np.ndarray) -> np.ndarray:
        """z = F(c)."""
        c = np.asarray(clip_code, np.float32).reshape(1, -1)
        if not np.all(np.isfinite(c)):
            raise ExploreError("the code to map has NaN or infinite values")
        with torch.inference_mode():
            return self.mapper(torch.from_numpy(c))[0].numpy()

    def decode(self, clip_code: np.ndarray, resolution: str | int = "preview") -> trimesh.Trimesh:
        """D_S(F(c)) as a mesh, cached by (code, resolution)."""
        code = np.asarray(clip_code, np.float32)
        return self._cached((code.tobytes(), str(resolution)), lambda: self.space.extract_mesh(self.map(code), resolution))

    def decode_local(self, clip_code: np.ndarray, base_code: np.ndarray, region: np.ndarray,
                     resolution: str | int = "preview") -> trimesh.Trimesh:
        """D_S of F(c)'s features where ``region`` is 1 and F(``base_code``)'s elsewhere
        (core.explore.local), as a mesh, cached by (code, base, region, resolution)."""
        code = np.asarray(clip_code, np.float32)
        key = (code.tobytes(), str(resolution), np.asarray(base_code, np.float32).tobytes(), _digest(region))
        return self._cached(key, lambda: self.space.extract_mesh(None, resolution, volume=self._local_volume(code, base_code, region)))

    def _local_volume(self, code: np.ndarray, base_code: np.ndarray, region: np.ndarray) -> torch.Tensor:
        base = np.asarray(base_code, np.float32)
        with self._lock:
            keep = self._keep_volumes.get(base.tobytes())
        if keep is None:
            keep = self.space.volume(self.map(base))
            with self._lock:
                self._keep_volumes[base.tobytes()] = keep
                while len(self._keep_volumes) > 4:
                    self._keep_volumes.popitem(last=False)
        return self.space.blend(self.map(code), keep, region)

    def _cached(self, key, make: Callable[[], trimesh.Trimesh]) -> trimesh.Trimesh:
        with self._lock:
            if key in self._cache:
                self._cache.move_to_end(key)
                return self._cache[key]
        mesh = make()
        with self._lock:
            self._cache[key] = mesh
            while len(self._cache) > self.cfg.cache_size:
                self._cache.popitem(last=False)
        return mesh

    # --- start ---------------------------------------------------------------------------
    def _input_grid(self, obj) -> tuple[np.ndarray, trimesh.Trimesh]:
        """The input's SDF grid at the encoder's resolution, and the mesh shown for it."""
        r = self.space.config.input_resolution
        if isinstance(obj, Shape):
            from core.shapes.mesh import shape_mesh

            return sdf_grid(obj, r), shape_mesh(obj, 128)
        if isinstance(obj, trimesh.Trimesh):
            if len(obj.faces) == 0:
                raise ExploreError("the mesh has no faces: there is nothing to explore")
            return mesh_to_sdf_grid(obj, MeshSDFConfig(resolution=r)), obj
        raise ExploreError(f"start() takes a procedural Shape or a trimesh.Trimesh, got {type(obj).__name__}")

    def face_front(self, mesh: trimesh.Trimesh, grid: np.ndarray) -> tuple[trimesh.Trimesh, np.ndarray, int, list[float]]:
        """Turn a mesh about its up axis (y) by the quarter turn that E_S rebuilds best.

        Mesh files face any way, the shape space knows shapes facing +z. The four turns
        of the grid are exact (the grid is symmetric about the centre); each is encoded and
        decoded at the encoder's resolution and compared with itself. No turn is kept unless
        another beats it by ``face_front_margin`` IoU. Returns the turned mesh, its grid,
        the number of quarter turns (counter-clockwise seen from above) and the four IoUs.
        """
        r = self.space.config.input_resolution
        grids = np.stack([np.ascontiguousarray(np.rot90(grid, -k, axes=(0, 2))) for k in range(4)])
        codes = self.space.encode_grids(grids)
        scores = [iou(self.space.decode_grid(z, r), g) for z, g in zip(codes, grids)]
        best = int(np.argmax(scores))
        if best == 0 or scores[best] < scores[0] + self.cfg.face_front_margin:
            return mesh, grid, 0, scores
        turn = np.rint(trimesh.transformations.rotation_matrix(best * np.pi / 2, [0, 1, 0])[:3, :3])
        turned = trimesh.Trimesh(np.asarray(mesh.vertices) @ turn.T, mesh.faces, process=False)
        turned.metadata.update(mesh.metadata)
        turned.metadata["turns"] = best
        return turned, grids[best], best, scores

    def start(self, obj, progress: Callable[[int, int, float], None] | None = None,
              cancel: threading.Event | None = None) -> StartResult:
        """Render I, c = E_I(I), z̄ = E_S(S), then co-optimize c -> c̃ with F frozen.

        A mesh is first turned to face the shape space's front (``face_front``); the result
        carries how well the shape space holds the input and the confidence figure.
        """
        if isinstance(obj, Shape) and obj.category != self.category:
            raise ExploreError(f"this is a {obj.category}, but the loaded model explores {self.category}s: switch category first")
        t0 = time.perf_counter()
        timings = {}
        grid, input_mesh = self._input_grid(obj)
        turns, turn_scores = 0, []
        if isinstance(obj, trimesh.Trimesh) and self.cfg.face_front:
            input_mesh, grid, turns, turn_scores = self.face_front(obj, grid)
        timings["grid_s"] = time.perf_counter() - t0
        shown = input_mesh if isinstance(obj, trimesh.Trimesh) else obj
        sketch = render_sketch(shown, size=self.cfg.sketch_size, category=self.category)
        timings["render_s"] = time.perf_counter() - t0 - timings["grid_s"]
        try:
            c = self.vl.encode_images(sketch)[0]
        except VLError as exc:
            raise ExploreError(f"the input's sketch cannot be encoded ({exc}): is the mesh empty or outside the view?") from None
        z_bar = self.space.encode_grids(grid[None])[0]
        timings["encode_s"] = time.perf_counter() - t0 - timings["grid_s"] - timings["render_s"]
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(z_bar))):
            raise ExploreError("encoding the input gave NaN values: the shape may be degenerate")
        t1 = time.perf_counter()
        c_opt, curve = self.co_optimize(c, z_bar, progress, cancel)
        timings["co_optimize_s"] = time.perf_counter() - t1
        present = dict(obj.attributes) if isinstance(obj, Shape) else self.read_attributes(c)
        recon = self.decode(c_opt, "preview")
        t2 = time.perf_counter()
        fit = self.fit(shown, z_bar, c, c_opt)
        fit["turn_ious"] = [round(float(x), 4) for x in turn_scores]
        conf = self.confidence(fit)
        timings["confidence_s"] = time.perf_counter() - t2
        result = StartResult(
            source=obj, sketch=sketch, clip_code=c, clip_code_opt=c_opt, shape_code=z_bar,
            loss_curve=curve, iterations=len(curve), seconds=time.perf_counter() - t0,
            input_mesh=input_mesh, reconstruction=recon,
            description=describe_attributes(self.category, present), present=present, timings=timings,
            turns=turns, fit=fit, confidence=conf,
        )
        self._last_start = result
        return result

    # --- how well the input is held, and the confidence figure --------------------------------
    def fit(self, obj, z_bar: np.ndarray, c: np.ndarray, c_opt: np.ndarray) -> dict:
        """IoU at 64³ of D_S(F(c̃)) and of D_S(z̄) with the input's SDF grid (``obj``: the Shape,
        or the mesh as turned), and the distances of c and c̃ to the nearest training code."""
        r = self.cfg.confidence.fit_resolution
        grid = sdf_grid(obj, r) if isinstance(obj, Shape) else mesh_to_sdf_grid(obj, MeshSDFConfig(resolution=r))
        return {
            "resolution": int(r),
            "reconstruction_iou": iou(self.space.decode_grid(self.map(c_opt), r), grid),
            "encoder_iou": iou(self.space.decode_grid(z_bar, r), grid),
            "code_distance": self.code_distance(c_opt),
            "sketch_code_distance": self.code_distance(c),
        }

    def confidence_calibration(self) -> Calibration:
        """The bundle's held-out mean IoU (its manifest's metrics; measured on the demo shapes
        if a bundle lacks it) and its training codes' nearest-neighbour distances."""
        with self._lock:
            if self._calibration is not None:
                return self._calibration
        typical = self.manifest.get("metrics", {}).get("iou_co_optimized")
        if typical is None:
            r = self.cfg.confidence.fit_resolution
            shapes = self.demo_shapes(12)
            if not shapes:
                raise ExploreError(f"the {self.category} bundle has neither metrics nor held-out shapes to calibrate the confidence figure on")
            codes = self.space.encode_grids(np.stack([sdf_grid(s, self.space.config.input_resolution) for s in shapes]))
            typical = float(np.mean([iou(self.space.decode_grid(z, r), sdf_grid(s, r)) for z, s in zip(codes, shapes)]))
        cal = calibrate(float(typical), self._train_codes, self.cfg.confidence)
        with self._lock:
            self._calibration = cal
        return cal

    def confidence(self, fit: dict) -> Confidence:
        """The confidence figure (core.explore.confidence) of a start's ``fit``."""
        return confidence_figure(self.category, fit["reconstruction_iou"], fit["encoder_iou"], fit["sketch_code_distance"],
                                 self.confidence_calibration(), self.cfg.confidence)

    def co_optimize(self, c: np.ndarray, z_bar: np.ndarray, progress=None, cancel=None) -> tuple[np.ndarray, list[float]]:
        """c̃ = argmin ||F(c) - z̄||² from c (Adam, F frozen), stopping early once the loss stalls
        (``co_opt_min_gain`` over ``co_opt_window`` steps).

        The gradient comes from :class:`core.mapper.model.InputGradient` and the Adam step is
        written out (``_adam_step``, shared with :func:`co_optimize_batch`): for a single code,
        bookkeeping is most of a step's cost.
        """
        code = torch.tensor(np.asarray(c, np.float32))
        target = torch.from_numpy(np.asarray(z_bar, np.float32))
        with torch_threads(1):
            return self._co_optimize_loop(code, target, progress, cancel)

    def _co_optimize_loop(self, code, target, progress, cancel):
        cfg = self.cfg
        m = torch.zeros_like(code)
        v = torch.zeros_like(code)
        curve: list[float] = []
        best = earlier = float("inf")  # the lowest loss so far; the lowest co_opt_window steps ago
        best_code = code.clone()
        window, keep = cfg.co_opt_window, 1.0 - cfg.co_opt_min_gain
        for it in range(cfg.co_opt_iterations):
            if cancel is not None and cancel.is_set():
                raise ExploreCancelled("loading was cancelled")
            value, grad = self._input_gradient(code, target)
            if not np.isfinite(value):
                raise ExploreError("co-optimization diverged (NaN loss)")
            curve.append(value)
            if value <= best:
                best, best_code = value, code.clone()
            if it >= window:
                earlier = min(earlier, curve[it - window])
                if best > keep * earlier:
                    break  # stalled: it fell by less than co_opt_min_gain in co_opt_window steps
            _adam_step(code, grad, m, v, it + 1, cfg.co_opt_lr)
            if progress is not None and (it + 1) % cfg.progress_every == 0:
                progress(it + 1, cfg.co_opt_iterations, value)
        if progress is not None:
            progress(len(curve), len(curve), curve[-1])
        return best_code.numpy(), curve

    # --- directions ----------------------------------------------------------------------
    def direction(self, spec: DirectionSpec, start: StartResult | None = None) -> Direction:
        """The direction ``spec`` asks for: attribute weights, a text pair or a sketch edit of ``start``."""
        if spec.mode == "attribute":
            return self.attribute_direction(dict(spec.weights))
        if spec.mode == "text":
            return self.text_direction(spec.target, spec.source or None, start)
        if spec.mode == "sketch":
            start = start or self._last_start
            if start is None or spec.sketch is None:
                raise ExploreError("a sketch direction needs a started shape and its edited sketch")
            return self.sketch_direction(start, spec.sketch)
        raise ExploreError(f"unknown mode {spec.mode!r}: choose one of {', '.join(MODES)}")

    def attribute_direction(self, weights: dict[str, float] | str, basis: str | None = None) -> Direction:
        """Σ w_A · g_A · gap_A · n_A; a positive weight adds the part, a negative one removes it.

        By default each attribute steps along its calibrated basis for the weight's sign, stretched
        by its gain g_A (:meth:`attribute_calibration`). ``basis`` forces one for all, uncalibrated
        (g = 1, one class gap per unit): ``"pairs"`` (toggle pairs) or ``"svm"`` (the SVM normals,
        the paper's)."""
        if basis is not None and basis not in self._bases:
            raise ExploreError(f"the {self.category} bundle has no {basis!r} attribute directions: it has {', '.join(self._bases)}")
        if isinstance(weights, str):
            weights = {weights: 1.0}
        if not weights:
            raise ExploreError("tick at least one attribute")
        vec = np.zeros(self.vl.dim, np.float32)
        for a, w in weights.items():
            if a not in self.attributes:
                raise ExploreError(f"{self.category}s have no attribute {a!r}: choose one of {', '.join(self.attributes)}")
            if not np.isfinite(w):
                raise ExploreError(f"the strength of {a} is not a number")
            k = self.attributes.index(a)
            b, gain = self.attribute_calibration(a, w > 0) if basis is None else (basis, 1.0)
            normals, gaps = self._bases[b]
            vec += float(w) * gain * gaps[k] * normals[k]
        if not np.any(vec):
            raise ExploreError("the attribute strengths add up to no change: give a non-zero strength")
        label = " + ".join(f"{'+' if w > 0 else '−'}{a}" + (f"×{abs(w):g}" if abs(w) != 1 else "") for a, w in weights.items() if w)
        return Direction(vec, "attribute", label)

    def attribute_calibration(self, attribute: str, add: bool) -> tuple[str, float]:
        """The basis adding (or removing) ``attribute`` steps along and its gain, how much further
        than the mode's α it goes (its calibrated α over the mode's); (``attribute_basis``, 1)
        where the bundle has none."""
        return self._attribute_calibrations.get((attribute, bool(add)), (self.attribute_basis, 1.0))

    @property
    def attribute_bases(self) -> tuple[str, ...]:
        """The attribute direction bases this bundle holds ("svm", and "pairs" where built)."""
        return tuple(self._bases)

    def svm_positions(self, c: np.ndarray) -> np.ndarray:
        """Each attribute's SVM reading of VL code(s) ``c``: the signed distance to its hyperplane in
        class gaps, positive for the part; (k,) for one code, (n, k) for n."""
        normals, gaps = self._bases["svm"]
        return (np.asarray(c, np.float32) @ normals.T + self._offsets) / gaps

    def text_direction(self, target: str, source: str | None = None, start: StartResult | None = None) -> Direction:
        """E_T(T') − E_T(T) within the sketch codes' top ``text_axes`` principal axes, rescaled to the
        bundle's median class gap; T defaults to the start's description."""
        if source is None:
            start = start or self._last_start
            source = start.description if start is not None else category_prompt(self.category)
        if not isinstance(target, str) or not isinstance(source, str):
            raise ExploreError("the descriptions must be text")
        t_src, t_dst = clean_text(source), clean_text(target)
        if not t_dst:
            raise ExploreError("type a target description first, e.g. \"a chair with armrests\"")
        if t_src.lower() == t_dst.lower():
            raise ExploreError("the target description is the same as the input description: change one of them")
        try:
            codes = self.vl.encode_texts([t_src, t_dst])
        except VLError as exc:
            raise ExploreError(str(exc)) from None
        diff = codes[1] - codes[0]
        if float(np.linalg.norm(diff)) < 1e-6:
            raise ExploreError("the two descriptions mean the same to the model: make the target say what should change")
        if self.cfg.text_axes > 0:
            axes = self.code_axes()[: self.cfg.text_axes]
            diff = axes.T @ (axes @ diff)
        n = float(np.linalg.norm(diff))
        if n < 1e-6:
            raise ExploreError("the two descriptions differ in nothing a sketch of the shape shows: say which part should change")
        return Direction((diff / n * self.text_scale).astype(np.float32), "text", f"“{t_src}” → “{t_dst}”")

    def code_axes(self) -> np.ndarray:
        """The training sketch codes' principal axes (rows), largest variance first. Text
        directions keep to the top ones; an SVD of the 1,024 codes (about 40 ms), so it is made
        on the first text direction rather than with every engine."""
        with self._lock:
            if self._code_axes is None:
                centred = self._train_codes.astype(np.float64) - self._train_codes.mean(0)
                self._code_axes = np.linalg.svd(centred, full_matrices=False)[2].astype(np.float32)
            return self._code_axes

    def sketch_direction(self, start: StartResult, edited_sketch: np.ndarray) -> Direction:
        """E_I(I') − E_I(I) for the rendered sketch I and the user's edit I'."""
        try:
            checked = check_sketches(edited_sketch)
            if len(checked) != 1:
                raise VLError("give one edited sketch, not a stack of them")
            c_edit = self.vl.encode_images(edited_sketch)[0]
        except VLError as exc:
            raise ExploreError(f"the edited sketch cannot be used: {exc}") from None
        diff = (c_edit - start.clip_code).astype(np.float32)
        if float(np.linalg.norm(diff)) < 1e-6:
            raise ExploreError("the edited sketch is the same as the rendered one: draw a change first")
        region = None
        if self.cfg.local_sketch_edits:
            drawn = edit_region(check_sketches(start.sketch)[0], checked[0], self.cfg.sketch_region_pad)
            weights = region_weights(drawn, canonical_view(self.category), self.space.config.volume_resolution)
            region = weights if weights.any() else None  # nothing changed in view: the edit applies everywhere
        return Direction(diff, "sketch", "sketch edit", region=region)

    # --- trajectory ------------------------------------------------------------------------
    def code_at(self, start: StartResult, direction: Direction, alpha: float) -> np.ndarray:
        if not np.isfinite(alpha):
            raise ExploreError("α is not a number")
        return (start.clip_code_opt + float(alpha) * direction.vector).astype(np.float32)

    def mesh_at(self, start: StartResult, direction: Direction, alpha: float, resolution: str | int = "preview") -> trimesh.Trimesh:
        return self._mesh_of(start, direction, self.code_at(start, direction, alpha), resolution)

    def _mesh_of(self, start: StartResult, direction: Direction, code: np.ndarray, resolution: str | int) -> trimesh.Trimesh:
        if direction.region is None:
            return self.decode(code, resolution)
        return self.decode_local(code, start.clip_code_opt, direction.region, resolution)

    def grid_at(self, start: StartResult, direction: Direction, alpha: float, resolution: str | int = "preview") -> np.ndarray:
        """The SDF grid of the shape at α (what ``mesh_at`` meshes), uncached: for judging results."""
        code = self.code_at(start, direction, alpha)
        if direction.region is None:
            return self.space.decode_grid(self.map(code), resolution)
        return self.space.decode_grid(None, resolution, volume=self._local_volume(code, start.clip_code_opt, direction.region))

    def candidate_alphas(self, mode: str, n: int) -> np.ndarray:
        hi = self.alpha_range(mode)[1]
        return np.linspace(hi / n, hi, n)

    def candidates(self, start: StartResult, direction: Direction, n: int = 8, resolution: str | int = "preview") -> list[Candidate]:
        """``n`` shapes at uniformly spaced α in (0, α_max] of the direction's mode."""
        if n < 1:
            raise ExploreError("ask for at least one candidate")
        out = []
        for a in self.candidate_alphas(direction.mode, int(n)):
            code = self.code_at(start, direction, a)
            out.append(Candidate(float(a), self._mesh_of(start, direction, code, resolution), code))
        return out

    def auto_alpha(self, start: StartResult, direction: Direction, edited_sketch: np.ndarray, n: int = 16,
                   measure: str | None = None) -> AutoAlpha:
        """The paper's automatic α: render each of ``n`` candidates' sketches and pick the one
        closest to I'. Both measures are computed; ``measure`` (default: the config's
        ``auto_alpha_measure``) says which picks: "drawing" (the strokes) or "vl" (E_I, the paper's)."""
        measure = measure or self.cfg.auto_alpha_measure
        if measure not in ("drawing", "vl"):
            raise ExploreError(f"unknown measure {measure!r} for automatic α: choose drawing or vl")
        try:
            target = self.vl.encode_images(edited_sketch)[0]
        except VLError as exc:
            raise ExploreError(f"the edited sketch cannot be used: {exc}") from None
        edited = np.asarray(edited_sketch)
        cands = self.candidates(start, direction, n, "preview")
        sketches = []
        for cand in cands:
            if len(cand.mesh.faces) == 0:
                sketches.append(None)
                continue
            sketches.append(self.render_sketch(cand.mesh))
        valid = [i for i, s in enumerate(sketches) if s is not None and (s < 128).sum() >= 4]
        sims = [-1.0] * len(cands)
        dists = [float("inf")] * len(cands)
        if valid:
            codes = self.vl.encode_images(np.stack([sketches[i] for i in valid]))
            for i, s in zip(valid, codes @ target):
                sims[i] = float(s)
                if sketches[i].shape == edited.shape[:2]:
                    dists[i] = drawing_distance(sketches[i], edited)
        if measure == "drawing" and np.isfinite(min(dists)):
            best = int(np.argmin(dists))
        else:
            best, measure = int(np.argmax(sims)), "vl"
        return AutoAlpha(cands[best].alpha, best, cands, sims, dists, measure)

    # --- confidence --------------------------------------------------------------------------
    def code_distance(self, clip_code: np.ndarray) -> float:
        """Distance of a code to its nearest training code (the bundle's sample)."""
        d = np.linalg.norm(self._train_codes - np.asarray(clip_code, np.float32)[None], axis=1)
        return float(d.min())


def load_explorer(category: str, vl: str | VLBackend = "embedded", folder=None, cfg: ExploreConfig = ExploreConfig()) -> Explorer:
    """The Explorer of ``category`` from its verified bundle (``ExploreError``/``BundleError`` if unusable)."""
    if category not in CATEGORIES:
        raise ExploreError(f"unknown category {category!r}: choose one of {', '.join(CATEGORIES)}")
    backend = load_vl(vl) if isinstance(vl, str) else vl
    manifest, tensors = load_explorer_bundle(category, backend, folder)
    try:
        mapper_cfg = MapperConfig(**manifest["mapper"]["config"])
    except (KeyError, TypeError) as exc:
        raise BundleError(f"the manifest of the {category} bundle has a damaged mapper configuration ({exc})") from None
    mapper = build_module(lambda: CLIP2Shape(mapper_cfg), {k: v.float() for k, v in tensors["mapper"].items()}, f"the {category} bundle")
    return Explorer(category, backend, load_shape_space(category), mapper, manifest, tensors, cfg)


def _adam_step(code: torch.Tensor, grad: torch.Tensor, m: torch.Tensor, v: torch.Tensor, step: int, lr: float,
               rows: torch.Tensor | None = None) -> None:
    """One Adam update of ``code`` in place (torch.optim.Adam's defaults: β = (0.9, 0.999), ε = 1e-8),
    ``step`` counted from 1; ``rows`` (B,) bool moves only those rows of a batch (the moments still
    advance for all)."""
    beta1, beta2, eps = 0.9, 0.999, 1e-8
    m.mul_(beta1).add_(grad, alpha=1 - beta1)
    v.mul_(beta2).addcmul_(grad, grad, value=1 - beta2)
    denom = (v / (1 - beta2**step)).sqrt_().add_(eps)
    code.addcdiv_(m if rows is None else m * rows[:, None], denom, value=-lr / (1 - beta1**step))


@torch.inference_mode()
def co_optimize_batch(mapper: CLIP2Shape, codes: np.ndarray, targets: np.ndarray, cfg: ExploreConfig = ExploreConfig(),
                      progress: bool = False, desc: str = "co-optimization") -> tuple[np.ndarray, np.ndarray]:
    """:meth:`Explorer.co_optimize` for many codes at once: (c̃ (B, m), iterations (B,)).

    Each row runs its own Adam and its own stall test, exactly as a single start would (Adam is
    per coordinate and the rows' losses do not interact), so row i is what ``co_optimize(codes[i],
    targets[i])`` returns up to floating-point rounding; a stopped row stays as it is while the
    others go on. The build uses it for the co-optimized codes of the training shapes.
    """
    from tqdm import tqdm

    grad_of = InputGradient(mapper)
    code = torch.tensor(np.asarray(codes, np.float32))
    target = torch.from_numpy(np.asarray(targets, np.float32))
    n = len(code)
    m, v = torch.zeros_like(code), torch.zeros_like(code)
    window, keep = cfg.co_opt_window, 1.0 - cfg.co_opt_min_gain
    history = torch.full((cfg.co_opt_iterations, n), float("inf"))
    best, earlier = torch.full((n,), float("inf")), torch.full((n,), float("inf"))
    best_code, active = code.clone(), torch.ones(n, dtype=torch.bool)
    iterations = torch.zeros(n, dtype=torch.long)
    bar = tqdm(total=cfg.co_opt_iterations, desc=desc, unit="step", disable=not progress)
    for it in range(cfg.co_opt_iterations):
        value, grad = grad_of.batch(code, target)
        if not bool(torch.isfinite(value[active]).all()):
            raise ExploreError("co-optimization diverged (NaN loss)")
        history[it] = value
        iterations += active
        better = active & (value <= best)
        best = torch.where(better, value, best)
        best_code[better] = code[better]
        if it >= window:
            earlier = torch.minimum(earlier, history[it - window])
            active &= best <= keep * earlier
        bar.update(1)
        if not bool(active.any()):
            break
        _adam_step(code, grad, m, v, it + 1, cfg.co_opt_lr, rows=active)
    bar.close()
    return best_code.numpy(), iterations.numpy()


def _digest(array: np.ndarray) -> bytes:
    return hashlib.blake2b(np.ascontiguousarray(array).tobytes(), digest_size=16).digest()
