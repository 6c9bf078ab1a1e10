"""The Explorer: one category's engine, the facade over its parts.

- :mod:`core.explore.start`: the input's grid and front, I, c, z̄, the co-optimization c -> c̃,
  the fit and the confidence figure (:class:`~core.explore.start.Starter`);
- :mod:`core.explore.directions`: attribute (calibrated), text and sketch directions;
- :mod:`core.explore.trajectory`: α, F and D_S along c̃ + αΔ with the decode cache, candidates
  and the automatic α;
- :mod:`core.explore.bundle`: the verified bundle and its parsed manifest;
- :mod:`core.explore.config`: :class:`ExploreConfig`.

The units of α are in :mod:`core.explore.directions`.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import trimesh

from core.bundle import BundleError, build_module
from core.errors import ExploreError
from core.explore.bundle import BundleManifest, Tensors, load_explorer_bundle
from core.explore.confidence import Calibration, Confidence
from core.explore.config import DEFAULT_CONFIG, ExploreConfig
from core.explore.contract import (
    MODES,
    AutoAlpha,
    Candidate,
    Direction,
    DirectionSpec,
    Progress,
    Resolution,
    StartResult,
)
from core.explore.demo_starts import STEM as demo_starts_file
from core.explore.demo_starts import DemoStarts
from core.explore.directions import Basis, Directions
from core.explore.start import Starter, co_optimize_batch
from core.explore.trajectory import CacheKey, Trajectory
from core.mapper.model import CLIP2Shape
from core.shape_space.space import ShapeSpaceModel, load_shape_space
from core.shapes import CATEGORIES, Shape
from core.vl import load as load_vl
from core.vl.base import VLBackend

# what callers imported from here before the engine was split, kept importable
__all__ = [
    "MODES",
    "AutoAlpha",
    "Candidate",
    "Direction",
    "DirectionSpec",
    "ExploreConfig",
    "Explorer",
    "StartResult",
    "co_optimize_batch",
    "load_explorer",
]


class Explorer:
    """One category's engine: the VL backend, mapper F, shape space (E_S, D_S) and directions."""

    def __init__(
        self,
        category: str,
        vl: VLBackend,
        space: ShapeSpaceModel,
        mapper: CLIP2Shape,
        manifest: BundleManifest | Mapping[str, Any],
        tensors: Tensors,
        cfg: ExploreConfig = DEFAULT_CONFIG,
    ):
        self.category = category
        self.vl = vl
        self.space = space
        self.mapper = mapper.eval()
        for p in self.mapper.parameters():
            p.requires_grad_(False)
        self.bundle_manifest = manifest if isinstance(manifest, BundleManifest) else BundleManifest.from_json(manifest)
        self.manifest: dict[str, Any] = self.bundle_manifest.raw  # the JSON, as written
        self.cfg = cfg
        self._train_codes: np.ndarray = tensors["codes"]["train_sample"].float().numpy()
        self._trajectory = Trajectory(category, vl, space, self.mapper, cfg, self.bundle_manifest.mode_alphas)
        self._directions = Directions(
            category, vl, cfg, self.bundle_manifest, tensors["directions"], self._train_codes, space.config.volume_resolution
        )
        demo_starts = DemoStarts.from_bundle(
            self.bundle_manifest.demo_shapes, tensors.get(demo_starts_file), self.bundle_manifest.raw.get(demo_starts_file)
        )
        self._starter = Starter(
            category, vl, space, self.mapper, cfg, self.bundle_manifest, self._train_codes, self._trajectory, demo_starts
        )
        self.attributes: tuple[str, ...] = self._directions.attributes
        self.attribute_basis: str = self._directions.attribute_basis
        self.text_scale: float = self._directions.text_scale

    @property
    def _bases(self) -> dict[str, Basis]:
        """The attribute directions per basis (a script may add bases of its own)."""
        return self._directions.bases

    @property
    def _cache(self) -> OrderedDict[CacheKey, trimesh.Trimesh]:
        """The decoded meshes, most recently used last."""
        return self._trajectory.cache

    # --- facts --------------------------------------------------------------------------
    def alpha_range(self, mode: str) -> tuple[float, float]:
        return self._trajectory.alpha_range(mode)

    def default_alpha(self, mode: str) -> float:
        """The bundle's calibrated default (validation split) where it has one, else the config's."""
        return self._trajectory.default_alpha(mode)

    def demo_shapes(self, n: int = 24) -> list[Shape]:
        return self._starter.demo_shapes(n)

    def render_sketch(self, mesh: trimesh.Trimesh | Shape | np.ndarray) -> np.ndarray:
        return self._trajectory.render_sketch(mesh)

    def guess_category(self, sketch: np.ndarray) -> dict[str, float]:
        """Zero-shot category probabilities of a sketch (softmax over "a chair", "a table"...)."""
        return self._starter.guess_category(sketch)

    def guess_mesh_category(self, mesh: trimesh.Trimesh) -> dict[str, float]:
        """Category probabilities of a mesh file (as loaded, y up): the zero-shot read of its
        sketch among the categories its layout allows (core.shapes.layout)."""
        from core.shapes.layout import RESOLUTION, allowed_categories, layout
        from core.shapes.mesh_sdf import MeshSDFConfig, mesh_to_sdf_grid

        shape = layout(mesh_to_sdf_grid(mesh, MeshSDFConfig(resolution=RESOLUTION)))
        allowed = None if shape is None else allowed_categories(shape)
        return self._starter.guess_category(self.render_sketch(mesh), allowed)

    def read_attributes(self, clip_code: np.ndarray) -> dict[str, bool]:
        """Zero-shot part presence from a sketch code: closer to "with A" than "without A"."""
        return self._starter.read_attributes(clip_code)

    # --- the mapper and the decoder -------------------------------------------------------
    def map(self, clip_code: np.ndarray) -> np.ndarray:
        """z = F(c)."""
        return self._trajectory.map(clip_code)

    def decode(self, clip_code: np.ndarray, resolution: Resolution = "preview") -> trimesh.Trimesh:
        """D_S(F(c)) as a mesh, cached by (code, resolution)."""
        return self._trajectory.decode(clip_code, resolution)

    def decode_local(
        self, clip_code: np.ndarray, base_code: np.ndarray, region: np.ndarray, resolution: Resolution = "preview"
    ) -> trimesh.Trimesh:
        """D_S of F(c)'s features where ``region`` is 1 and F(``base_code``)'s elsewhere, cached."""
        return self._trajectory.decode_local(clip_code, base_code, region, resolution)

    # --- start ---------------------------------------------------------------------------
    def face_front(self, mesh: trimesh.Trimesh, grid: np.ndarray) -> tuple[trimesh.Trimesh, np.ndarray, int, list[float]]:
        """Turn a mesh about its up axis by the quarter turn that E_S rebuilds best (:meth:`Starter.face_front`)."""
        return self._starter.face_front(mesh, grid)

    def start(
        self,
        obj: Shape | trimesh.Trimesh,
        progress: Progress | None = None,
        cancel: threading.Event | None = None,
        fit_later: bool = False,
    ) -> StartResult:
        """Render I, c = E_I(I), z̄ = E_S(S), co-optimize c -> c̃ with F frozen and fit the input
        (:meth:`Starter.start`; with ``fit_later``, the fit on first need or :meth:`finish_start`)."""
        return self._starter.start(obj, progress, cancel, fit_later)

    def start_many(self, objs: Sequence[Shape | trimesh.Trimesh]) -> list[StartResult]:
        """:meth:`start` of each of ``objs``, their co-optimizations run as one batch (:meth:`Starter.start_many`)."""
        return self._starter.start_many(objs)

    def finish_start(self, start: StartResult) -> StartResult:
        """A start left to fit later, fitted, with its fit figures and confidence (:meth:`Starter.finish`)."""
        return self._starter.finish(start)

    def co_optimize(
        self, c: np.ndarray, z_bar: np.ndarray, progress: Progress | None = None, cancel: threading.Event | None = None
    ) -> tuple[np.ndarray, list[float]]:
        """c̃ = argmin ||F(c) - z̄||² from c (Adam, F frozen), stopping early once the loss stalls."""
        return self._starter.co_optimize(c, z_bar, progress, cancel)

    def fit(self, obj: Shape | trimesh.Trimesh, z_bar: np.ndarray, c: np.ndarray, c_opt: np.ndarray) -> dict[str, Any]:
        """IoU of D_S(F(c̃)) and of D_S(z̄) with the input, and c's and c̃'s nearest training code distances."""
        return self._starter.fit(obj, z_bar, c, c_opt)

    def confidence_calibration(self) -> Calibration:
        """The bundle's held-out mean IoU and its training codes' nearest-neighbour distances, cached."""
        return self._starter.confidence_calibration()

    def confidence(self, fit: Mapping[str, Any]) -> Confidence:
        """The confidence figure (core.explore.confidence) of a start's ``fit``."""
        return self._starter.confidence(fit)

    def code_distance(self, clip_code: np.ndarray) -> float:
        """Distance of a code to its nearest training code (the bundle's sample)."""
        return self._starter.code_distance(clip_code)

    # --- directions ----------------------------------------------------------------------
    def direction(self, spec: DirectionSpec, start: StartResult | None = None) -> Direction:
        """The direction ``spec`` asks for: attribute weights, a text pair or a sketch edit of ``start``
        (default: the last start)."""
        return self._directions.direction(spec, start or self._starter.last)

    def attribute_direction(self, weights: Mapping[str, float] | str, basis: str | None = None) -> Direction:
        """Σ w_A · g_A · gap_A · n_A (:meth:`Directions.attribute_direction`)."""
        return self._directions.attribute_direction(weights, basis)

    def attribute_calibration(self, attribute: str, add: bool) -> tuple[str, float]:
        """The basis adding (or removing) ``attribute`` steps along and its gain."""
        return self._directions.attribute_calibration(attribute, add)

    @property
    def attribute_bases(self) -> tuple[str, ...]:
        """The attribute direction bases this bundle holds ("svm", and "pairs" where built)."""
        return tuple(self._directions.bases)

    def svm_positions(self, c: np.ndarray) -> np.ndarray:
        """Each attribute's SVM reading of VL code(s) ``c``, in class gaps."""
        return self._directions.svm_positions(c)

    def text_direction(self, target: str, source: str | None = None, start: StartResult | None = None) -> Direction:
        """E_T(T') − E_T(T), rescaled; T defaults to the start's (or the last start's) description."""
        return self._directions.text_direction(target, source, start or self._starter.last)

    def code_axes(self) -> np.ndarray:
        """The training sketch codes' principal axes (rows), largest variance first."""
        return self._directions.code_axes()

    def sketch_direction(self, start: StartResult, edited_sketch: np.ndarray) -> Direction:
        """E_I(I') − E_I(I) for the rendered sketch I and the user's edit I'."""
        return self._directions.sketch_direction(start, edited_sketch)

    # --- trajectory ------------------------------------------------------------------------
    def code_at(self, start: StartResult, direction: Direction, alpha: float) -> np.ndarray:
        return self._trajectory.code_at(start, direction, alpha)

    def mesh_at(
        self, start: StartResult, direction: Direction, alpha: float, resolution: Resolution = "preview"
    ) -> trimesh.Trimesh:
        return self._trajectory.mesh_at(start, direction, alpha, resolution)

    def grid_at(self, start: StartResult, direction: Direction, alpha: float, resolution: Resolution = "preview") -> np.ndarray:
        """The SDF grid of the shape at α (what ``mesh_at`` meshes), uncached: for judging results."""
        return self._trajectory.grid_at(start, direction, alpha, resolution)

    def result_at(
        self, start: StartResult, direction: Direction, alpha: float, resolution: Resolution = "preview"
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """The composed result at α (:mod:`core.explore.compose`): its SDF grid and what was done (the
        weights w, the changed share, loose pieces dropped); uncached. ``ExploreError`` if ``start`` has
        no input field or the whole-shape setting is on (use :meth:`grid_at`)."""
        if not self._trajectory.composes(start):
            raise ExploreError("results of this start are decoded whole (no input field, or the whole-shape setting)")
        code = self._trajectory.code_at(start, direction, alpha)
        return self._trajectory.composed_grid(start.input_field, direction, code, resolution)

    @property
    def whole_shape(self) -> bool:
        """Results decoded whole, D_S(F(c̃ + αΔ)) (the paper's), instead of the input edited."""
        return self._trajectory.whole_shape

    @whole_shape.setter
    def whole_shape(self, value: bool) -> None:
        self._trajectory.whole_shape = bool(value)

    def set_whole_shape(self, on: bool) -> None:
        """Set :attr:`whole_shape` (a call, for callers that reach the engine through a proxy)."""
        self.whole_shape = on

    def candidate_alphas(self, mode: str, n: int) -> np.ndarray:
        return self._trajectory.candidate_alphas(mode, n)

    def candidates(
        self, start: StartResult, direction: Direction, n: int = 8, resolution: Resolution = "preview"
    ) -> list[Candidate]:
        """``n`` shapes at uniformly spaced α in (0, α_max] of the direction's mode."""
        return self._trajectory.candidates(start, direction, n, resolution)

    def auto_alpha(
        self, start: StartResult, direction: Direction, edited_sketch: np.ndarray, n: int = 16, measure: str | None = None
    ) -> AutoAlpha:
        """The automatic α: the candidate whose sketch is closest to I' ("drawing", or the paper's "vl")."""
        return self._trajectory.auto_alpha(start, direction, edited_sketch, n, measure)


def load_explorer(
    category: str, vl: str | VLBackend = "embedded", folder: Path | None = None, cfg: ExploreConfig = DEFAULT_CONFIG
) -> Explorer:
    """The Explorer of ``category`` from its verified bundle (``ExploreError``/``BundleError`` if unusable)."""
    if category not in CATEGORIES:
        raise ExploreError(f"unknown category {category!r}: choose one of {', '.join(CATEGORIES)}")
    backend = load_vl(vl) if isinstance(vl, str) else vl
    manifest, tensors = load_explorer_bundle(category, backend, folder)
    mapper_cfg = manifest.mapper
    if mapper_cfg is None:
        raise BundleError(f"the manifest of the {category} bundle has a damaged mapper configuration ('mapper')")
    mapper = build_module(
        lambda: CLIP2Shape(mapper_cfg), {k: v.float() for k, v in tensors["mapper"].items()}, f"the {category} bundle"
    )
    return Explorer(category, backend, load_shape_space(category), mapper, manifest, tensors, cfg)


if TYPE_CHECKING:
    from core.explore.contract import ExplorerProtocol

    def _satisfies_the_contract(ex: Explorer) -> ExplorerProtocol:  # checked by mypy: Explorer is an ExplorerProtocol
        return ex
