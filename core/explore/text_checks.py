"""Checks of a text-mode prompt against the shape it would edit, before any slow work.

The text mode moves the shape by E_T(T') − E_T(T). Two prompts a designer types easily
do little or the wrong thing, and the app says so in one line (it still explores):

- a target that names another category ("a sports car" for a chair): the shape space only
  holds chairs, so the edit moves toward whatever a chair shares with that phrase;
- a target that asks for a part the shape already has ("a chair with armrests" for an
  armchair): there is nothing to add, so the result barely changes.

The default source T is the category's neutral phrase ("a chair"): every part named in a
longer source is pushed away too (the shape's full description as T succeeded in 0.515
of text cases against 0.84 with the neutral phrase, issue 25).
"""

from __future__ import annotations

import re
from collections.abc import Mapping

from core.shapes import CATEGORIES
from core.vl.prompts import category_prompt, phrases

# words that name each category (or a kind of it) in what people type
CATEGORY_WORDS: dict[str, tuple[str, ...]] = {
    "chair": ("chair", "chairs", "armchair", "stool", "stools", "seat", "rocker", "recliner"),
    "table": ("table", "tables", "desk", "desks", "workbench"),
    "airplane": ("airplane", "airplanes", "aeroplane", "plane", "planes", "jet", "jets", "aircraft", "airliner", "glider"),
    "car": ("car", "cars", "truck", "suv", "van", "pickup", "sedan", "hatchback", "coupe", "convertible", "vehicle"),
}
_NEGATION = re.compile(r"\b(no|without|not|lacking|minus)\s+(\w+\s+){0,2}$")


def default_source(category: str) -> str:
    """The text mode's source T when the user types none: the category's neutral phrase."""
    return category_prompt(category)


def _words(text: str) -> set[str]:
    return set(re.findall(r"[a-z]+", text.lower()))


def other_category_named(category: str, text: str) -> str | None:
    """The other category ``text`` names when it names none of ``category``'s words; else None."""
    words = _words(text)
    if words & set(CATEGORY_WORDS[category]):
        return None
    for other in CATEGORIES:
        if other != category and words & set(CATEGORY_WORDS[other]):
            return other
    return None


def _mentions(text: str, phrase: str) -> bool:
    """Whether ``phrase`` occurs in ``text`` as whole words and not right after a negation."""
    low = text.lower()
    found = re.finditer(rf"\b{re.escape(phrase.lower())}\b", low)
    return any(not _NEGATION.search(low[: m.start()]) for m in found)


def parts_asked(category: str, text: str) -> list[str]:
    """The attributes ``text`` asks for: one of their phrases said, none of their lacking ones."""
    out = []
    for attribute, (has, lacks) in phrases(category).items():
        if any(_mentions(text, p) for p in has) and not any(p.lower() in text.lower() for p in lacks):
            out.append(attribute)
    return out


def prompt_warnings(category: str, target: str, present: Mapping[str, bool]) -> list[str]:
    """One-line notes on ``target`` for a shape of ``category`` whose parts are ``present``."""
    notes = []
    other = other_category_named(category, target)
    if other is not None:
        notes.append(
            f"“{target}” names {category_prompt(other)}, but this shape is {category_prompt(category)}: "
            f"the edit can only move it toward what {category}s share with that."
        )
    had = [a for a in parts_asked(category, target) if present.get(a)]
    if had:
        names = ", ".join(a.replace("_", " ") for a in had)
        notes.append(f"The shape already has {names}: the result may change little. Say what should change instead.")
    return notes
