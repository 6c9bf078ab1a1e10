"""Chair generator: seat, back, legs or swivel base, and eight optional parts, in world 1.1
(:mod:`core.shapes.chair_parts`) or in the styled world 2.0 (:mod:`core.shapes.chair_styles`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from core.shapes.caption_templates import Description, compose
from core.shapes.chair_parts import ATTRIBUTES, CONFLICTS, HAS_WORDS, LACKS_WORDS, LEG_WORDS, PARTS, build_plain, sample_params
from core.shapes.chair_styles import STYLES, build_styled, is_styled, sample_styles, style_params, style_words, styled_lacks
from core.shapes.world import Generator, register


def build(p: Mapping, a: Mapping[str, bool]) -> list:
    """The chair's primitives; a record with style parameters is built in its styles."""
    return build_styled(p, a) if is_styled(p) else build_plain(p, a)


def captions(shape, rng: np.random.Generator, n: int) -> list[str]:
    p, a = shape.params, shape.attributes
    nouns = ["chair", "seat"]
    if a["armrests"]:
        nouns += ["armchair"]
    if a["swivel_base"]:
        nouns += ["office chair", "swivel chair", "desk chair"]
    if a["rockers"]:
        nouns += ["rocking chair", "rocker"]
    if a["back_spindles"]:
        nouns += ["windsor chair", "spindle-back chair"]
    adjectives = [["simple", "plain", "basic"]]
    if p["seat_w"] > 0.5:
        adjectives.append(["wide", "broad"])
    if p["seat_w"] < 0.45:
        adjectives.append(["narrow", "slim"])
    if p["back_tilt"] > 0.15:
        adjectives.append(["reclined", "leaning-back"])
    has = [HAS_WORDS[k] for k in ATTRIBUTES if a[k]]
    if is_styled(p):
        q = style_params(p)
        more_nouns, more_adjectives, more_has = style_words(q, a)
        nouns += more_nouns
        adjectives += more_adjectives
        has += more_has
        lacks = [styled_lacks(q, k) for k in ATTRIBUTES if not a[k]]
        return compose(Description(nouns, adjectives, has, lacks), rng, n)
    if not a["swivel_base"]:
        has.append(LEG_WORDS[p["leg_style"]])
    lacks = [LACKS_WORDS[k] for k in ATTRIBUTES if not a[k]]
    return compose(Description(nouns, adjectives, has, lacks), rng, n)


GENERATOR = register(
    Generator("chair", ATTRIBUTES, PARTS, CONFLICTS, sample_params, build, captions, sample_styles=sample_styles, styles=STYLES)
)
