"""The one interface every vision-language backend offers (the paper's E_I and E_T).

Downstream code (mapper, directions, app) sees only :class:`VLBackend`: sketches and texts
in, L2-normalised float32 codes of one shared space out. Input checks live here so every
backend treats bad input the same way.
"""

from __future__ import annotations

import warnings
from abc import ABC, abstractmethod
from collections.abc import Iterable, Sequence

import numpy as np

from core.errors import VLError

MAX_PROMPT_CHARS = 2000  # longer prompts are cut before tokenising (tokens are cut again later)
INK_LEVEL = 128  # a pixel darker than this is ink
MIN_INK_PIXELS = 4  # fewer inked pixels than this: the sketch is empty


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
        arr = np.asarray(sketches.numpy() if hasattr(sketches, "numpy") and not isinstance(sketches, np.ndarray) else sketches)
        if arr.ndim == 2:
            items: Iterable = [arr]
        elif arr.ndim == 3 and arr.shape[-1] in (3, 4):
            raise VLError(f"got a colour image of shape {arr.shape}; sketches are grey (H, W) arrays")
        elif arr.ndim == 3:
            items = list(arr)
        else:
            raise VLError(f"a sketch stack must be (H, W) or (N, H, W) grey images, got shape {arr.shape}")
    else:
        items = list(sketches)
    out = []
    for i, img in enumerate(items):
        img = np.asarray(img)
        if img.ndim == 3 and img.shape[-1] in (3, 4):
            raise VLError(f"sketch {i} is a colour image of shape {img.shape}; sketches are grey (H, W) arrays")
        if img.ndim != 2:
            raise VLError(f"sketch {i} has shape {img.shape}; a sketch is a square (H, W) grey image")
        h, w = img.shape
        if h != w or h < 32:
            raise VLError(f"sketch {i} is {h}×{w} px; sketches must be square and at least 32 px")
        if img.dtype == np.uint8:
            f = img.astype(np.float32) / 255.0
        elif img.dtype == bool:
            raise VLError(f"sketch {i} is a boolean mask; give uint8 (paper 255, ink 0) or float in [0, 1]")
        elif np.issubdtype(img.dtype, np.floating):
            f = img.astype(np.float32)
            if not np.all(np.isfinite(f)):
                raise VLError(f"sketch {i} has NaN or infinite pixels")
            if f.min() < -1e-3 or f.max() > 1 + 1e-3:
                raise VLError(f"sketch {i} is float with values in [{f.min():.3g}, {f.max():.3g}]; float sketches must lie in [0, 1]")
            f = np.clip(f, 0.0, 1.0)
        else:
            raise VLError(f"sketch {i} has dtype {img.dtype}; give uint8 (paper 255, ink 0) or float in [0, 1]")
        if int((f < INK_LEVEL / 255.0).sum()) < MIN_INK_PIXELS:
            raise VLError(f"sketch {i} is empty (no strokes): draw something first")
        out.append(f)
    if not out:
        raise VLError("no sketch given")
    return out


def check_texts(texts: str | Sequence[str]) -> list[str]:
    """Validate texts: strings, not blank; very long ones are cut with a warning."""
    if isinstance(texts, str):
        texts = [texts]
    if texts is None:
        raise VLError("no text given")
    out = []
    for i, t in enumerate(list(texts)):
        if not isinstance(t, str):
            raise VLError(f"text {i} is a {type(t).__name__}, not a string")
        t = " ".join(t.split())
        if not t:
            raise VLError("a description is empty: type a few words, e.g. \"a chair with armrests\"")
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


def l2_normalise(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, np.float32)
    n = np.linalg.norm(x, axis=-1, keepdims=True)
    return (x / np.maximum(n, 1e-12)).astype(np.float32)
