"""Table generator: top, legs or pedestal, apron, and seven optional parts.

Units are metres before normalisation; the floor is y = 0, the long side runs along x.
Legs sit where both a rectangular and a round (stadium) top cover them, so ``round_top``
changes the top alone.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from core.shapes.caption_templates import Description, compose
from core.shapes.parts import LEG_STYLES, choice, leg, stretchers, uniform
from core.shapes.primitives import Box, Capsule, Cylinder, Primitive, Slab
from core.shapes.world import Generator, register

ATTRIBUTES = ("drawer", "shelf", "stretchers", "round_top", "pedestal", "middle_legs", "tall")
PEDESTAL_FEET = 4
LEG_CLEARANCE = 0.015  # gap between a leg and the edge of a round top
DRAWER_PROUD = 0.01  # how far a drawer front stands out of the apron
DRAWER_SETBACK = 0.015  # drawer front behind the top's edge


def sample_params(rng: np.random.Generator) -> dict:
    w = uniform(rng, 0.7, 1.7)
    return {
        "top_w": w,
        "top_d": w * uniform(rng, 0.45, 1.0),
        "top_t": uniform(rng, 0.025, 0.06),
        "top_corner": uniform(rng, 0.0, 0.06),
        "h_normal": uniform(rng, 0.42, 0.76),
        "h_tall": uniform(rng, 0.98, 1.1),
        "leg_style": choice(rng, LEG_STYLES),
        "leg_t": uniform(rng, 0.02, 0.042),
        "leg_inset": uniform(rng, 0.01, 0.06),
        "apron_h": uniform(rng, 0.0, 0.11),
        "drawer_h": uniform(rng, 0.07, 0.12),
        "drawer_w": uniform(rng, 0.45, 0.75),
        "shelf_y": uniform(rng, 0.12, 0.3),
        "shelf_t": uniform(rng, 0.018, 0.03),
        "stretcher_y": uniform(rng, 0.1, 0.25),
        "stretcher_style": choice(rng, ("H", "box")),
        "column_r": uniform(rng, 0.035, 0.07),
        "base_style": choice(rng, ("disk", "feet")),
        "base_r": uniform(rng, 0.55, 0.8),
    }


def _height(p: Mapping, a: Mapping[str, bool]) -> float:
    return p["h_tall"] if a["tall"] else p["h_normal"]


def _leg_xz(p: Mapping) -> tuple[float, float]:
    """Leg centres (±x, ±z), inside both the rectangular and the stadium top."""
    w, d, t = p["top_w"], p["top_d"], p["leg_t"]
    r = min(w, d) / 2
    e = p["leg_inset"] + t
    # a corner leg at (w/2 - e, d/2 - e) must lie inside the stadium's corner circle
    e = max(e, r - (r - t - LEG_CLEARANCE) / np.sqrt(2))
    return w / 2 - e, d / 2 - e


def _stadium_edge(p: Mapping, x: float) -> float:
    """z of the front edge of the round (stadium) top at |x|; the rectangle's is d/2."""
    w, d = p["top_w"], p["top_d"]
    r = min(w, d) / 2
    cx, cz = w / 2 - r, d / 2 - r  # centre of the corner circle
    if abs(x) <= cx:
        return d / 2
    return cz + float(np.sqrt(max(r * r - (abs(x) - cx) ** 2, 0.0)))


def _legs(p: Mapping, h: float) -> list[tuple[np.ndarray, np.ndarray]]:
    x, z = _leg_xz(p)
    y_top = h - p["top_t"]
    out = []
    for sz in (1, -1):
        for sx in (-1, 1):
            out.append((np.array([sx * x, y_top, sz * z]), np.array([sx * x, 0.0, sz * z])))
    return out


def _pedestal(p: Mapping, h: float) -> list:
    r_base = p["base_r"] * min(p["top_w"], p["top_d"]) / 2
    prims: list[Primitive] = [Cylinder(np.array([0, 0.02, 0]), np.array([0, h - p["top_t"], 0]), p["column_r"], "pedestal")]
    if p["base_style"] == "disk":
        prims.append(Slab(np.array([0, 0.015, 0]), np.array([r_base, 0.015, r_base]), "pedestal", r_base))
    else:
        for k in range(PEDESTAL_FEET):
            ang = 2 * np.pi * k / PEDESTAL_FEET + np.pi / 4
            tip = np.array([r_base * np.cos(ang), 0.025, r_base * np.sin(ang)])
            prims.append(Capsule(np.array([0, 0.06, 0]), tip, 0.025, "pedestal"))
    return prims


def _apron(p: Mapping, h: float) -> list:
    x, z = _leg_xz(p)
    ah, t = p["apron_h"], 0.6 * p["leg_t"]
    y = h - p["top_t"] - ah / 2
    return [
        Box(np.array([0, y, z]), np.array([x, ah / 2, t]), "apron"),
        Box(np.array([0, y, -z]), np.array([x, ah / 2, t]), "apron"),
        Box(np.array([x, y, 0]), np.array([t, ah / 2, z]), "apron"),
        Box(np.array([-x, y, 0]), np.array([t, ah / 2, z]), "apron"),
    ]


def build(p: Mapping, a: Mapping[str, bool]) -> list:
    h = _height(p, a)
    w, d, tt = p["top_w"], p["top_d"], p["top_t"]
    corner = min(w, d) / 2 if a["round_top"] else min(p["top_corner"], w / 2, d / 2)
    prims: list[Primitive] = [Slab(np.array([0, h - tt / 2, 0]), np.array([w / 2, tt / 2, d / 2]), "top", corner)]
    x, z = _leg_xz(p)
    if a["pedestal"]:
        prims += _pedestal(p, h)
    else:
        legs = _legs(p, h)
        prims += [leg(p["leg_style"], top, foot, p["leg_t"], "leg") for top, foot in legs]
        if p["apron_h"] > 0.035:
            prims += _apron(p, h)
        if a["stretchers"]:
            prims += stretchers(legs, p["stretcher_y"] * h, 0.55 * p["leg_t"], p["stretcher_style"], "stretcher")
        if a["middle_legs"]:
            for sz in (1, -1):
                top, foot = np.array([0, h - tt, sz * z]), np.array([0, 0.0, sz * z])
                prims.append(leg(p["leg_style"], top, foot, p["leg_t"], "leg_mid"))
    if a["shelf"]:
        sy = p["shelf_y"] * h
        prims.append(
            Slab(np.array([0, sy, 0]), np.array([x + 0.6 * p["leg_t"], p["shelf_t"] / 2, z + 0.6 * p["leg_t"]]), "shelf")
        )
    if a["drawer"]:
        dh = p["drawer_h"]
        x0, x1 = 0.1 * x, 0.1 * x + p["drawer_w"] * 0.9 * x
        y = h - tt - dh / 2
        # as far forward as both tops allow (so the top's overhang does not hide it), and
        # proud of the apron, whose front face is at z + 0.6 leg_t
        front = max(z + 0.6 * p["leg_t"] + DRAWER_PROUD, _stadium_edge(p, x1) - DRAWER_SETBACK)
        depth = 0.8 * z
        prims.append(Box(np.array([(x0 + x1) / 2, y, front - depth]), np.array([(x1 - x0) / 2, dh / 2, depth]), "drawer"))
        hy = y
        prims.append(
            Capsule(
                np.array([(x0 + x1) / 2 - 0.04, hy, front + 0.02]),
                np.array([(x0 + x1) / 2 + 0.04, hy, front + 0.02]),
                0.009,
                "drawer",
            )
        )
    return prims


_TABLE_PARTS = frozenset({"top", "leg", "leg_mid", "apron", "stretcher", "pedestal", "shelf", "drawer"})
PARTS = {
    "drawer": frozenset({"drawer"}),
    "shelf": frozenset({"shelf"}),
    "stretchers": frozenset({"stretcher"}),
    "round_top": frozenset({"top"}),
    "pedestal": frozenset({"leg", "leg_mid", "apron", "stretcher", "pedestal"}),
    "middle_legs": frozenset({"leg_mid"}),
    "tall": _TABLE_PARTS,  # a bar table is the whole table made taller
}
CONFLICTS = {
    "pedestal": frozenset({"stretchers", "middle_legs"}),
    "stretchers": frozenset({"pedestal"}),
    "middle_legs": frozenset({"pedestal"}),
}

_HAS = {
    "drawer": ["a drawer", "a small drawer under the top", "one drawer"],
    "shelf": ["a lower shelf", "a shelf underneath", "a bottom shelf"],
    "stretchers": ["stretchers between the legs", "cross bars", "leg braces"],
    "round_top": ["a round top", "a rounded tabletop", "an oval top"],
    "pedestal": ["a pedestal base", "a single central column", "a pedestal"],
    "middle_legs": ["six legs", "extra legs in the middle", "middle legs"],
}
_LACKS = {
    "drawer": ["no drawer", "without a drawer", "without drawers"],
    "shelf": ["no shelf", "without a shelf", "nothing under the top"],
    "stretchers": ["no stretchers", "without stretchers", "no cross bars"],
    "round_top": ["a rectangular top", "a square-cornered top", "without a round top"],
    "pedestal": ["four legs", "without a pedestal", "no central column"],
    "middle_legs": ["only four legs", "without middle legs", "no extra legs"],
    "tall": ["a low height", "normal height", "without tall legs"],
}


def captions(shape, rng: np.random.Generator, n: int) -> list[str]:
    p, a = shape.params, shape.attributes
    nouns = ["table"]
    if a["tall"]:
        nouns += ["bar table", "high table", "counter-height table"]
    elif p["h_normal"] < 0.55:
        nouns += ["coffee table", "low table", "side table"]
    else:
        nouns += ["dining table", "desk"]
    if a["pedestal"]:
        nouns += ["pedestal table"]
    if a["round_top"]:
        nouns += ["round table"]
    adjectives = [["simple", "plain", "modern"]]
    if p["top_w"] > 1.3:
        adjectives.append(["long", "large"])
    if p["top_w"] < 0.9:
        adjectives.append(["small", "compact"])
    if p["top_t"] > 0.045:
        adjectives.append(["thick-topped", "sturdy"])
    has = [_HAS[k] for k in ATTRIBUTES if k in _HAS and a[k]]
    if not a["pedestal"]:
        has.append(
            {"square": ["square legs"], "round": ["round legs", "thin round legs"], "tapered": ["tapered legs"]}[p["leg_style"]]
        )
    lacks = [_LACKS[k] for k in ATTRIBUTES if not a[k]]
    return compose(Description(nouns, adjectives, has, lacks), rng, n)


GENERATOR = register(Generator("table", ATTRIBUTES, PARTS, CONFLICTS, sample_params, build, captions))
