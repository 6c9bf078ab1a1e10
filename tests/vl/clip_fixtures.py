"""Offline stand-ins for OpenAI CLIP: a tiny random CLIP with a real BPE tokenizer, and sketches.

``make_tiny_clip(folder)`` writes what ``huggingface-cli download openai/clip-vit-base-patch32``
would, at toy size: ``config.json`` + ``model.safetensors`` (a randomly initialised CLIPModel,
hidden 32, 2 layers, 2 heads, 64 px images in 32 px patches, projection_dim 16),
``vocab.json`` + ``merges.txt`` in CLIP's own format (byte-to-unicode alphabet, each symbol
also with ``</w>``, merges spelling out a few English words, then ``<|startoftext|>`` and
``<|endoftext|>``), the tokenizer files transformers writes from them, and
``preprocessor_config.json`` (CLIP's mean/std, resize and crop to 64 px).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

PROJECTION_DIM = 16
IMAGE_SIZE = 64
WORDS = (
    "a", "chair", "with", "armrests", "without", "table", "four", "legs", "round", "square", "the",
    "of", "photo", "sketch", "sofa", "lamp", "tall", "short", "back", "seat", "airplane", "car", "wings",
)  # fmt: skip


def bytes_to_unicode() -> dict[int, str]:
    """CLIP's (and GPT-2's) map from bytes to printable unicode characters."""
    bs = list(range(ord("!"), ord("~") + 1)) + list(range(ord("¡"), ord("¬") + 1)) + list(range(ord("®"), ord("ÿ") + 1))
    cs = bs[:]
    n = 0
    for b in range(256):
        if b not in bs:
            bs.append(b)
            cs.append(256 + n)
            n += 1
    return dict(zip(bs, (chr(c) for c in cs), strict=True))


def write_clip_vocab(folder: Path, words=WORDS) -> int:
    """Write vocab.json and merges.txt in CLIP's layout; return the vocabulary size."""
    alphabet = list(bytes_to_unicode().values())
    vocab = alphabet + [c + "</w>" for c in alphabet]
    merges: list[tuple[str, str]] = []
    for w in words:  # spell each word left to right: "c h", "ch a", ..., "chai r</w>"
        syms = [*w[:-1], w[-1] + "</w>"]
        while len(syms) > 1:
            m = (syms[0], syms[1])
            if m not in merges:
                merges.append(m)
                vocab.append(m[0] + m[1])
            syms = [m[0] + m[1], *syms[2:]]
    vocab += ["<|startoftext|>", "<|endoftext|>"]
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "vocab.json").write_text(json.dumps({t: i for i, t in enumerate(vocab)}, ensure_ascii=False), encoding="utf-8")
    (folder / "merges.txt").write_text("#version: 0.2\n" + "".join(f"{a} {b}\n" for a, b in merges), encoding="utf-8")
    return len(vocab)


def make_tiny_clip(folder: Path, seed: int = 0, *, max_shard_size: str | None = None) -> Path:
    """Save a tiny random CLIP (weights fixed by ``seed``) with its tokenizer and image processor."""
    import torch
    import transformers
    from transformers import CLIPConfig, CLIPModel, CLIPTokenizer

    folder = Path(folder)
    write_clip_vocab(folder)
    tokenizer = CLIPTokenizer.from_pretrained(str(folder), local_files_only=True, model_max_length=77)
    config = CLIPConfig(
        text_config={
            "hidden_size": 32,
            "intermediate_size": 64,
            "num_hidden_layers": 2,
            "num_attention_heads": 2,
            "vocab_size": len(tokenizer),
            "max_position_embeddings": 77,
            "bos_token_id": tokenizer.bos_token_id,
            "eos_token_id": tokenizer.eos_token_id,
            "pad_token_id": tokenizer.pad_token_id,
        },
        vision_config={
            "hidden_size": 32,
            "intermediate_size": 64,
            "num_hidden_layers": 2,
            "num_attention_heads": 2,
            "image_size": IMAGE_SIZE,
            "patch_size": 32,
        },
        projection_dim=PROJECTION_DIM,
    )
    torch.manual_seed(seed)
    model = CLIPModel(config).eval()
    kw = {"max_shard_size": max_shard_size} if max_shard_size else {}
    transformers.utils.logging.disable_progress_bar()
    try:
        model.save_pretrained(str(folder), **kw)  # safetensors: the default since transformers 4.35
    finally:
        transformers.utils.logging.enable_progress_bar()
    tokenizer.save_pretrained(str(folder))
    processor_cls = getattr(transformers, "CLIPImageProcessorPil", None) or transformers.CLIPImageProcessor
    processor = processor_cls(size={"shortest_edge": IMAGE_SIZE}, crop_size={"height": IMAGE_SIZE, "width": IMAGE_SIZE})
    processor.save_pretrained(str(folder))
    return folder


def sketch(kind: int = 0, size: int = 256) -> np.ndarray:
    """A (size, size) uint8 line drawing, paper 255, ink 0: kind 0 a chair, 1 a table, 2 a lamp."""
    import cv2

    img = np.full((256, 256), 255, np.uint8)
    if kind == 0:  # chair: back, seat, two legs, an armrest
        cv2.rectangle(img, (80, 40), (170, 130), 0, 3)
        cv2.line(img, (70, 150), (190, 150), 0, 3)
        cv2.line(img, (80, 150), (80, 230), 0, 3)
        cv2.line(img, (180, 150), (180, 230), 0, 3)
        cv2.line(img, (60, 110), (80, 110), 0, 3)
    elif kind == 1:  # table: top and four legs
        cv2.line(img, (30, 100), (226, 100), 0, 4)
        for x in (40, 90, 166, 216):
            cv2.line(img, (x, 100), (x, 220), 0, 3)
    else:  # lamp: shade, stem, base
        cv2.line(img, (90, 90), (166, 90), 0, 3)
        cv2.line(img, (90, 90), (110, 40), 0, 3)
        cv2.line(img, (166, 90), (146, 40), 0, 3)
        cv2.line(img, (128, 90), (128, 210), 0, 3)
        cv2.ellipse(img, (128, 215), (40, 10), 0, 0, 360, 0, 3)
    if size != 256:
        img = cv2.resize(img, (size, size), interpolation=cv2.INTER_AREA)
    return img
