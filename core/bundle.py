"""Model bundles: safetensors weights plus a JSON manifest of versions, shapes and SHA-256.

Every trained model the app ships is a folder with ``manifest.json`` and one or more
``.safetensors`` files. Loading checks every file's SHA-256 and every tensor's name,
dtype and shape against the manifest and refuses anything else with a clear message;
nothing is ever unpickled (safetensors holds raw tensors only, and no pickle-based loader
is called anywhere).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Mapping

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from core.digest import sha256_file
from core.errors import ClipXploreError

MANIFEST = "manifest.json"
BUNDLE_FORMAT = 1
FORBIDDEN_SUFFIXES = (".pt", ".pth", ".pkl", ".pickle", ".bin", ".ckpt", ".joblib", ".npy")


class BundleError(ClipXploreError):
    """A model bundle that is missing, damaged, tampered with or for another version."""


def save_bundle(folder: str | Path, weights: Mapping[str, Mapping[str, torch.Tensor]], manifest: dict) -> Path:
    """Write ``weights`` ({file stem: {tensor name: tensor}}) and the manifest.

    The manifest gets ``bundle_format``, and per file its SHA-256 and every tensor's dtype
    and shape, on top of what the caller put in it (kind, version, config, metrics...).
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    files = {}
    for stem, tensors in weights.items():
        path = folder / f"{stem}.safetensors"
        tensors = {k: v.detach().contiguous().cpu() for k, v in tensors.items()}
        save_file(tensors, str(path))
        files[path.name] = {
            "sha256": sha256_file(path),
            "tensors": {k: {"dtype": str(v.dtype).replace("torch.", ""), "shape": list(v.shape)} for k, v in tensors.items()},
        }
    full = {**manifest, "bundle_format": BUNDLE_FORMAT, "files": files}
    (folder / MANIFEST).write_text(json.dumps(full, indent=2, sort_keys=True))
    return folder


def read_manifest(folder: str | Path, kind: str | None = None) -> dict:
    folder = Path(folder)
    path = folder / MANIFEST
    if not path.is_file():
        raise BundleError(f"no model bundle at {folder}: {MANIFEST} is missing (reinstall the app or rebuild the model)")
    try:
        manifest = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise BundleError(f"the manifest of {folder} is not valid JSON ({exc}); rebuild the model") from None
    if not isinstance(manifest, dict) or manifest.get("bundle_format") != BUNDLE_FORMAT:
        raise BundleError(f"{folder} is not a bundle of format {BUNDLE_FORMAT}; rebuild the model with this version")
    if kind is not None and manifest.get("kind") != kind:
        raise BundleError(f"{folder} holds a {manifest.get('kind')!r} model, not a {kind!r} one")
    return manifest


def load_bundle(folder: str | Path, kind: str | None = None) -> tuple[dict, dict[str, dict[str, torch.Tensor]]]:
    """The manifest and the verified tensors of a bundle, or a :class:`BundleError`."""
    folder = Path(folder)
    manifest = read_manifest(folder, kind)
    stray = sorted(p.name for p in folder.iterdir() if p.suffix.lower() in FORBIDDEN_SUFFIXES)
    if stray:
        raise BundleError(f"{folder} holds files that are not safetensors ({', '.join(stray)}); refusing to load it")
    files = manifest.get("files")
    if not isinstance(files, dict) or not files:
        raise BundleError(f"the manifest of {folder} lists no weight files")
    out: dict[str, dict[str, torch.Tensor]] = {}
    for name, meta in files.items():
        path = folder / name
        if Path(name).name != name or not name.endswith(".safetensors"):
            raise BundleError(f"the manifest of {folder} names an unexpected file {name!r}")
        if not path.is_file():
            raise BundleError(f"{name} is missing from {folder}; reinstall the app or rebuild the model")
        digest = sha256_file(path)
        if digest != meta.get("sha256"):
            raise BundleError(f"{name} in {folder} does not match its manifest (SHA-256 differs): the file is damaged or was changed")
        try:
            tensors = load_file(str(path))
        except (SafetensorError, OSError, ValueError) as exc:
            raise BundleError(f"cannot read {name} in {folder}: {exc}") from None
        expected = meta.get("tensors", {})
        if set(tensors) != set(expected):
            raise BundleError(f"{name} in {folder} holds other tensors than its manifest lists")
        for key, t in tensors.items():
            want = expected[key]
            if list(t.shape) != list(want["shape"]) or str(t.dtype).replace("torch.", "") != want["dtype"]:
                raise BundleError(f"tensor {key} in {name} has shape {list(t.shape)} {t.dtype}, the manifest says {want['shape']} {want['dtype']}")
        out[Path(name).stem] = tensors
    return manifest, out
