"""Natural-language captions of shapes, from templates, synonyms and varied word orders.

Captions train the embedded vision-language model's text side only; the mapper never sees
them. Each generator supplies what is true of a shape (nouns, adjectives, phrases for the
parts it has and lacks); this module turns that into varied sentences.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

TEMPLATES = (
    "a {adj} {noun} with {parts}",
    "{adj} {noun} with {parts}",
    "a {noun} with {parts}",
    "{noun} with {parts}",
    "a {noun} that has {parts}",
    "a {adj} {noun}",
    "{parts} on a {adj} {noun}",
    "the {noun} has {parts}",
    "{noun}, {adj}, with {parts}",
    "a {noun} featuring {parts}",
    "this is a {adj} {noun} with {parts}",
    "an image of a {noun} with {parts}",
)
_ARTICLE = re.compile(r"\b([aA]) ([aeiou])")
_WITHOUT = re.compile(r"^without (an? )?")
MAX_PARTS_PER_CAPTION = 3
NEGATIVE_RATE = 0.3  # how often a caption also says which part the shape lacks


@dataclass
class Description:
    """What is true of one shape, in words: each list holds synonyms of one idea."""

    nouns: list[str]
    adjectives: list[list[str]] = field(default_factory=list)
    has: list[list[str]] = field(default_factory=list)  # one synonym list per present part
    lacks: list[list[str]] = field(default_factory=list)  # "no armrests", "without a drawer"


def _join(items: list[str]) -> str:
    if len(items) <= 1:
        return "".join(items)
    return ", ".join(items[:-1]) + " and " + items[-1]


def compose(desc: Description, rng: np.random.Generator, n: int) -> list[str]:
    """``n`` distinct captions (fewer if the description cannot make that many)."""
    out: list[str] = []
    seen: set[str] = set()
    for _ in range(n * 8):
        if len(out) >= n:
            break
        noun = desc.nouns[int(rng.integers(len(desc.nouns)))]
        adj = ""
        if desc.adjectives:
            pick = desc.adjectives[int(rng.integers(len(desc.adjectives)))]
            adj = pick[int(rng.integers(len(pick)))]
        parts = []
        if desc.has:
            k = int(rng.integers(1, min(MAX_PARTS_PER_CAPTION, len(desc.has)) + 1))
            for idx in rng.permutation(len(desc.has))[:k]:
                syn = desc.has[idx]
                parts.append(syn[int(rng.integers(len(syn)))])
        if desc.lacks and (not parts or rng.random() < NEGATIVE_RATE):
            syn = desc.lacks[int(rng.integers(len(desc.lacks)))]
            parts.append(syn[int(rng.integers(len(syn)))])
        template = TEMPLATES[int(rng.integers(len(TEMPLATES)))]
        if not template.startswith(("a {adj} {noun} with", "{adj} {noun} with", "a {noun} with", "{noun} with", "this is")):
            # "the chair has ... without arms" does not parse: say "no arms" there
            parts = [_WITHOUT.sub("no ", part) for part in parts]
        if "{adj}" in template and not adj:
            template = template.replace("{adj} ", "").replace(", {adj},", "")
        if "{parts}" in template and not parts:
            continue
        text = template.format(adj=adj, noun=noun, parts=_join(parts))
        text = _ARTICLE.sub(r"\1n \2", " ".join(text.split()))
        if text not in seen:
            seen.add(text)
            out.append(text)
    return out
