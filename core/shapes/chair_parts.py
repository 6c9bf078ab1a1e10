"""The chair of shape world 1.1: its attributes, parameters, part builders and part words.

Units are metres before normalisation; the floor is y = 0, the seat's front faces +z. The styled
world (2.0) builds on these in :mod:`core.shapes.chair_styles`; :mod:`core.shapes.chair` puts
the two together and registers the generator.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from core.shapes.parts import LEG_STYLES, arc_chain, bar, choice, leg, stretchers, uniform
from core.shapes.primitives import Box, Capsule, Cylinder, Primitive, Slab, rotation

ATTRIBUTES = (
    "armrests",
    "stretchers",
    "back_spindles",
    "back_hole",
    "swivel_base",
    "cushion",
    "tall_back",
    "rockers",
)
SWIVEL_ARMS = 5
ROCKER_SEGMENTS = 10


def sample_params(rng: np.random.Generator) -> dict:
    return {
        "seat_w": uniform(rng, 0.40, 0.56),
        "seat_d": uniform(rng, 0.38, 0.52),
        "seat_h": uniform(rng, 0.40, 0.48),
        "seat_t": uniform(rng, 0.035, 0.07),
        "seat_corner": uniform(rng, 0.0, 0.08),
        "leg_style": choice(rng, LEG_STYLES),
        "leg_t": uniform(rng, 0.016, 0.03),
        "leg_inset": uniform(rng, 0.005, 0.035),
        "leg_splay": uniform(rng, 0.0, 0.05),
        "back_h": uniform(rng, 0.26, 0.36),
        "tall_extra": uniform(rng, 0.24, 0.36),
        "back_t": uniform(rng, 0.022, 0.04),
        "back_tilt": uniform(rng, 0.0, 0.22),
        "frame_t": uniform(rng, 0.018, 0.03),
        "n_spindles": int(rng.integers(3, 8)),
        "hole_w": uniform(rng, 0.45, 0.7),
        "hole_h": uniform(rng, 0.3, 0.5),
        "arm_h": uniform(rng, 0.17, 0.25),
        "arm_t": uniform(rng, 0.018, 0.032),
        "arm_style": choice(rng, ("bar", "panel")),
        "cushion_t": uniform(rng, 0.04, 0.08),
        "stretcher_h": uniform(rng, 0.08, 0.2),
        "stretcher_style": choice(rng, ("H", "box")),
        "rocker_ext": uniform(rng, 0.1, 0.2),
        "rocker_dip": uniform(rng, 0.03, 0.06),
        "swivel_r": uniform(rng, 0.24, 0.32),
        "column_r": uniform(rng, 0.02, 0.035),
    }


def plain_legs(p: Mapping) -> list[tuple[np.ndarray, np.ndarray]]:
    """(top, foot) of the four legs: front-left, front-right, back-left, back-right."""
    x = p["seat_w"] / 2 - p["leg_inset"] - p["leg_t"]
    z = p["seat_d"] / 2 - p["leg_inset"] - p["leg_t"]
    y_top = p["seat_h"] - p["seat_t"] / 2
    splay = p["leg_splay"] if p["leg_style"] != "square" else 0.0
    out = []
    for sz in (1, -1):
        for sx in (-1, 1):
            top = np.array([sx * x, y_top, sz * z])
            foot = np.array([sx * (x + splay), 0.0, sz * (z + splay)])
            out.append((top, foot))
    return out


def plain_back(p: Mapping, a: Mapping[str, bool]) -> list:
    w, d = p["seat_w"], p["seat_d"]
    height = p["back_h"] + (p["tall_extra"] if a["tall_back"] else 0.0)
    t, f = p["back_t"], p["frame_t"]
    pivot = np.array([0.0, p["seat_h"], -d / 2 + t])
    rot = rotation(pitch=-p["back_tilt"])  # top leans back, towards -z

    def panel(x0, x1, y0, y1, thick=t):
        center = pivot + rot @ np.array([(x0 + x1) / 2, (y0 + y1) / 2, 0.0])
        return Box(center, np.array([(x1 - x0) / 2, (y1 - y0) / 2, thick]), "back", rot)

    half = w / 2
    if a["back_spindles"]:
        rail = max(0.12 * height, 0.035)
        prims = [
            panel(-half, -half + 2 * f, 0.0, height),
            panel(half - 2 * f, half, 0.0, height),
            panel(-half, half, height - rail, height),
            panel(-half, half, 0.0, 0.03),
        ]
        n = p["n_spindles"]
        xs = np.linspace(-half + 2 * f, half - 2 * f, n + 2)[1:-1]
        for x in xs:
            a_pt = pivot + rot @ np.array([x, 0.0, 0.0])
            b_pt = pivot + rot @ np.array([x, height - rail / 2, 0.0])
            prims.append(bar(a_pt, b_pt, 0.6 * f, "back"))
        return prims
    if a["back_hole"]:
        hw = p["hole_w"] * w / 2
        y0 = height * (0.5 - p["hole_h"] / 2) + 0.04
        y1 = y0 + p["hole_h"] * height
        return [
            panel(-half, -hw, 0.0, height),
            panel(hw, half, 0.0, height),
            panel(-hw, hw, y1, height),
            panel(-hw, hw, 0.0, y0),
        ]
    return [panel(-half, half, 0.0, height)]


def plain_armrests(p: Mapping) -> list:
    w, d = p["seat_w"], p["seat_d"]
    at, y = p["arm_t"], p["seat_h"] + p["arm_h"]
    prims: list[Primitive] = []
    for sx in (-1, 1):
        x = sx * (w / 2 - at)
        if p["arm_style"] == "panel":
            prims.append(
                Box(
                    np.array([x, p["seat_h"] + p["arm_h"] / 2, 0.0]),
                    np.array([at, p["arm_h"] / 2 + at, d / 2 - 0.02]),
                    "armrest",
                )
            )
        else:
            prims.append(Box(np.array([x, y, -0.02]), np.array([1.3 * at, 0.7 * at, d / 2]), "armrest"))
            post_z = d / 2 - 0.06
            prims.append(Cylinder(np.array([x, p["seat_h"] - 0.01, post_z]), np.array([x, y, post_z]), 0.8 * at, "armrest"))
    return prims


def swivel(p: Mapping) -> list:
    hub_y, foot_y, caster_r = 0.1, 0.06, 0.03
    prims = [
        Cylinder(np.array([0, hub_y, 0]), np.array([0, p["seat_h"] - p["seat_t"] / 2, 0]), p["column_r"], "base"),
        Box(np.array([0, p["seat_h"] - p["seat_t"] - 0.02, 0]), np.array([0.09, 0.02, 0.09]), "base"),
    ]
    for k in range(SWIVEL_ARMS):
        ang = 2 * np.pi * k / SWIVEL_ARMS + np.pi / 2
        tip = np.array([p["swivel_r"] * np.cos(ang), foot_y, p["swivel_r"] * np.sin(ang)])
        prims.append(Capsule(np.array([0, hub_y, 0]), tip, 0.022, "base"))
        prims.append(Capsule(tip - [0, foot_y - caster_r, 0], tip - [0, foot_y - caster_r, 0], caster_r, "base"))
    return prims


def plain_rockers(p: Mapping) -> list:
    prims = []
    legs = plain_legs(p)
    radius = 0.6 * p["leg_t"] + 0.008
    for front, _back in ((legs[0], legs[2]), (legs[1], legs[3])):
        x = front[1][0]
        zf = front[1][2]
        k = p["rocker_dip"] / zf**2
        zs = np.linspace(-(zf + p["rocker_ext"]), zf + p["rocker_ext"], ROCKER_SEGMENTS + 1)
        ys = k * (zs**2 - zf**2) - radius
        prims.extend(arc_chain(np.column_stack([np.full_like(zs, x), ys, zs]), radius, "rocker"))
    return prims


def build_plain(p: Mapping, a: Mapping[str, bool]) -> list:
    """The chair of world 1.1: seat, back, legs or a swivel base, and its parts."""
    w, d = p["seat_w"], p["seat_d"]
    corner = min(p["seat_corner"], w / 2, d / 2)
    prims: list[Primitive] = [
        Slab(np.array([0, p["seat_h"] - p["seat_t"] / 2, 0]), np.array([w / 2, p["seat_t"] / 2, d / 2]), "seat", corner)
    ]
    prims += plain_back(p, a)
    if a["swivel_base"]:
        prims += swivel(p)
    else:
        legs = plain_legs(p)
        prims += [leg(p["leg_style"], top, foot, p["leg_t"], "leg") for top, foot in legs]
        if a["stretchers"]:
            prims += stretchers(legs, p["stretcher_h"], 0.55 * p["leg_t"], p["stretcher_style"], "stretcher")
        if a["rockers"]:
            prims += plain_rockers(p)
    if a["armrests"]:
        prims += plain_armrests(p)
    if a["cushion"]:
        ct = p["cushion_t"]
        prims.append(
            Box(
                np.array([0, p["seat_h"] + ct / 2 - 0.01, 0.005]),
                np.array([w / 2 - 0.015, ct / 2, d / 2 - 0.01]),
                "cushion",
                rounding=0.45 * ct,
            )
        )
    return prims


PARTS = {
    "armrests": frozenset({"armrest"}),
    "stretchers": frozenset({"stretcher"}),
    "back_spindles": frozenset({"back"}),
    "back_hole": frozenset({"back"}),
    "swivel_base": frozenset({"leg", "base", "stretcher", "rocker"}),
    "cushion": frozenset({"cushion"}),
    "tall_back": frozenset({"back"}),
    "rockers": frozenset({"rocker"}),
}
CONFLICTS = {
    "swivel_base": frozenset({"rockers", "stretchers"}),
    "rockers": frozenset({"swivel_base"}),
    "stretchers": frozenset({"swivel_base"}),
    "back_spindles": frozenset({"back_hole"}),
    "back_hole": frozenset({"back_spindles"}),
}

HAS_WORDS = {
    "armrests": ["armrests", "arm rests", "two armrests", "arms"],
    "stretchers": ["stretchers between the legs", "cross bars between the legs", "leg stretchers", "rungs"],
    "back_spindles": ["a spindle back", "vertical bars in the back", "slats in the backrest", "a back made of spindles"],
    "back_hole": ["a hole in the back", "an opening in the backrest", "a cut-out back"],
    "swivel_base": ["a swivel base", "a five-star base with casters", "wheels", "a star base"],
    "cushion": ["a cushion", "a padded seat", "a seat cushion", "an upholstered seat"],
    "tall_back": ["a tall back", "a high backrest", "a tall backrest"],
    "rockers": ["rockers", "curved runners", "rocking legs"],
}
LACKS_WORDS = {
    "armrests": ["no armrests", "without armrests", "without arms"],
    "stretchers": ["no stretchers", "without stretchers", "no rungs between the legs"],
    "back_spindles": ["a solid back", "without spindles", "no slats in the back"],
    "back_hole": ["a back without a hole", "no opening in the backrest", "without a hole in the back"],
    "swivel_base": ["four legs", "without a swivel base", "no wheels"],
    "cushion": ["no cushion", "without a cushion", "a hard seat"],
    "tall_back": ["a low back", "a short backrest", "without a tall back"],
    "rockers": ["no rockers", "without rockers", "legs standing on the floor"],
}


LEG_WORDS = {
    "square": ["square legs", "four square legs"],
    "round": ["round legs", "four thin legs"],
    "tapered": ["tapered legs", "slender tapered legs"],
    "turned": ["turned legs", "lathe-turned legs", "legs with turned beads"],
    "cabriole": ["cabriole legs", "curved cabriole legs", "s-shaped legs"],
    "splayed": ["splayed legs", "legs splayed outwards", "angled legs"],
}
