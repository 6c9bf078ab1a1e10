"""Sketch images from files: size read from the header first, alpha composited on white paper.

A sketch drawn in another program often has a transparent background: its strokes are in
the alpha channel and its colour channels may be all black. Such an image is laid on white
paper (out = alpha × colour + (1 − alpha) × white) before it becomes grey, so it reads as
the drawing it shows rather than as a black square.
"""

from __future__ import annotations

import os
import stat
import struct
from pathlib import Path

import cv2
import numpy as np

from core.errors import VLError

MAX_SKETCH_PX = 4096  # a sketch image's side; the engine works at 256 px
MAX_SKETCH_BYTES = 64 * 1024 * 1024
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def image_size(raw: bytes) -> tuple[int, int] | None:
    """(width, height) from a PNG or JPEG header, or None when the header does not say."""
    if raw[:8] == _PNG_SIGNATURE and len(raw) >= 24 and raw[12:16] == b"IHDR":
        return int.from_bytes(raw[16:20], "big"), int.from_bytes(raw[20:24], "big")
    if raw[:2] == b"\xff\xd8":  # JPEG: walk the markers to the first start-of-frame
        i = 2
        while i + 9 < len(raw):
            if raw[i] != 0xFF:
                return None
            marker = raw[i + 1]
            length = int.from_bytes(raw[i + 2 : i + 4], "big")
            if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):
                h, w = struct.unpack(">HH", raw[i + 5 : i + 9])
                return w, h
            i += 2 + length
    return None


def on_white(image: np.ndarray) -> np.ndarray:
    """A decoded image (grey, grey + alpha, BGR, BGRA; 8 or 16 bit) as (H, W) uint8 grey on white paper."""
    img = np.asarray(image)
    if img.dtype == np.uint16:
        img = (img / 257.0).round().astype(np.uint8)
    elif img.dtype != np.uint8:
        raise VLError(f"a sketch image must be 8 or 16 bit, got {img.dtype}")
    if img.ndim == 2:
        return img
    if img.ndim != 3 or img.shape[2] not in (1, 2, 3, 4):
        raise VLError(f"a sketch image must be grey or colour, got shape {img.shape}")
    channels = img.shape[2]
    if channels == 1:
        return img[:, :, 0].copy()
    alpha = None
    if channels in (2, 4):
        alpha = img[:, :, -1].astype(np.float32) / 255.0
        img = img[:, :, :-1]
    grey = img[:, :, 0].astype(np.float32) if img.shape[2] == 1 else cv2.cvtColor(img, cv2.COLOR_BGR2GRAY).astype(np.float32)
    if alpha is not None:
        grey = (alpha * grey + (1.0 - alpha) * 255.0).astype(np.float32)
    return np.clip(np.rint(grey), 0, 255).astype(np.uint8)


def decode_sketch(raw: bytes, name: str = "the sketch") -> np.ndarray:
    """PNG or JPEG bytes -> (H, W) uint8 on white paper; :class:`VLError` for anything else."""
    size = image_size(raw)
    if size is None:
        raise VLError(f"{name} is not a PNG or JPEG image (its header is not one): save the drawing as PNG")
    width, height = size
    if not (0 < width <= MAX_SKETCH_PX and 0 < height <= MAX_SKETCH_PX):
        raise VLError(f"{name} is {width:,}×{height:,} px; at most {MAX_SKETCH_PX} px a side is read: scale it down")
    try:
        image = cv2.imdecode(np.frombuffer(raw, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    except cv2.error:
        image = None
    if image is None:
        raise VLError(f"{name} is a damaged or truncated image: save the drawing again as PNG")
    return on_white(image)


def read_sketch_file(path: str | os.PathLike) -> np.ndarray:
    """Read a sketch file (PNG or JPEG) -> (H, W) uint8 on white paper, with a message for each fault."""
    path = Path(path)
    try:
        st = path.stat()
        if stat.S_ISDIR(st.st_mode):
            raise VLError(f"{path} is a folder, not a sketch image: give the PNG file inside it")
        if st.st_size > MAX_SKETCH_BYTES:
            raise VLError(f"{path.name} is larger than {MAX_SKETCH_BYTES >> 20} MB: a sketch is a small PNG")
        raw = path.read_bytes()
    except FileNotFoundError:
        raise VLError(f"no sketch file at {path}") from None
    except PermissionError:
        raise VLError(f"cannot read {path}: permission denied (check the file's permissions)") from None
    except OSError as exc:  # a symlink loop, a name too long, an I/O error
        raise VLError(f"cannot read the sketch {path}: {exc.strerror or exc}") from None
    return decode_sketch(raw, path.name)
