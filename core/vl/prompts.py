"""Prompts that speak of categories and attributes, from the shape world's own phrase tables.

- :func:`category_prompt`: "a chair", "an airplane"... for zero-shot category;
- :func:`attribute_prompt_pair`: the canonical (with, without) pair of an attribute, e.g.
  ("a chair with armrests", "a chair without armrests"): the default text pair of the
  text-guided mode and the prompts of the zero-shot part-presence measure;
- :func:`training_prompt_pairs`: many phrasings of the same pair, built from the
  generators' synonym tables, for the embedded model's attribute loss.

Paraphrases no template produces live in ``core/vl/paraphrases.json`` (read by
:func:`core.vl.evaluate.load_paraphrases`, for the evaluation only); training never reads that file.
"""

from __future__ import annotations

import importlib
import re
from functools import cache

from core.errors import VLError
from core.shapes import CATEGORIES, attributes

NOUNS = {"chair": "chair", "table": "table", "airplane": "airplane", "car": "car"}
# attributes that the generators say with a noun or adjective instead of a part phrase
_EXTRA_HAS = {("table", "tall"): ["tall legs", "a high top", "bar height"]}
_ARTICLE = re.compile(r"\b([aA]) ([aeiou])")


def _a(text: str) -> str:
    return _ARTICLE.sub(r"\1n \2", text)


def category_prompt(category: str) -> str:
    if category not in NOUNS:
        raise VLError(f"unknown category {category!r}: choose one of {', '.join(CATEGORIES)}")
    return _a(f"a {NOUNS[category]}")


@cache
def phrases(category: str) -> dict[str, tuple[tuple[str, ...], tuple[str, ...]]]:
    """{attribute: (phrases for having it, phrases for lacking it)} of a category."""
    if category not in NOUNS:
        raise VLError(f"unknown category {category!r}: choose one of {', '.join(CATEGORIES)}")
    module = importlib.import_module(f"core.shapes.{category}")
    has, lacks = dict(module.HAS_WORDS), dict(module.LACKS_WORDS)  # every generator module names its part phrases so
    out = {}
    for attr in attributes(category):
        pos = list(has.get(attr, [])) + list(_EXTRA_HAS.get((category, attr), []))
        neg = list(lacks.get(attr, []))
        if not pos or not neg:
            raise VLError(f"no phrases for the attribute {attr!r} of {category}")
        out[attr] = (tuple(pos), tuple(neg))
    return out


def _check(category: str, attribute: str) -> None:
    table = phrases(category)
    if attribute not in table:
        raise VLError(f"{category} has no attribute {attribute!r}: choose one of {', '.join(table)}")


def attribute_prompt_pair(category: str, attribute: str) -> tuple[str, str]:
    """The canonical ("a chair with armrests", "a chair without armrests") pair."""
    _check(category, attribute)
    pos = phrases(category)[attribute][0][0]
    noun = NOUNS[category]
    return _a(f"a {noun} with {pos}"), _a(f"a {noun} without {pos}")


def _with_phrase(noun: str, phrase: str) -> str:
    if phrase.startswith("without "):
        return _a(f"a {noun} {phrase}")
    return _a(f"a {noun} with {phrase}")


def training_prompt_pairs(category: str, attribute: str) -> tuple[list[str], list[str]]:
    """(prompts saying the shape has the attribute, prompts saying it lacks it)."""
    _check(category, attribute)
    pos_phr, neg_phr = phrases(category)[attribute]
    noun = NOUNS[category]
    pos = [_with_phrase(noun, p) for p in pos_phr] + [_a(f"{p} on a {noun}") for p in pos_phr[:1]]
    neg = [_with_phrase(noun, p) for p in neg_phr] + [_a(f"a {noun} without {p}") for p in pos_phr[:2]]
    return sorted(set(pos)), sorted(set(neg))


def describe_attributes(category: str, present: dict[str, bool], *, max_parts: int = 3) -> str:
    """A plain description of a shape from its attributes, e.g. "a chair with armrests and a tall back".

    Used as the input description T of the text-guided mode when the user gives only T'.
    """
    table = phrases(category)
    noun = NOUNS[category]
    parts = [table[a][0][0] for a in table if present.get(a)]
    parts = parts[:max_parts]
    if not parts:
        return category_prompt(category)
    joined = parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " and " + parts[-1]
    return _a(f"a {noun} with {joined}")
