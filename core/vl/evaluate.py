"""Measures of a vision-language space on held-out shapes (issue bars in brackets).

- zero-shot category from "a chair" / "a table" / "an airplane" / "a car" [≥ 0.98];
- zero-shot part presence: per attribute, sketch closer to "a chair with A" than to
  "a chair without A"; balanced accuracy on clean [≥ 0.85] and hand-drawn [≥ 0.80]
  sketches, and with paraphrased prompt pairs [≥ 0.75];
- coupling: mean cosine between E_I(sketch with A) − E_I(sketch without A) and
  E_T("… with A") − E_T("… without A") over held-out toggled pairs [≥ 0.3].

Works on any :class:`core.vl.base.VLBackend`.
"""

from __future__ import annotations

import json
from importlib.resources import files
from importlib.resources.abc import Traversable

import numpy as np

from core.shapes import CATEGORIES, attributes
from core.vl.base import VLBackend
from core.vl.data import SketchSet, VLDataConfig, test_set
from core.vl.prompts import attribute_prompt_pair, category_prompt

# held-out paraphrases for the part-presence measure; package data, so they travel in the wheel.
# Training never reads them (core.vl.prompts); tests/vl/test_embedded.py checks no training text is one.
PARAPHRASES = files("core.vl").joinpath("paraphrases.json")


def balanced_accuracy(pred: np.ndarray, truth: np.ndarray) -> float:
    pred, truth = np.asarray(pred, bool), np.asarray(truth, bool)
    rates = [float((pred[truth == v] == v).mean()) for v in (True, False) if (truth == v).any()]
    return float(np.mean(rates)) if rates else float("nan")


def part_presence(codes: np.ndarray, labels: np.ndarray, backend: VLBackend, pairs: list[tuple[str, str]]) -> float:
    """Mean balanced accuracy over prompt pairs of "closer to the with-prompt than the without-prompt"."""
    accs = []
    for pos, neg in pairs:
        t = backend.encode_texts([pos, neg])
        accs.append(balanced_accuracy(codes @ t[0] > codes @ t[1], labels))
    return float(np.mean(accs))


def evaluate(
    backend: VLBackend,
    sets: dict[str, SketchSet] | None = None,
    paraphrases: dict | None = None,
    data: VLDataConfig | None = None,
) -> dict:
    """All measures on the held-out test sets; returns a JSON-ready dict."""
    sets = sets or {c: test_set(data or VLDataConfig(), c) for c in CATEGORIES}
    cat_prompts = backend.encode_texts([category_prompt(c) for c in CATEGORIES])
    out: dict = {"per_attribute": {}, "category_accuracy": {}}
    correct, total = 0, 0
    clean_all, hand_all, para_all, coupling_all = [], [], [], []
    for c, ss in sets.items():
        base = np.flatnonzero(ss.partner < 0)
        clean = backend.encode_images(ss.clean[base])
        hand = backend.encode_images(ss.hand[base])
        pred = np.argmax(clean @ cat_prompts.T, 1)
        ok = pred == CATEGORIES.index(c)
        correct += int(ok.sum())
        total += len(ok)
        out["category_accuracy"][c] = float(ok.mean())
        pair_idx = np.flatnonzero(ss.partner >= 0)
        pair_codes = backend.encode_images(ss.clean[pair_idx]) if len(pair_idx) else np.zeros((0, backend.dim))
        row_of = {int(i): r for r, i in enumerate(pair_idx)}
        for k, a in enumerate(attributes(c)):
            labels = ss.attrs[base, k] > 0.5
            pair = [attribute_prompt_pair(c, a)]
            entry = {
                "clean": part_presence(clean, labels, backend, pair),
                "hand_drawn": part_presence(hand, labels, backend, pair),
                "with_in_test": int(labels.sum()),
                "without_in_test": int((~labels).sum()),
            }
            if paraphrases and a in paraphrases.get(c, {}):
                entry["paraphrased"] = part_presence(clean, labels, backend, [tuple(p) for p in paraphrases[c][a]])
                para_all.append(entry["paraphrased"])
            # coupling over toggled test pairs (S lacks A, partner has A)
            lacks = [i for i in pair_idx if ss.toggled[i] == k and ss.attrs[i, k] < 0.5]
            if lacks:
                t = backend.encode_texts(list(attribute_prompt_pair(c, a)))
                d_txt = t[0] - t[1]
                d_txt /= np.linalg.norm(d_txt) + 1e-12
                d_img = np.stack([pair_codes[row_of[int(ss.partner[i])]] - pair_codes[row_of[int(i)]] for i in lacks])
                d_img /= np.linalg.norm(d_img, axis=1, keepdims=True) + 1e-12
                entry["coupling"] = float((d_img @ d_txt).mean())
                entry["coupling_pairs"] = len(lacks)
                coupling_all.append(entry["coupling"])
            clean_all.append(entry["clean"])
            hand_all.append(entry["hand_drawn"])
            out["per_attribute"][f"{c}/{a}"] = entry
    out["category_accuracy"]["all"] = correct / max(total, 1)
    out["part_presence_clean"] = float(np.mean(clean_all))
    out["part_presence_hand_drawn"] = float(np.mean(hand_all))
    if para_all:
        out["part_presence_paraphrased"] = float(np.mean(para_all))
    if coupling_all:
        out["coupling_mean"] = float(np.mean(coupling_all))
        out["coupling_min"] = float(np.min(coupling_all))
    out["test_shapes"] = {c: int((ss.partner < 0).sum()) for c, ss in sets.items()}
    return out


def load_paraphrases(path: Traversable = PARAPHRASES) -> dict[str, dict[str, list[list[str]]]]:
    """Per category and attribute, (with, without) prompt pairs that no training text produces."""
    data = json.loads(path.read_text())
    return {k: v for k, v in data.items() if not k.startswith("_")}
