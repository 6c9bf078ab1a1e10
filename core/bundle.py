"""Model bundles: safetensors weights plus a JSON manifest of versions, shapes and SHA-256.

Every trained model the app ships is a folder with ``manifest.json`` and one or more
``.safetensors`` files. Loading checks every file's SHA-256 and every tensor's name,
dtype and shape against the manifest and refuses anything else with a clear message;
nothing is ever unpickled (safetensors holds raw tensors only, and no pickle-based loader
is called anywhere).
"""

from __future__ import annotations

import json
import math
import threading
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TypeVar

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save, save_file
from torch.overrides import TorchFunctionMode

from core.digest import sha256_file
from core.errors import raise_if_out_of_memory
from core.manifest import BUNDLE_FORMAT, MANIFEST, BundleError, read_manifest

M = TypeVar("M", bound=torch.nn.Module)

FORBIDDEN_SUFFIXES = (".pt", ".pth", ".pkl", ".pickle", ".bin", ".ckpt", ".joblib", ".npy", ".npz", ".dill")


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


def update_manifest(folder: str | Path, **fields) -> dict:
    """Set top-level ``fields`` of a bundle's manifest (metrics, calibrations), atomically; the
    weights and their hashes stay as they are. Returns the new manifest."""
    folder = Path(folder)
    manifest = {**read_manifest(folder), **fields}
    tmp = folder / (MANIFEST + ".tmp")
    tmp.write_text(json.dumps(manifest, indent=2, sort_keys=True))
    tmp.replace(folder / MANIFEST)
    return manifest


def add_bundle_file(folder: str | Path, stem: str, tensors: Mapping[str, torch.Tensor], **fields) -> dict:
    """Write (or replace) ``stem.safetensors`` in a bundle, with its entry in the manifest's
    files and top-level ``fields``; the other files stay as they are. The file is written beside
    its place and moved there, then the manifest likewise. Returns the new manifest."""
    folder = Path(folder)
    manifest = read_manifest(folder)
    name = f"{stem}.safetensors"
    tmp = folder / (name + ".tmp")
    tensors = {k: v.detach().contiguous().cpu() for k, v in tensors.items()}
    tmp.write_bytes(save(tensors))  # an ordinary file (the user's umask), as the rest of the bundle
    entry = {
        "sha256": sha256_file(tmp),
        "tensors": {k: {"dtype": str(v.dtype).replace("torch.", ""), "shape": list(v.shape)} for k, v in tensors.items()},
    }
    tmp.replace(folder / name)
    return update_manifest(folder, files={**manifest.get("files", {}), name: entry}, **fields)


def load_bundle(folder: str | Path, kind: str | None = None) -> tuple[dict, dict[str, dict[str, torch.Tensor]]]:
    """The manifest and the verified tensors of a bundle, or a :class:`BundleError`."""
    folder = Path(folder)
    manifest = read_manifest(folder, kind)
    stray = sorted(p.name for p in folder.iterdir() if set(map(str.lower, p.suffixes)) & set(FORBIDDEN_SUFFIXES))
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
        expected = meta.get("tensors") if isinstance(meta, dict) else None
        if not isinstance(expected, dict) or not all(
            isinstance(w, dict) and isinstance(w.get("dtype"), str) and isinstance(w.get("shape"), list)
            for w in expected.values()
        ):
            raise BundleError(f"the manifest of {folder} has a damaged entry for {name}; rebuild the model")
        if not path.is_file():
            raise BundleError(f"{name} is missing from {folder}; reinstall the app or rebuild the model")
        digest = sha256_file(path)
        if digest != meta.get("sha256"):
            raise BundleError(
                f"{name} in {folder} does not match its manifest (SHA-256 differs): the file is damaged or was changed"
            )
        try:
            tensors = load_file(str(path))
        except (SafetensorError, OSError, ValueError) as exc:
            raise BundleError(f"cannot read {name} in {folder}: {exc}") from None
        if set(tensors) != set(expected):
            raise BundleError(f"{name} in {folder} holds other tensors than its manifest lists")
        for key, t in tensors.items():
            want = expected[key]
            if list(t.shape) != list(want["shape"]) or str(t.dtype).replace("torch.", "") != want["dtype"]:
                raise BundleError(
                    f"tensor {key} in {name} has shape {list(t.shape)} {t.dtype}, "
                    f"the manifest says {want['shape']} {want['dtype']}"
                )
        out[Path(name).stem] = tensors
    return manifest, out


MAX_PROBE_TENSORS = 2_000  # parameters and buffers a configuration may declare (the shipped models have < 100)
MAX_PROBE_RANGE = 1_000_000  # elements of an arange/linspace buffer computed for real while probing
_probe = threading.local()


class _TooLarge(Exception):
    pass


def _count_tensor(module, name, tensor):  # a registration hook, active while this thread probes
    left = getattr(_probe, "left", None)
    if left is not None:
        _probe.left = left - 1
        if left <= 0:
            raise _TooLarge


def _range_size(func, args, kwargs) -> float:
    """Elements an arange/range/linspace/logspace/randperm call would make (0 if unknown)."""
    try:
        if func in (torch.linspace, torch.logspace):
            return float(kwargs.get("steps", args[2] if len(args) > 2 else 0))
        if func is torch.randperm:
            return float(args[0])
        nums = [float(a) for a in args[:3]]
        start, end, step = (0.0, nums[0], 1.0) if len(nums) == 1 else (nums[0], nums[1], nums[2] if len(nums) > 2 else 1.0)
        return abs((end - start) / step) if step else math.inf
    except (TypeError, ValueError, IndexError, OverflowError, RuntimeError):
        return 0.0


class _MetaParameters(TorchFunctionMode):
    """Parameters and buffers made by empty/zeros/ones/full/rand* go to the meta device (no
    memory); small index buffers (arange, linspace) are computed on the CPU, large ones refused.
    Unlike ``torch.device("meta")`` this never decomposes arange, which imports torch._dynamo."""

    TO_META = frozenset(
        {torch.empty, torch.empty_strided, torch.zeros, torch.ones, torch.full, torch.rand, torch.randn, torch.eye}
    )
    RANGES = frozenset({torch.arange, torch.range, torch.linspace, torch.logspace, torch.randperm})

    def __torch_function__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        if func in self.TO_META and kwargs.get("device") is None:
            kwargs["device"] = "meta"
        elif func in self.RANGES and _range_size(func, args, kwargs) > MAX_PROBE_RANGE:
            raise _TooLarge
        return func(*args, **kwargs)


def build_module(factory: Callable[[], M], state: Mapping[str, torch.Tensor], where: str) -> M:
    """``factory()`` with ``state`` loaded, built only when the configuration it reads from a
    manifest describes exactly the parameters in the verified weight files.

    The manifest is not covered by any checksum, so its configuration may say anything: the
    module is first built with its parameters on the meta device (no memory behind them, at
    most ``MAX_PROBE_TENSORS`` of them), their names and shapes compared with ``state``, and
    only then built for real.
    """
    from torch.nn.modules import module as nn_module

    hooks = [
        nn_module.register_module_parameter_registration_hook(_count_tensor),
        nn_module.register_module_buffer_registration_hook(_count_tensor),
    ]
    _probe.left = MAX_PROBE_TENSORS
    try:
        with warnings.catch_warnings(), _MetaParameters():
            warnings.simplefilter("ignore")
            probe = factory()
        want = {k: tuple(v.shape) for k, v in probe.state_dict().items()}
    except _TooLarge:
        raise BundleError(
            f"the configuration in the manifest of {where} describes a model far larger than any shipped; it is damaged"
        ) from None
    except (ArithmeticError, AttributeError, KeyError, TypeError, ValueError, RuntimeError) as exc:
        raise_if_out_of_memory(exc)  # memory ran out: not a damaged file
        raise BundleError(
            f"the configuration in the manifest of {where} is damaged ({type(exc).__name__}: {str(exc)[:120]})"
        ) from None
    finally:
        _probe.left = None
        for h in hooks:
            h.remove()
    got = {k: tuple(v.shape) for k, v in state.items()}
    if want != got:
        diff = sorted(set(want.items()) ^ set(got.items()))[:3]
        raise BundleError(
            f"the weights in {where} do not fit the architecture its manifest describes "
            f"(first differences: {', '.join(f'{k} {list(v)}' for k, v in diff)}); rebuild the model"
        )
    module = factory()
    module.load_state_dict(dict(state))
    return module
