"""Directions Δ in the vision-language space: attributes (with their calibration), texts and
sketch edits.

Units of α. Attribute directions are the SVM's unit normal times that attribute's *class
gap* (the distance between the mean codes of shapes with and without it, along the
normal), so α = 1 moves a code by about what separates the two groups; a negative weight
removes the part. Each attribute and sign has its calibrated basis and gain
(``attribute_calibration``: the basis and α that suited it on validation shapes, the gain that α
over the mode's), so at the default α every attribute moves as suits it. Text directions
E_T(T') - E_T(T) are rescaled to the bundle's median class gap, so α means the same as in
attribute mode. Sketch directions E_I(I') - E_I(I) are used as they are: α = 1 moves c̃ by
exactly the edit, and the shape changes only where the drawing did (``local_sketch_edits``,
core.explore.local).
"""

from __future__ import annotations

import threading
from collections.abc import Mapping

import numpy as np
import torch

from core.errors import ExploreError, VLError
from core.explore.bundle import BundleManifest
from core.explore.config import ExploreConfig
from core.explore.contract import Direction, DirectionSpec, StartResult, check_mode
from core.explore.local import edit_region, region_weights
from core.explore.text_checks import default_source
from core.sketch.views import canonical_view
from core.vl.base import VLBackend, check_sketches, clean_text

Basis = tuple[np.ndarray, np.ndarray]  # unit directions (k, m) and class gaps (k,), one row per attribute


def attribute_bases(directions: Mapping[str, torch.Tensor], pair_directions: bool) -> dict[str, Basis]:
    """The attribute directions of a bundle's direction tensors per basis: "svm" (the SVM normals,
    the paper's) and, where the bundle has them, "pairs" (the mean difference over the training
    set's toggle pairs)."""

    def arr(key: str) -> np.ndarray:
        return directions[key].float().numpy()

    bases = (
        {"svm": (arr("svm_normals"), arr("svm_gaps"))} if "svm_normals" in directions else {"svm": (arr("normals"), arr("gaps"))}
    )
    if pair_directions:
        bases["pairs"] = (arr("normals"), arr("gaps"))
    return bases


class Directions:
    """The directions of one category's bundle."""

    def __init__(
        self,
        category: str,
        vl: VLBackend,
        cfg: ExploreConfig,
        manifest: BundleManifest,
        directions: Mapping[str, torch.Tensor],
        train_codes: np.ndarray,
        volume_resolution: int,
    ):
        self.category = category
        self.vl = vl
        self.cfg = cfg
        self.attributes: tuple[str, ...] = manifest.directions
        self.bases = attribute_bases(directions, manifest.pair_directions)
        # the calibration picks the mode's basis (manifest alphas.attribute.basis)
        self.attribute_basis: str = manifest.attribute_basis or ("pairs" if "pairs" in self.bases else "svm")
        # each attribute's calibrated basis and gain per sign (alphas.attribute.by_attribute): the gain
        # is its own α over the mode's, so the mode's default α moves each attribute by its own
        self._calibrations = {
            key: (c.basis if c.basis is not None else self.attribute_basis, c.gain) for key, c in manifest.calibrations.items()
        }
        # n·c + offset is a code's signed distance to each SVM hyperplane (svm_positions)
        offsets = directions.get("svm_offsets", directions.get("offsets"))
        self._offsets = offsets.float().numpy() if offsets is not None else np.zeros(len(self.attributes), np.float32)
        self.text_scale = float(np.median(self.bases["svm"][1]))
        self._train_codes = train_codes
        self._code_axes: np.ndarray | None = None  # made by the first text direction (code_axes)
        self._volume_resolution = volume_resolution
        self._lock = threading.Lock()

    def direction(self, spec: DirectionSpec, start: StartResult | None = None) -> Direction:
        """The direction ``spec`` asks for: attribute weights, a text pair or a sketch edit of ``start``."""
        mode = check_mode(spec.mode)
        if mode == "attribute":
            return self.attribute_direction(dict(spec.weights))
        if mode == "text":
            return self.text_direction(spec.target, spec.source or None, start)
        if start is None or spec.sketch is None:
            raise ExploreError("a sketch direction needs a started shape and its edited sketch")
        return self.sketch_direction(start, spec.sketch)

    # --- attributes --------------------------------------------------------------------------
    def attribute_direction(self, weights: Mapping[str, float] | str, basis: str | None = None) -> Direction:
        """Σ w_A · g_A · gap_A · n_A; a positive weight adds the part, a negative one removes it.

        By default each attribute steps along its calibrated basis for the weight's sign, stretched
        by its gain g_A (:meth:`attribute_calibration`). ``basis`` forces one for all, uncalibrated
        (g = 1, one class gap per unit): ``"pairs"`` (toggle pairs) or ``"svm"`` (the SVM normals,
        the paper's)."""
        if basis is not None and basis not in self.bases:
            raise ExploreError(
                f"the {self.category} bundle has no {basis!r} attribute directions: it has {', '.join(self.bases)}"
            )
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
            normals, gaps = self.bases[b]
            vec += float(w) * gain * gaps[k] * normals[k]
        if not np.any(vec):
            raise ExploreError("the attribute strengths add up to no change: give a non-zero strength")
        label = " + ".join(
            f"{'+' if w > 0 else '−'}{a}" + (f"×{abs(w):g}" if abs(w) != 1 else "") for a, w in weights.items() if w
        )
        return Direction(vec, "attribute", label, parts=tuple((a, float(np.sign(w))) for a, w in weights.items() if w))

    def attribute_calibration(self, attribute: str, add: bool) -> tuple[str, float]:
        """The basis adding (or removing) ``attribute`` steps along and its gain, how much further
        than the mode's α it goes (its calibrated α over the mode's); (``attribute_basis``, 1)
        where the bundle has none."""
        return self._calibrations.get((attribute, bool(add)), (self.attribute_basis, 1.0))

    def svm_positions(self, c: np.ndarray) -> np.ndarray:
        """Each attribute's SVM reading of VL code(s) ``c``: the signed distance to its hyperplane in
        class gaps, positive for the part; (k,) for one code, (n, k) for n."""
        normals, gaps = self.bases["svm"]
        positions: np.ndarray = (np.asarray(c, np.float32) @ normals.T + self._offsets) / gaps
        return positions

    # --- texts -------------------------------------------------------------------------------
    def text_direction(self, target: str, source: str | None = None, start: StartResult | None = None) -> Direction:
        """E_T(T') − E_T(T) within the sketch codes' top ``text_axes`` principal axes, rescaled to the
        bundle's median class gap; T defaults to the category's neutral phrase ("a chair"): a
        longer one pushes every part it names away too (core.explore.text_checks)."""
        if source is None:
            source = default_source(self.category)
        if not isinstance(target, str) or not isinstance(source, str):
            raise ExploreError("the descriptions must be text")
        t_src, t_dst = clean_text(source), clean_text(target)
        if not t_dst:
            raise ExploreError('type a target description first, e.g. "a chair with armrests"')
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
        vec = (diff / n * self.text_scale).astype(np.float32)
        return Direction(vec, "text", f"“{t_src}” → “{t_dst}”", parts=self.parts_moved(vec))

    def parts_moved(self, vec: np.ndarray) -> tuple[tuple[str, float], ...]:
        """The attributes a direction moves most, with the sign of the move: its SVM readings per unit α
        (in class gaps), those within ``text_parts_share`` of the largest one, if that one reaches
        ``text_parts_min``; else ()."""
        normals, gaps = self.bases["svm"]
        moves = np.asarray(vec, np.float32) @ normals.T / gaps
        top = float(np.abs(moves).max()) if len(moves) else 0.0
        if top < self.cfg.text_parts_min:
            return ()
        return tuple(
            (a, float(np.sign(m)))
            for a, m in zip(self.attributes, moves, strict=True)
            if abs(m) >= self.cfg.text_parts_share * top
        )

    def code_axes(self) -> np.ndarray:
        """The training sketch codes' principal axes (rows), largest variance first. Text
        directions keep to the top ones; an SVD of the 1,024 codes (about 40 ms), so it is made
        on the first text direction rather than with every engine."""
        with self._lock:
            if self._code_axes is None:
                centred = self._train_codes.astype(np.float64) - self._train_codes.mean(0)
                self._code_axes = np.linalg.svd(centred, full_matrices=False)[2].astype(np.float32)
            return self._code_axes

    # --- sketch edits ------------------------------------------------------------------------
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
            weights = region_weights(drawn, canonical_view(self.category), self._volume_resolution)
            region = weights if weights.any() else None  # nothing changed in view: the edit applies everywhere
        return Direction(diff, "sketch", "sketch edit", region=region)
