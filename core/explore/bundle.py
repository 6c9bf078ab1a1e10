"""Model bundles of the engine: ``resources/bundles/<category>/`` (manifest.json + safetensors).

A bundle holds what couples the two spaces for one category: the mapper F, the attribute
directions (SVM normals in the vision-language space) with their scales, and a sample of
training codes (for the confidence figure). It names the vision-language backend it was
built on (name and content hash) and the shape space (SHA-256 of its files); loading
refuses a bundle whose backend or shape space differ, and says what to do. Bundles built
on OpenAI CLIP live in the user's data folder, never beside the embedded ones.

The manifest is checked and parsed once, on loading, into a :class:`BundleManifest`: the
engine reads its fields, never the JSON.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from core.bundle import BundleError, load_bundle, read_manifest
from core.explore.demos import KIND
from core.mapper.model import MapperConfig
from core.resources import BUNDLES_DIR
from core.shape_space.space import SHAPE_SPACE_DIR
from core.shapes import attributes, generate
from core.vl.base import VLBackend

VERSION = "1.0.0"
BASES = ("svm", "pairs")  # the attribute direction bases a bundle may hold

Tensors = dict[str, dict[str, torch.Tensor]]  # {file stem: {tensor name: tensor}}


@dataclass(frozen=True)
class AttributeCalibration:
    """How adding (or removing) one attribute steps: its basis (None: the mode's) and its gain,
    its calibrated α over the mode's (``alphas.attribute.by_attribute``)."""

    basis: str | None
    gain: float


@dataclass(frozen=True)
class BundleManifest:
    """What the engine reads from a bundle's manifest.json, parsed once."""

    category: str
    directions: tuple[str, ...]  # the attributes, in the order of the direction tensors' rows
    pair_directions: bool  # the direction tensors hold toggle-pair directions beside the SVM's
    attribute_basis: str | None  # the calibration's basis of attribute mode (alphas.attribute.basis)
    calibrations: Mapping[tuple[str, bool], AttributeCalibration]  # (attribute, adds it) -> its step
    mode_alphas: Mapping[str, float]  # each calibrated mode's default α
    mapper: MapperConfig | None  # F's configuration (None: the manifest has none)
    demo_shapes: tuple[Mapping[str, Any], ...]  # shape records (core.shapes.Shape.to_json)
    metrics: Mapping[str, Any]  # the build's measurements, as written
    iou_co_optimized: float | None  # their held-out mean IoU of D_S(F(c̃)) (None: not measured)
    shape_space_files: Mapping[str, str]  # {file: SHA-256} of the shape space it was built on
    raw: dict[str, Any] = field(compare=False, repr=False)  # the JSON as read

    @classmethod
    def from_json(cls, manifest: Mapping[str, Any], where: str = "the bundle") -> BundleManifest:
        """Parse a manifest (``where`` names it in errors). A :class:`BundleError` says which
        calibration or configuration is unusable; other faults raise KeyError, TypeError,
        ValueError or AttributeError (:func:`load_explorer_bundle` reports them)."""
        category = str(manifest.get("category", ""))
        names = tuple(manifest["directions"])
        pairs = manifest.get("attribute_directions") == "toggle_pairs"
        alphas = manifest.get("alphas", {})
        attribute = alphas.get("attribute", {})
        basis = attribute.get("basis")
        if (basis is not None and basis not in BASES) or (basis == "pairs" and not pairs):
            raise BundleError(f"{where} was calibrated on {basis!r} attribute directions it does not hold; rebuild it")
        mode_alphas: dict[str, float] = {}
        for mode, calibrated in alphas.items():
            alpha = calibrated["alpha"]
            mode_alphas[mode] = float(alpha)
            if isinstance(alpha, str) or not math.isfinite(mode_alphas[mode]):
                raise BundleError(f"{where} has a calibrated α for {mode} that is not a number; rebuild it")
        calibrations: dict[tuple[str, bool], AttributeCalibration] = {}
        for a, signs in attribute.get("by_attribute", {}).items():
            calibrations.update(_calibrations(a, signs, names, pairs, where, category))
        mapper = None
        if "mapper" in manifest:
            try:
                mapper = MapperConfig(**manifest["mapper"]["config"])
            except (KeyError, TypeError) as exc:
                raise BundleError(f"the manifest of the {category} bundle has a damaged mapper configuration ({exc})") from None
        metrics = manifest.get("metrics", {})
        if not isinstance(metrics, Mapping):
            raise TypeError("metrics is not an object")
        typical = metrics.get("iou_co_optimized")
        demo_shapes = manifest.get("demo_shapes", [])
        if not isinstance(demo_shapes, list):
            raise TypeError("demo_shapes is not a list")
        return cls(
            category=category,
            directions=names,
            pair_directions=pairs,
            attribute_basis=basis,
            calibrations=calibrations,
            mode_alphas=mode_alphas,
            mapper=mapper,
            demo_shapes=tuple(demo_shapes),
            metrics=dict(metrics),
            iou_co_optimized=None if typical is None else float(typical),
            shape_space_files=dict(manifest.get("shape_space", {}).get("files", {})),
            raw=dict(manifest),
        )


def _calibrations(
    attribute: str, signs: Any, names: tuple[str, ...], pairs: bool, where: str, category: str
) -> dict[tuple[str, bool], AttributeCalibration]:
    """One attribute's calibrated steps ({"add" | "remove": {"gain", "basis"?}}), or a BundleError."""
    try:
        fine = (
            attribute in names
            and set(signs) <= {"add", "remove"}
            and all(math.isfinite(float(v["gain"])) and float(v["gain"]) > 0 for v in signs.values())
            and all(v.get("basis", "svm") in BASES for v in signs.values())
            and (pairs or all(v.get("basis") != "pairs" for v in signs.values()))
        )
    except (KeyError, TypeError, ValueError, AttributeError):
        fine = False
    if not fine:
        raise BundleError(
            f"{where} has a calibrated gain for {attribute!r} that is not a positive number "
            f"on a basis it holds, or not one of its attributes; recalibrate it: "
            f"clipxplore build --category {category} --calibrate-only"
        )
    return {(attribute, sign == "add"): AttributeCalibration(v.get("basis"), float(v["gain"])) for sign, v in signs.items()}


def user_data_dir() -> Path:
    return Path(os.environ.get("CLIPXPLORE_DATA", Path.home() / ".local" / "share" / "clipxplore"))


def bundle_dir(category: str, vl: VLBackend) -> Path:
    """Where the bundle of ``category`` built on ``vl`` lives."""
    if vl.name == "embedded" and vl.spec == "embedded":
        return BUNDLES_DIR / category
    return user_data_dir() / "bundles" / f"{category}-{vl.name}-{vl.content_hash[:12]}"


def shape_space_files(category: str, root: Path | None = None) -> dict[str, str]:
    """{file: SHA-256} of the shipped shape space of ``category`` (what a bundle pins)."""
    manifest = read_manifest((root or SHAPE_SPACE_DIR) / category)
    return {name: f["sha256"] for name, f in manifest["files"].items()}


def load_explorer_bundle(
    category: str, vl: VLBackend, folder: Path | None = None, shape_space_root: Path | None = None
) -> tuple[BundleManifest, Tensors]:
    """The verified, parsed manifest and the tensors of a bundle, or a :class:`BundleError` that says why not."""
    folder = Path(folder) if folder is not None else bundle_dir(category, vl)
    if not (folder / "manifest.json").exists():
        raise BundleError(
            f"no {category} model bundle at {folder}: build it with `clipxplore build --category {category}"
            + ("" if vl.spec == "embedded" else f" --vl {vl.spec}")
            + "`"
        )
    manifest, tensors = load_bundle(folder, KIND)
    try:
        _check_manifest(manifest, tensors, category, vl, folder, shape_space_root)
        parsed = BundleManifest.from_json(manifest, f"the bundle at {folder}")
    except (AttributeError, KeyError, TypeError, ValueError, OverflowError) as exc:
        raise BundleError(
            f"the manifest of {folder} is damaged ({type(exc).__name__}: {str(exc)[:100]}); rebuild the bundle"
        ) from None
    return parsed, tensors


def _check_manifest(
    manifest: dict[str, Any], tensors: Tensors, category: str, vl: VLBackend, folder: Path, shape_space_root: Path | None
) -> None:
    """What the manifest must agree on with the app, the backend, the shape space and the tensors
    (:meth:`BundleManifest.from_json` checks the calibration)."""
    if manifest.get("version") != VERSION:
        raise BundleError(
            f"the bundle at {folder} is version {manifest.get('version')!r}, this app reads {VERSION}: "
            f"rebuild it with `clipxplore build --category {category}`"
        )
    if manifest.get("category") != category:
        raise BundleError(f"the bundle at {folder} is for {manifest.get('category')!r}, not {category!r}")
    built = manifest.get("vl", {})
    if built.get("content_hash") != vl.content_hash or built.get("name") != vl.name:
        raise BundleError(
            f"the bundle at {folder} was built on the vision-language model {built.get('name')!r} "
            f"({str(built.get('content_hash'))[:12]}), not on {vl.name!r} ({vl.content_hash[:12]}): "
            f"rebuild it with `clipxplore build --category {category} --vl {vl.spec}`"
        )
    if int(manifest.get("dims", {}).get("clip", -1)) != vl.dim:
        raise BundleError(f"the bundle at {folder} expects {manifest.get('dims')} codes, the backend gives {vl.dim}")
    try:
        pinned = shape_space_files(category, shape_space_root)
    except BundleError as exc:
        raise BundleError(f"the {category} shape space the bundle needs is missing or broken: {exc}") from None
    if manifest.get("shape_space", {}).get("files") != pinned:
        raise BundleError(
            f"the bundle at {folder} was built on another {category} shape space than the installed one: "
            f"rebuild it with `clipxplore build --category {category}`"
        )
    for stem in ("mapper", "directions", "codes"):
        if stem not in tensors:
            raise BundleError(f"the bundle at {folder} lacks {stem}.safetensors; rebuild it")
    # what the engine reads later: directions named by the category's attributes, one normal
    # and gap each; demo shapes that their seeds rebuild
    names = manifest.get("directions")
    normals, gaps = tensors["directions"]["normals"], tensors["directions"]["gaps"]
    if (
        not isinstance(names, list)
        or not set(names) <= set(attributes(category))
        or len(set(names)) != len(names)
        or tuple(normals.shape) != (len(names), vl.dim)
        or tuple(gaps.shape) != (len(names),)
        or any(
            tuple(tensors["directions"][k].shape) != tuple(v.shape)
            for k, v in (("svm_normals", normals), ("svm_gaps", gaps), ("svm_offsets", gaps))
            if k in tensors["directions"]
        )
    ):
        raise BundleError(f"the bundle at {folder} has directions that do not match its attributes; rebuild it")
    if tuple(tensors["codes"]["train_sample"].shape[1:]) != (vl.dim,):
        raise BundleError(f"the bundle at {folder} has training codes of the wrong size; rebuild it")
    for record in manifest.get("demo_shapes", []):
        if generate(category, record["seed"], record["attributes"]).to_json() != record:
            raise BundleError(f"the bundle at {folder} has a demo shape that its seed does not rebuild; rebuild it")
