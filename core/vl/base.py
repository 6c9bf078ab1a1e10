"""The one interface every vision-language backend offers (the paper's E_I and E_T).

Downstream code (mapper, directions, app) sees only :class:`VLBackend`: sketches and texts
in, L2-normalised float32 codes of one shared space out. Input checks live here so every
backend treats bad input the same way.
"""

from __future__ import annotations

import re
import unicodedata
import warnings
from abc import ABC, abstractmethod
from collections.abc import Iterable, Sequence

import numpy as np

from core.errors import VLError

MAX_PROMPT_CHARS = 2000  # longer prompts are cut before tokenising (tokens are cut again later)
INK_LEVEL = 128  # a pixel darker than this is ink
MIN_INK_PIXELS = 4  # fewer inked pixels than this: the sketch is empty
MAX_INK_FRACTION = 0.75  # more ink than this: not dark lines on white paper (all black, inverted)
MAX_SKETCH_PX = 4096  # a sketch's side; larger images are refused before any conversion


class PromptTruncatedWarning(UserWarning):
    """A prompt was longer than the text encoder reads; only its beginning was encoded."""


class VLBackend(ABC):
    """A vision-language model: ``encode_images`` (E_I) and ``encode_texts`` (E_T) into one space.

    Attributes
    ----------
    name
        Backend name and variant, e.g. ``"embedded"`` or ``"openai-clip"``.
    dim
        Dimension m of the shared space.
    content_hash
        SHA-256 over the weights that define the space; model bundles built on codes of this
        backend record it and refuse to run on another.
    spec
        The string :func:`core.vl.load` was given.
    """

    name: str
    dim: int
    content_hash: str
    spec: str

    def encode_images(self, sketches) -> np.ndarray:
        """(N, dim) float32 unit vectors for N sketches.

        ``sketches``: one (H, W) image or an (N, H, W) stack or a list of (H, W) images; uint8
        (paper 255, ink 0) or float in [0, 1]; square, at least 32 px. An all-white sketch
        raises :class:`core.errors.VLError` (there is nothing to encode).
        """
        images = check_sketches(sketches)
        return self._encode_images(images)

    def encode_texts(self, texts: str | Sequence[str]) -> np.ndarray:
        """(N, dim) float32 unit vectors for N texts (one string counts as N = 1).

        Empty or blank strings raise :class:`core.errors.VLError`; prompts longer than the
        encoder reads are cut with a :class:`PromptTruncatedWarning`.
        """
        return self._encode_texts(check_texts(texts))

    @abstractmethod
    def _encode_images(self, images: list[np.ndarray]) -> np.ndarray:
        """Encode checked sketches: a list of (S, S) float32 arrays in [0, 1], paper 1."""

    @abstractmethod
    def _encode_texts(self, texts: list[str]) -> np.ndarray:
        """Encode checked, stripped, non-empty texts."""

    def describe(self) -> dict:
        """What a model bundle records about the space it was built on."""
        return {"name": self.name, "dim": int(self.dim), "content_hash": self.content_hash, "spec": self.spec}

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name} dim={self.dim} hash={self.content_hash[:12]}>"


def check_sketches(sketches) -> list[np.ndarray]:
    """Validate sketches and return them as a list of (S, S) float32 arrays in [0, 1]."""
    if sketches is None:
        raise VLError("no sketch given")
    if isinstance(sketches, np.ndarray) or hasattr(sketches, "numpy"):
        try:
            arr = np.asarray(
                sketches.numpy() if hasattr(sketches, "numpy") and not isinstance(sketches, np.ndarray) else sketches
            )
        except (RuntimeError, TypeError, ValueError) as exc:  # a tensor that needs grad or is on a GPU
            raise VLError(f"the sketch cannot be read as an image array ({str(exc)[:80]})") from None
        if arr.ndim == 2:
            items: Iterable = [arr]
        elif arr.ndim == 3 and arr.shape[-1] in (3, 4):
            raise VLError(f"got a colour image of shape {arr.shape}; sketches are grey (H, W) arrays")
        elif arr.ndim == 3:
            items = list(arr)
        else:
            raise VLError(f"a sketch stack must be (H, W) or (N, H, W) grey images, got shape {arr.shape}")
    else:
        try:
            items = list(sketches)
        except TypeError:
            raise VLError(f"a sketch is a (H, W) grey image array, not a {type(sketches).__name__}") from None
    out = []
    for i, img in enumerate(items):
        try:
            img = np.asarray(img)
        except (ValueError, TypeError):  # ragged nested lists
            raise VLError(f"sketch {i} is not an image array (rows of different lengths?)") from None
        if img.ndim == 3 and img.shape[-1] in (3, 4):
            raise VLError(f"sketch {i} is a colour image of shape {img.shape}; sketches are grey (H, W) arrays")
        if img.ndim != 2:
            raise VLError(f"sketch {i} has shape {img.shape}; a sketch is a square (H, W) grey image")
        h, w = img.shape
        if h != w or h < 32:
            raise VLError(f"sketch {i} is {h}×{w} px; sketches must be square and at least 32 px")
        if h > MAX_SKETCH_PX:
            raise VLError(f"sketch {i} is {h}×{w} px; sketches may be at most {MAX_SKETCH_PX} px a side")
        if img.dtype == np.uint8:
            f = img.astype(np.float32) / 255.0
        elif img.dtype == bool:
            raise VLError(f"sketch {i} is a boolean mask; give uint8 (paper 255, ink 0) or float in [0, 1]")
        elif np.issubdtype(img.dtype, np.floating):
            f = img.astype(np.float32)
            if not np.all(np.isfinite(f)):
                raise VLError(f"sketch {i} has NaN or infinite pixels")
            if f.min() < -1e-3 or f.max() > 1 + 1e-3:
                raise VLError(
                    f"sketch {i} is float with values in [{f.min():.3g}, {f.max():.3g}]; float sketches must lie in [0, 1]"
                )
            f = np.clip(f, 0.0, 1.0)
        else:
            raise VLError(f"sketch {i} has dtype {img.dtype}; give uint8 (paper 255, ink 0) or float in [0, 1]")
        inked = int((f < INK_LEVEL / 255.0).sum())
        if inked < MIN_INK_PIXELS:
            raise VLError(f"sketch {i} is empty (no strokes): draw something first")
        if inked > MAX_INK_FRACTION * f.size:
            raise VLError(
                f"sketch {i} is almost all ink ({inked / f.size:.0%} of its pixels are dark): "
                "a sketch is dark lines on white paper; is it inverted?"
            )
        out.append(f)
    if not out:
        raise VLError("no sketch given")
    return out


def check_texts(texts: str | Sequence[str]) -> list[str]:
    """Validate texts: strings, not blank once cleaned (:func:`clean_text`); very long ones
    are cut with a warning."""
    if isinstance(texts, str):
        texts = [texts]
    if texts is None:
        raise VLError("no text given")
    if isinstance(texts, (bytes, bytearray)) or not isinstance(texts, Iterable):
        raise VLError(f"a description is text, not a {type(texts).__name__}")
    out = []
    for i, t in enumerate(list(texts)):
        if not isinstance(t, str):
            raise VLError(f"text {i} is a {type(t).__name__}, not a string")
        t = clean_text(t)
        if not t:
            raise VLError('a description is empty: type a few words, e.g. "a chair with armrests"')
        if len(t) > MAX_PROMPT_CHARS:
            warnings.warn(
                PromptTruncatedWarning(f"a {len(t)}-character prompt was cut to its first {MAX_PROMPT_CHARS} characters"),
                stacklevel=3,
            )
            t = t[:MAX_PROMPT_CHARS]
        out.append(t)
    if not out:
        raise VLError("no text given")
    return out


_ANSI = re.compile(r"\x1b\[[0-9;?]*[ -/]*[@-~]|\x1b[@-_]")  # terminal colour and cursor codes
_KEEP_FORMAT = frozenset("\u200c\u200d")  # zero-width (non-)joiners shape Persian, Indic scripts and emoji


def clean_text(text: str) -> str:
    """A prompt as the encoders read it: terminal escape codes removed; control, bidi and
    other invisible format characters and lone surrogates turned into spaces; runs of
    whitespace collapsed and the ends stripped. Any script (and emoji) is kept as typed."""
    if not text.isprintable():
        text = _ANSI.sub(" ", text)
        text = "".join(
            " " if (cat := unicodedata.category(ch)) in ("Cc", "Cs") or (cat == "Cf" and ch not in _KEEP_FORMAT) else ch
            for ch in text
        )
    return " ".join(text.split())


def l2_normalise(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, np.float32)
    n = np.linalg.norm(x, axis=-1, keepdims=True)
    return (x / np.maximum(n, 1e-12)).astype(np.float32)
