"""OpenAI CLIP as the vision-language space: E_I is CLIP's image tower, E_T its text tower.

``load_openai_clip(path_or_id)`` reads the transformers files of a CLIP model (for the
paper, ``openai/clip-vit-base-patch32``) from a local folder, or from the Hugging Face cache
when given a model id such as ``"openai/clip-vit-base-patch32"``. Nothing is ever downloaded:
every transformers call is made with ``local_files_only=True``, ``HF_HUB_OFFLINE`` is set to
``1`` unless the user set it, and a model id is resolved to its cached snapshot folder here,
before transformers sees it. Only safetensors weights are read; a folder that holds only
``pytorch_model.bin`` (a pickle, which can run code when loaded) is refused.

A folder needs: ``config.json`` (a ``model_type: clip`` config), ``model.safetensors`` (or
shards with ``model.safetensors.index.json``), ``vocab.json`` + ``merges.txt`` or
``tokenizer.json``, and ``preprocessor_config.json``. ``huggingface-cli download
openai/clip-vit-base-patch32`` on a machine with internet fetches all of them.

Sketches (checked by :class:`core.vl.base.VLBackend`: (S, S) float32 in [0, 1], paper 1)
become 3-channel uint8 images of at least 224² px (grey replicated to RGB, paper 255) and go
through the model's ``CLIPImageProcessor``, so CLIP's own resize, centre crop and
normalisation apply. Texts are tokenised with truncation at the text tower's
``max_position_embeddings`` (77 for OpenAI's models); a longer prompt is cut with one
:class:`core.vl.base.PromptTruncatedWarning` per call.

transformers and torch are imported inside the functions, so ``import core.vl`` stays light.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import warnings
from pathlib import Path

import numpy as np

from core.digest import sha256_file
from core.errors import VLError
from core.vl.base import PromptTruncatedWarning, VLBackend, l2_normalise

__all__ = ["OpenAIClipBackend", "hf_cache_dir", "load_openai_clip", "weights_hash"]

DEFAULT_MODEL_ID = "openai/clip-vit-base-patch32"
IMAGE_SIDE = 224  # CLIP's input size; sketches are rendered at least this large
BATCH = 64
MIN_VOCAB = 100  # a CLIP vocabulary has 49,408 entries; transformers 5 builds one of 3 when files are missing
PROBE_TEXT = "a photo of a chair"

_SAFE_SINGLE = "model.safetensors"
_SAFE_INDEX = "model.safetensors.index.json"
_PICKLE_FILES = ("pytorch_model.bin", "pytorch_model.bin.index.json")
_OTHER_FORMATS = ("tf_model.h5", "flax_model.msgpack")
_REPO_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*/[A-Za-z0-9][A-Za-z0-9._-]*$")


def _hint_id(model_id: str) -> str:
    """The model id to name in a download hint: the one given, else OpenAI's ViT-B/32."""
    return model_id if _REPO_ID.match(model_id) else DEFAULT_MODEL_ID


def _download_hint(model_id: str, folder: str = "FOLDER") -> str:
    return (
        f"`huggingface-cli download {model_id} --local-dir {folder}` on a machine with internet, "
        f"copy the folder here, and use openai-clip:/that/folder"
    )


class OpenAIClipBackend(VLBackend):
    """CLIP's image tower (E_I) and text tower (E_T), projected into CLIP's joint space.

    Attributes beyond :class:`VLBackend`'s:

    model_id
        The Hugging Face model id where it is known (the argument, or a cache snapshot's
        path), else the folder's name.
    folder
        The folder the files were read from.
    max_tokens
        The text tower's context length, ``<|startoftext|>`` and ``<|endoftext|>`` included.
    image_side
        The side of the RGB images handed to the image processor (at least 224).
    """

    name = "openai-clip"

    def __init__(self, model, tokenizer, processor, *, folder: Path, model_id: str, content_hash: str, device="cpu"):
        self.model = model
        self.tokenizer = tokenizer
        self.processor = processor
        self.folder = Path(folder)
        self.model_id = model_id
        self.content_hash = content_hash
        self.device = device
        self.dim = int(model.config.projection_dim)
        self.max_tokens = int(model.config.text_config.max_position_embeddings)
        self.image_side = max(IMAGE_SIDE, _crop_side(processor) or 0)
        self.spec = f"openai-clip:{folder}"  # core.vl.load sets the string it was given

    def describe(self) -> dict:
        """What a model bundle records about the space, plus the CLIP model's id."""
        d = super().describe()
        d["model_id"] = self.model_id
        return d

    # -- E_I -------------------------------------------------------------------------------

    def _encode_images(self, images: list[np.ndarray]) -> np.ndarray:
        import torch

        out = []
        for start in range(0, len(images), BATCH):
            rgb = [_to_rgb(img, self.image_side) for img in images[start : start + BATCH]]
            with _quiet_third_party():
                inputs = self.processor(images=rgb, return_tensors="pt", input_data_format="channels_last")
                pixels = inputs["pixel_values"].to(self.device, torch.float32)
                with torch.inference_mode():
                    feats = self.model.get_image_features(pixel_values=pixels)
            out.append(_projected(feats, self.dim, "image"))
        return l2_normalise(np.concatenate(out, axis=0))

    # -- E_T -------------------------------------------------------------------------------

    def _encode_texts(self, texts: list[str]) -> np.ndarray:
        import torch

        with _quiet_third_party():
            # Lengths without truncation (verbose=False: no "sequence too long" log line).
            full = self.tokenizer(texts, add_special_tokens=True, truncation=False, padding=False, verbose=False)["input_ids"]
        cut = [len(ids) - self.max_tokens for ids in full if len(ids) > self.max_tokens]
        if cut:
            longest = max(cut) + self.max_tokens
            what = "a prompt was" if len(cut) == 1 else f"{len(cut)} prompts were"
            warnings.warn(
                PromptTruncatedWarning(
                    f"{what} longer than the {self.max_tokens} tokens CLIP's text encoder reads: "
                    f"{sum(cut)} token{'s' if sum(cut) != 1 else ''} cut"
                    + (f" (the longest prompt had {longest})" if len(cut) > 1 else f" (it had {longest})")
                ),
                stacklevel=3,
            )
        out = []
        for start in range(0, len(texts), BATCH):
            with _quiet_third_party():
                enc = self.tokenizer(
                    texts[start : start + BATCH],
                    padding=True,
                    truncation=True,
                    max_length=self.max_tokens,
                    return_tensors="pt",
                )
                with torch.inference_mode():
                    feats = self.model.get_text_features(
                        input_ids=enc["input_ids"].to(self.device), attention_mask=enc["attention_mask"].to(self.device)
                    )
            out.append(_projected(feats, self.dim, "text"))
        return l2_normalise(np.concatenate(out, axis=0))


# -- loading -------------------------------------------------------------------------------


def load_openai_clip(path_or_id: str, *, device: str = "cpu") -> OpenAIClipBackend:
    """Load CLIP from a folder or from the Hugging Face cache (never from the internet).

    ``path_or_id``: a folder holding a CLIP model's transformers files, or a model id such as
    ``"openai/clip-vit-base-patch32"`` that is already in the local Hugging Face cache
    (``HF_HUB_CACHE``, else ``HF_HOME/hub``, else ``~/.cache/huggingface/hub``). Every
    problem (missing folder or files, a config that is not CLIP's, pickle-only weights, an
    empty tokenizer) raises :class:`core.errors.VLError` saying what to do.
    """
    if not isinstance(path_or_id, str) or not path_or_id.strip():
        raise VLError(f"openai-clip needs a folder or a model id, e.g. openai-clip:{DEFAULT_MODEL_ID}")
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    folder, model_id = resolve_folder(path_or_id.strip())
    files = _check_folder(folder, model_id)
    try:
        content_hash = weights_hash(files)
    except OSError as e:
        raise VLError(f"CLIP's weights in {folder} cannot be read ({e}): check the files' permissions or copy them again") from e

    try:
        import torch  # noqa: F401
        import transformers
    except ImportError as e:  # pragma: no cover - transformers is a dependency
        raise VLError(f"openai-clip needs the transformers package ({e}): pip install 'transformers>=4.40'") from e

    tokenizer = _load_tokenizer(transformers, folder, model_id)
    processor = _load_processor(transformers, folder, model_id)
    model = _load_model(transformers, folder, model_id, device)
    _check_pairing(model, tokenizer, folder)
    return OpenAIClipBackend(
        model, tokenizer, processor, folder=folder, model_id=model_id, content_hash=content_hash, device=device
    )


def resolve_folder(path_or_id: str) -> tuple[Path, str]:
    """The local folder for a path or a cached model id, and the name to report it by."""
    path = Path(os.path.expandvars(os.path.expanduser(path_or_id)))
    if path.is_dir():
        folder = path.resolve()
        return folder, _id_of_folder(folder)
    if path.exists():
        raise VLError(
            f"{path} is a file, not a folder: openai-clip needs the folder holding CLIP's config.json and model.safetensors"
        )
    looks_like_id = _REPO_ID.match(path_or_id) and not path_or_id.startswith((".", "~", "/"))
    if not looks_like_id:
        raise VLError(
            f"the CLIP folder {path} does not exist: give the folder holding config.json and model.safetensors "
            f"(e.g. one made with {_download_hint(DEFAULT_MODEL_ID)})"
        )
    snapshot = cached_snapshot(path_or_id)
    if snapshot is None:
        raise VLError(
            f"CLIP weights are not on this machine: no folder {path_or_id!r} and no {path_or_id} in the Hugging Face "
            f"cache ({hf_cache_dir()}). Download {path_or_id} with {_download_hint(path_or_id)}"
        )
    return snapshot, path_or_id


def _id_of_folder(folder: Path) -> str:
    """A folder's model id where its path tells it (a cache snapshot), else the folder's name."""
    parts = folder.parts
    if len(parts) >= 3 and parts[-2] == "snapshots" and parts[-3].startswith("models--"):
        return parts[-3][len("models--") :].replace("--", "/", 1)
    return folder.name


def hf_cache_dir() -> Path:
    """The Hugging Face hub cache, read from the environment now (as huggingface_hub does at import)."""
    env = os.environ.get("HF_HUB_CACHE") or os.environ.get("HUGGINGFACE_HUB_CACHE")
    if env:
        return Path(os.path.expandvars(os.path.expanduser(env)))
    home = os.environ.get("HF_HOME") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join("~", ".cache"), "huggingface"
    )
    return Path(os.path.expandvars(os.path.expanduser(home))) / "hub"


def cached_snapshot(model_id: str, revision: str = "main") -> Path | None:
    """The cached snapshot folder of ``model_id`` (``models--OWNER--NAME/snapshots/COMMIT``), or None."""
    repo = hf_cache_dir() / ("models--" + model_id.replace("/", "--"))
    snapshots = repo / "snapshots"
    if not snapshots.is_dir():
        return None
    ref = repo / "refs" / revision
    if ref.is_file():
        commit = ref.read_text().strip()
        if (snapshots / commit).is_dir():
            return snapshots / commit
    found = sorted((p for p in snapshots.iterdir() if p.is_dir()), key=lambda p: p.stat().st_mtime)
    return found[-1] if found else None


def _check_folder(folder: Path, model_id: str) -> list[Path]:
    """Check the files before transformers reads anything; return the safetensors weight files."""
    config_file = folder / "config.json"
    if not config_file.is_file():
        raise VLError(
            f"{folder} has no config.json, so it is not a transformers model folder: get the CLIP files with "
            f"{_download_hint(_hint_id(model_id))}"
        )
    try:
        config = json.loads(config_file.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise VLError(f"{config_file} cannot be read as JSON ({e}): download the model's files again") from e
    model_type = config.get("model_type") if isinstance(config, dict) else None
    if model_type != "clip":
        raise VLError(
            f'{folder} holds a {model_type or "untyped"} model, not CLIP (config.json must say "model_type": "clip"): '
            f"use a CLIP model such as {DEFAULT_MODEL_ID}"
        )

    weights = _weight_files(folder)
    has_tokenizer = (folder / "tokenizer.json").is_file() or (
        (folder / "vocab.json").is_file() and (folder / "merges.txt").is_file()
    )
    if not has_tokenizer:
        raise VLError(_tokenizer_message(folder, "has no tokenizer files"))
    if not (folder / "preprocessor_config.json").is_file():
        raise VLError(
            f"{folder} has no preprocessor_config.json (CLIP's image size and normalisation): copy it from the model's "
            f"files, e.g. `huggingface-cli download {DEFAULT_MODEL_ID} preprocessor_config.json --local-dir {folder}`"
        )
    return weights


def _weight_files(folder: Path) -> list[Path]:
    index = folder / _SAFE_INDEX
    if index.is_file():
        try:
            weight_map = json.loads(index.read_text(encoding="utf-8"))["weight_map"]
            shards = sorted(set(weight_map.values()))
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as e:
            raise VLError(f"{index} is broken ({e}): download the model's files again") from e
        missing = [s for s in shards if not (folder / s).is_file()]
        if missing:
            raise VLError(f"{folder} lacks weight shard(s) {', '.join(missing)} named in {_SAFE_INDEX}: download them again")
        return [folder / s for s in shards]
    if (folder / _SAFE_SINGLE).is_file():
        return [folder / _SAFE_SINGLE]
    pickles = [n for n in _PICKLE_FILES if (folder / n).is_file()]
    if pickles:
        raise VLError(
            f"{folder} has CLIP weights only as {pickles[0]}, a Python pickle, which is never loaded (it can run code): "
            f"get model.safetensors instead, e.g. `huggingface-cli download {DEFAULT_MODEL_ID} model.safetensors "
            f"--local-dir {folder}` on a machine with internet"
        )
    others = [n for n in _OTHER_FORMATS if (folder / n).is_file()]
    raise VLError(
        f"{folder} has no model.safetensors"
        + (f" (only {', '.join(others)}, which is not read)" if others else "")
        + f": get CLIP's weights with `huggingface-cli download {DEFAULT_MODEL_ID} model.safetensors --local-dir {folder}`"
    )


def weights_hash(files: list[Path]) -> str:
    """SHA-256 of the weights: of the one file's bytes, or, for shards, of their hex digests in sorted order."""
    digests = [sha256_file(f) for f in files]
    if len(digests) == 1:
        return digests[0]
    return hashlib.sha256("".join(sorted(digests)).encode("ascii")).hexdigest()


def _tokenizer_message(folder: Path, what: str) -> str:
    return (
        f"CLIP's tokenizer in {folder} {what}: the folder needs vocab.json and merges.txt (or tokenizer.json) with "
        f"CLIP's vocabulary. Get them with `huggingface-cli download {DEFAULT_MODEL_ID} vocab.json merges.txt "
        f"tokenizer.json tokenizer_config.json special_tokens_map.json --local-dir {folder}` on a machine with internet"
    )


def _load_tokenizer(transformers, folder: Path, model_id: str):
    # transformers 5: CLIPTokenizer is the tokenizers-backed one (CLIPTokenizerFast is an alias);
    # transformers 4: CLIPTokenizerFast is the fast one, CLIPTokenizer the slow Python one.
    cls = getattr(transformers, "CLIPTokenizerFast", None) or transformers.CLIPTokenizer
    try:
        with _quiet_third_party():
            tokenizer = cls.from_pretrained(str(folder), local_files_only=True)
    except Exception as e:  # transformers raises OSError, ValueError, TypeError... on broken files
        raise VLError(_tokenizer_message(folder, f"cannot be loaded ({type(e).__name__}: {e})")) from e
    # transformers 5 silently builds a 3-token vocabulary when the vocabulary files are missing
    # or empty, and then encodes every word as <|endoftext|>: refuse that.
    if len(tokenizer) < MIN_VOCAB:
        raise VLError(_tokenizer_message(folder, f"has a vocabulary of only {len(tokenizer)} tokens"))
    with _quiet_third_party():
        probe = tokenizer(PROBE_TEXT, add_special_tokens=False)["input_ids"]
    unk = tokenizer.unk_token_id
    if not probe or all(i == unk for i in probe):
        raise VLError(_tokenizer_message(folder, f"encodes {PROBE_TEXT!r} as unknown tokens only"))
    return tokenizer


def _load_processor(transformers, folder: Path, model_id: str):
    # transformers 5: CLIPImageProcessor needs torchvision, else it falls back to
    # CLIPImageProcessorPil with a log line; pick the PIL one directly when torchvision is absent.
    has_tv = getattr(transformers.utils, "is_torchvision_available", lambda: True)()
    pil_cls = None if has_tv else getattr(transformers, "CLIPImageProcessorPil", None)
    cls = pil_cls or transformers.CLIPImageProcessor  # transformers 4: the PIL/numpy one
    try:
        with _quiet_third_party():
            return cls.from_pretrained(str(folder), local_files_only=True)
    except Exception as e:
        raise VLError(
            f"CLIP's image settings in {folder}/preprocessor_config.json cannot be loaded ({type(e).__name__}: {e}): "
            f"download the file again with "
            f"`huggingface-cli download {DEFAULT_MODEL_ID} preprocessor_config.json --local-dir {folder}`"
        ) from e


def _load_model(transformers, folder: Path, model_id: str, device):
    try:
        with _quiet_third_party(), _no_progress_bars(transformers):
            model = transformers.CLIPModel.from_pretrained(str(folder), local_files_only=True, use_safetensors=True)
    except Exception as e:
        raise VLError(
            f"CLIP's weights in {folder} cannot be loaded ({type(e).__name__}: {e}): the files may be incomplete or from "
            f"another model; download them again with {_download_hint(_hint_id(model_id))}"
        ) from e
    model = model.float().to(device)
    model.eval()
    for p in model.parameters():
        p.requires_grad_(False)
    return model


def _check_pairing(model, tokenizer, folder: Path) -> None:
    """The tokenizer must fit the model: ids inside its embedding and the end-of-text token where it pools."""
    text_cfg = model.config.text_config
    n_vocab = int(text_cfg.vocab_size)
    ids = tokenizer.get_vocab().values()
    if max(ids) >= n_vocab:
        raise VLError(
            f"the tokenizer in {folder} has ids up to {max(ids)} but the model's text encoder knows only {n_vocab}: "
            f"the tokenizer files belong to another model; copy the ones that came with the weights"
        )
    eos = tokenizer.eos_token_id
    pool_eos = getattr(text_cfg, "eos_token_id", None)
    # configs from before transformers PR #24773 (eos_token_id 2) pool at the highest id in each row
    ok = eos is not None and eos == (max(ids) if pool_eos == 2 else pool_eos)
    if not ok:
        raise VLError(
            f"the tokenizer in {folder} ends a text with token {eos}, but the model reads its text code at token "
            f"{pool_eos}: the tokenizer files belong to another model; copy the ones that came with the weights"
        )


# -- helpers -------------------------------------------------------------------------------


def _to_rgb(img: np.ndarray, side: int) -> np.ndarray:
    """A checked sketch ((S, S) float in [0, 1], paper 1) as a (side, side, 3) uint8 image, paper 255."""
    g = np.clip(np.rint(img * 255.0), 0, 255).astype(np.uint8)
    if g.shape[0] != side:
        import cv2

        interp = cv2.INTER_AREA if g.shape[0] > side else cv2.INTER_LINEAR
        g = cv2.resize(g, (side, side), interpolation=interp)
    return np.ascontiguousarray(np.repeat(g[:, :, None], 3, axis=2))


def _crop_side(processor) -> int | None:
    """The side of the processor's centre crop (a dict in transformers 4, a SizeDict in 5)."""
    crop = getattr(processor, "crop_size", None)
    if crop is None:
        return None
    h = getattr(crop, "height", None)
    if h is None and isinstance(crop, dict):
        h = crop.get("height")
    return int(h) if h else None


def _projected(feats, dim: int, what: str) -> np.ndarray:
    """The projected embeddings from get_image/text_features.

    transformers 4 returns the projected (N, projection_dim) tensor; transformers 5 returns a
    ``BaseModelOutputWithPooling`` whose ``pooler_output`` holds the projection.
    """
    if not hasattr(feats, "shape"):
        emb = getattr(feats, f"{what}_embeds", None)
        feats = emb if emb is not None else feats.pooler_output
    arr = feats.detach().float().cpu().numpy()
    if arr.ndim != 2 or arr.shape[1] != dim:
        raise VLError(
            f"CLIP's {what} encoder gave codes of shape {arr.shape}, not (N, {dim}): this transformers version is not supported"
        )
    return arr


@contextlib.contextmanager
def _quiet_third_party():
    """Silence deprecation notices raised inside transformers, torch and their helpers.

    None is raised by transformers 5.27 on this code path; the guard keeps a future release's
    notices (which the test suite turns into errors) from breaking encoding. Other warnings,
    and any raised from this project's code, still show.
    """
    with warnings.catch_warnings():
        for mod in ("transformers", "torch", "huggingface_hub", "tokenizers", "PIL"):
            for category in (DeprecationWarning, PendingDeprecationWarning, FutureWarning):
                warnings.filterwarnings("ignore", category=category, module=re.escape(mod) + r"(\..*)?$")
        yield


@contextlib.contextmanager
def _no_progress_bars(transformers):
    """No "Loading weights" progress bar on stderr while the model loads."""
    logging = transformers.utils.logging
    was = logging.is_progress_bar_enabled() if hasattr(logging, "is_progress_bar_enabled") else None
    if was:
        logging.disable_progress_bar()
    try:
        yield
    finally:
        if was:
            logging.enable_progress_bar()
