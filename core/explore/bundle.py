"""Model bundles of the engine: ``resources/bundles/<category>/`` (manifest.json + safetensors).

A bundle holds what couples the two spaces for one category: the mapper F, the attribute
directions (SVM normals in the vision-language space) with their scales, and a sample of
training codes (for the confidence figure). It names the vision-language backend it was
built on (name and content hash) and the shape space (SHA-256 of its files); loading
refuses a bundle whose backend or shape space differ, and says what to do. Bundles built
on OpenAI CLIP live in the user's data folder, never beside the embedded ones.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from core.resources import RESOURCES
from core.bundle import BundleError, load_bundle, read_manifest
from core.shape_space.space import SHAPE_SPACE_DIR
from core.shapes import attributes, generate
from core.vl.base import VLBackend

KIND = "explorer"
VERSION = "1.0.0"
BUNDLES_DIR = RESOURCES / "bundles"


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


def load_explorer_bundle(category: str, vl: VLBackend, folder: Path | None = None,
                         shape_space_root: Path | None = None) -> tuple[dict, dict]:
    """The verified manifest and tensors of a bundle, or a :class:`BundleError` that says why not."""
    folder = Path(folder) if folder is not None else bundle_dir(category, vl)
    if not (folder / "manifest.json").exists():
        raise BundleError(
            f"no {category} model bundle at {folder}: build it with `clipxplore build --category {category}"
            + ("" if vl.spec == "embedded" else f" --vl {vl.spec}") + "`"
        )
    manifest, tensors = load_bundle(folder, KIND)
    try:
        _check_manifest(manifest, tensors, category, vl, folder, shape_space_root)
    except (AttributeError, KeyError, TypeError, ValueError, OverflowError) as exc:
        raise BundleError(f"the manifest of {folder} is damaged ({type(exc).__name__}: {str(exc)[:100]}); rebuild the bundle") from None
    return manifest, tensors


def _check_manifest(manifest: dict, tensors: dict, category: str, vl: VLBackend, folder: Path,
                    shape_space_root: Path | None) -> None:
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
    # and gap each; demo shapes that their seeds rebuild; calibrated alphas that are numbers
    names = manifest.get("directions")
    normals, gaps = tensors["directions"]["normals"], tensors["directions"]["gaps"]
    if not isinstance(names, list) or not set(names) <= set(attributes(category)) or len(set(names)) != len(names) \
            or tuple(normals.shape) != (len(names), vl.dim) or tuple(gaps.shape) != (len(names),) \
            or any(tuple(tensors["directions"][k].shape) != tuple(v.shape)
                   for k, v in (("svm_normals", normals), ("svm_gaps", gaps), ("svm_offsets", gaps)) if k in tensors["directions"]):
        raise BundleError(f"the bundle at {folder} has directions that do not match its attributes; rebuild it")
    if tuple(tensors["codes"]["train_sample"].shape[1:]) != (vl.dim,):
        raise BundleError(f"the bundle at {folder} has training codes of the wrong size; rebuild it")
    for record in manifest.get("demo_shapes", []):
        if generate(category, record["seed"], record["attributes"]).to_json() != record:
            raise BundleError(f"the bundle at {folder} has a demo shape that its seed does not rebuild; rebuild it")
    basis = manifest.get("alphas", {}).get("attribute", {}).get("basis")
    if basis is not None and basis not in ("svm", "pairs") or basis == "pairs" and manifest.get("attribute_directions") != "toggle_pairs":
        raise BundleError(f"the bundle at {folder} was calibrated on {basis!r} attribute directions it does not hold; rebuild it")
    for mode, calibrated in manifest.get("alphas", {}).items():
        if not math.isfinite(float(calibrated["alpha"])):
            raise BundleError(f"the bundle at {folder} has a calibrated α for {mode} that is not a number; rebuild it")
    for a, signs in manifest.get("alphas", {}).get("attribute", {}).get("by_attribute", {}).items():
        try:
            fine = a in names and set(signs) <= {"add", "remove"} \
                and all(math.isfinite(float(v["gain"])) and float(v["gain"]) > 0 for v in signs.values()) \
                and all(v.get("basis", "svm") in ("svm", "pairs") for v in signs.values()) \
                and (manifest.get("attribute_directions") == "toggle_pairs" or all(v.get("basis") != "pairs" for v in signs.values()))
        except (KeyError, TypeError, ValueError, AttributeError):
            fine = False
        if not fine:
            raise BundleError(f"the bundle at {folder} has a calibrated gain for {a!r} that is not a positive number "
                              f"on a basis it holds, or not one of its attributes; recalibrate it: clipxplore build --category {category} --calibrate-only")
