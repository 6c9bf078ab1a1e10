"""Airplane generator: fuselage, wings, tail, and seven optional parts.

Units are fuselage lengths before normalisation; the nose points to +z, the span runs
along x, y is up.

Styles (the styled world, :data:`STYLES`): ``fuselage`` is the 1.1 "airliner" tube, a
slender "fighter" (long pointed nose, bubble canopy, jet-pipe tail, short wings) or a
short "light" aircraft (Cessna-like: a fat cabin under the wing, an engine cowl, a thin
tail boom, long wings, struts under a high wing); ``planform`` is the 1.1 "straight"
two-panel wing, a "tapered" trapezoid (straight quarter-chord line) or a "delta"
triangle. ``wing_shift`` (fore and aft) and ``wing_level`` (how far off the fuselage's
centre line, low or high) place the wing. ``swept_wings`` sweeps whatever planform is
there, and every attribute toggles on every style.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from core.shapes.caption_templates import Description, compose
from core.shapes.parts import uniform
from core.shapes.primitives import Box, Capsule, Cylinder, Primitive, Prism, RoundCone, rotation, side_prism
from core.shapes.world import Generator, register

ATTRIBUTES = ("engines", "propeller", "t_tail", "swept_wings", "winglets", "twin_tail", "high_wing")
PROP_BLADES = 3
TIP_THICKNESS = 0.7  # outer wing panel thickness / root panel thickness

# --- the styled world ---------------------------------------------------------------------
FUSELAGES = ("airliner", "fighter", "light")  # "airliner" is the 1.1 tube
PLANFORMS = ("straight", "tapered", "delta")  # "straight" is the 1.1 two-panel wing
STYLES = {"fuselage": FUSELAGES, "planform": PLANFORMS}
FUSELAGE_RATES = (0.4, 0.3, 0.3)
# planforms follow the fuselage the way real aircraft do: fighters are often deltas,
# light aircraft keep straight wings; the 1.1 look (airliner, straight) stays about 26%
PLANFORM_RATES = {"airliner": (0.65, 0.3, 0.05), "fighter": (0.15, 0.35, 0.5), "light": (0.55, 0.35, 0.1)}
WING_SHIFT = 0.04  # wing_shift is drawn in [-this, this] (fuselage lengths, + is forward)
# per fuselage: (span, chord) times the drawn ones, and how far forward the wing sits.
# A Cessna's span is 1.3 fuselage lengths and its wing sits over the cabin, well forward;
# a fighter's wing is short and aft.
WING_SCALE = {"airliner": (1.0, 1.0), "fighter": (0.7, 1.1), "light": (1.25, 1.1)}
WING_FORWARD = {"airliner": 0.0, "fighter": -0.06, "light": 0.14}
# wing root height / fuselage radius, low and high, from wing_level 0 (near the centre
# line) to 1 (at the skin); the 1.1 world's are -0.55 and 0.75. A light aircraft's high
# wing sits on its cabin roof.
LOW_WING = (0.3, 0.8)
HIGH_WING = {"airliner": (0.55, 0.9), "fighter": (0.55, 0.9), "light": (1.08, 1.16)}
TAPER_ROOT = 1.25  # tapered planform: root chord / chord (the same area as the straight wing)
TAPER_TIP = 0.65  # its tip chord / root chord, times the drawn taper
DELTA_SPAN = 0.8  # delta planform: span / the straight wing's
DELTA_ROOT = 2.8  # its root chord / chord
DELTA_TIP = 0.16  # its (clipped) tip chord / root chord
DELTA_AFT = 0.04  # its root chord's centre behind the straight wing's (the chord is long)
FIGHTER_RADIUS = 0.8  # fighter fuselage radius / the drawn one
FIGHTER_NOSE = 2.2  # its nose cone length / the drawn nose length
FIGHTER_EXHAUST = 0.6  # its jet pipe's radius / its fuselage radius
LIGHT_CABIN = 1.5  # light aircraft cabin radius / the drawn fuselage radius
LIGHT_BOOM = 0.28  # its tail boom's end radius / the drawn fuselage radius
LIGHT_ROOF = 1.2  # its cabin roof's height above the centre line / the cabin radius (the floor's is 1)
LIGHT_CABIN_LEN = 0.28  # its cabin's length (fuselage lengths)
LIGHT_SCREEN = 0.09  # how far its windscreen leans back, base to roof (fuselage lengths)
STRUT_ALONG = 0.45  # where a light aircraft's wing strut meets the wing (of the half span)


def sample_params(rng: np.random.Generator) -> dict:
    return {
        "fus_r": uniform(rng, 0.04, 0.065),
        "nose": uniform(rng, 0.08, 0.14),
        "tail_up": uniform(rng, 0.3, 0.9),
        "span": uniform(rng, 0.8, 1.15),
        "chord": uniform(rng, 0.11, 0.18),
        "taper": uniform(rng, 0.45, 0.85),
        "wing_t": uniform(rng, 0.012, 0.022),
        "wing_z": uniform(rng, -0.04, 0.08),
        "dihedral": uniform(rng, 0.0, 0.09),
        "sweep": uniform(rng, 0.42, 0.62),
        "straight_sweep": uniform(rng, 0.0, 0.06),
        "n_engines": int(rng.choice([2, 4])),
        "engine_r": uniform(rng, 0.022, 0.035),
        "engine_l": uniform(rng, 0.1, 0.16),
        "hstab_span": uniform(rng, 0.26, 0.4),
        "hstab_chord": uniform(rng, 0.07, 0.1),
        "fin_h": uniform(rng, 0.12, 0.19),
        "fin_chord": uniform(rng, 0.09, 0.14),
        "winglet_h": uniform(rng, 0.05, 0.08),
        "prop_r": uniform(rng, 0.07, 0.11),
    }


def sample_styles(rng: np.random.Generator) -> dict:
    """The styled world's draw: a fuselage, a planform that suits it, and the wing's place."""
    fuselage = FUSELAGES[int(rng.choice(len(FUSELAGES), p=FUSELAGE_RATES))]
    planform = PLANFORMS[int(rng.choice(len(PLANFORMS), p=PLANFORM_RATES[fuselage]))]
    return {
        "fuselage": fuselage,
        "planform": planform,
        "wing_shift": uniform(rng, -WING_SHIFT, WING_SHIFT),
        "wing_level": uniform(rng, 0.0, 1.0),
    }


def _fuselage_radius(p: Mapping) -> float:
    """The fuselage's radius where the wing meets it (a light aircraft's cabin)."""
    style = p.get("fuselage", "airliner")
    if style == "fighter":
        return FIGHTER_RADIUS * p["fus_r"]
    if style == "light":
        return LIGHT_CABIN * p["fus_r"]
    return p["fus_r"]


def _wing_z(p: Mapping) -> float:
    """Where the wing's root chord is centred along the fuselage."""
    if not any(k in p for k in ("fuselage", "planform", "wing_shift")):
        return p["wing_z"]  # the 1.1 world
    z = p["wing_z"] + p.get("wing_shift", 0.0) + WING_FORWARD[p.get("fuselage", "airliner")]
    return z - DELTA_AFT if p.get("planform") == "delta" else z


def _wing_frame(p: Mapping, a: Mapping[str, bool], side: int):
    """Root point and rotation of one wing (side = +1 right, -1 left)."""
    r = _fuselage_radius(p)
    level = p.get("wing_level")
    if level is None:  # the 1.1 world
        y = 0.75 * r if a["high_wing"] else -0.55 * r
    elif a["high_wing"]:
        lo, hi = HIGH_WING[p.get("fuselage", "airliner")]
        y = (lo + level * (hi - lo)) * r
    else:
        y = -(LOW_WING[0] + level * (LOW_WING[1] - LOW_WING[0])) * r
    root = np.array([0.0, y, _wing_z(p)])
    sweep = p["sweep"] if a["swept_wings"] else p["straight_sweep"]
    rot = rotation(yaw=side * sweep, roll=side * p["dihedral"])
    return root, rot


def _span_chord(p: Mapping) -> tuple[float, float]:
    """The wing's span and (straight wing) chord: the drawn ones, scaled by the styles."""
    if "fuselage" not in p and "planform" not in p:
        return p["span"], p["chord"]  # the 1.1 world
    span_k, chord_k = WING_SCALE[p.get("fuselage", "airliner")]
    if p.get("planform") == "delta":
        span_k *= DELTA_SPAN
    return p["span"] * span_k, p["chord"] * chord_k


def _planform(p: Mapping) -> tuple[float, float, float]:
    """(root chord, tip chord, tip chord's centre ahead of the root's) of a one-piece planform."""
    _, chord = _span_chord(p)
    if p.get("planform") == "delta":
        root = DELTA_ROOT * chord
        tip = DELTA_TIP * root
        return root, tip, (tip - root) / 2  # the trailing edge runs straight out
    root = TAPER_ROOT * chord
    tip = TAPER_TIP * p["taper"] * root
    return root, tip, (root - tip) / 4  # the quarter-chord line runs straight out


def _chord_at(p: Mapping, along: float) -> tuple[float, float]:
    """(chord, its centre ahead of the root's) at ``along`` of the half span: engines hang there."""
    _, chord = _span_chord(p)
    if p.get("planform", "straight") == "straight":
        return chord, 0.0  # the 1.1 world hangs engines off the root panel's chord
    root, tip, tip_center = _planform(p)
    return root + along * (tip - root), along * tip_center


def _winglet_place(p: Mapping) -> tuple[float, float]:
    """(centre ahead of the root chord's, half chord) of a winglet: at the tip, a little aft."""
    _, chord = _span_chord(p)
    if p.get("planform", "straight") == "straight":
        return -0.2 * chord * p["taper"], 0.3 * chord * p["taper"]
    _, tip, tip_center = _planform(p)
    return tip_center - 0.2 * tip, 0.3 * tip


def _wing_point(p, a, side, along: float, chord_off: float = 0.0, up: float = 0.0):
    """A point on a wing: ``along`` in [0, 1] of the half span, offsets in local frame."""
    root, rot = _wing_frame(p, a, side)
    return root + rot @ np.array([side * along * _span_chord(p)[0] / 2, up, chord_off])


def _wings(p, a) -> list:
    prims: list[Primitive] = []
    span, chord = _span_chord(p)
    half = span / 2
    planform = p.get("planform", "straight")
    for side in (1, -1):
        root, rot = _wing_frame(p, a, side)
        if planform != "straight":
            # one slab whose outline is the planform: root chord at the centre line, tip chord
            # at the half span (local x), both as long as _planform says
            c_root, c_tip, tip_center = _planform(p)
            outline = np.array(
                [
                    [0.0, c_root / 2],
                    [side * half, tip_center + c_tip / 2],
                    [side * half, tip_center - c_tip / 2],
                    [0.0, -c_root / 2],
                ]
            )
            t = p["wing_t"]
            prims.append(Prism(root, outline, t / 2, "wing", rot, 0.3 * t))
            continue
        # two boxes per side give a tapered planform: a root panel and a narrower outer panel
        # the outer panel is thinner too, as real wings are, so the two never share a face
        panels = (((0.0, 0.55), chord, 1.0), ((0.5, 1.0), chord * p["taper"], TIP_THICKNESS))
        for (a0, a1), c, thick in panels:
            center = root + rot @ np.array([side * (a0 + a1) / 2 * half, 0.0, 0.0])
            t = thick * p["wing_t"]
            prims.append(Box(center, np.array([(a1 - a0) / 2 * half, t / 2, c / 2]), "wing", rot, 0.3 * t))
    if p.get("fuselage") == "light" and a["high_wing"]:
        # a Cessna's high wing rests on a strut from the cabin floor to mid span, each side;
        # the strut follows the wing (sweep, height), so it is part of the wing
        rc = _fuselage_radius(p)
        for side in (1, -1):
            foot = np.array([side * 0.7 * rc, -0.6 * rc, _wing_z(p)])
            top = _wing_point(p, a, side, STRUT_ALONG, up=-p["wing_t"] / 2)
            prims.append(Capsule(foot, top, 0.35 * p["wing_t"], "wing"))
    return prims


def _fuselage(p: Mapping) -> tuple[list[Primitive], np.ndarray, float]:
    """The fuselage's primitives, the tail tip (the fin stands on it) and the nose tip's height."""
    r = p["fus_r"]
    style = p.get("fuselage", "airliner")
    if style == "fighter":
        rf = FIGHTER_RADIUS * r
        nose_z, tail_z = 0.5 - FIGHTER_NOSE * p["nose"], -0.3
        exhaust = FIGHTER_EXHAUST * rf
        tail_tip = np.array([0.0, 0.3 * p["tail_up"] * rf, -0.5 + exhaust])
        tip_y = -0.05 * rf
        prims: list[Primitive] = [
            Capsule(np.array([0, 0, tail_z]), np.array([0, 0, nose_z]), rf, "fuselage"),
            # a long needle nose, a bubble canopy just behind it, a jet pipe at the tail
            RoundCone(np.array([0, 0, nose_z]), np.array([0, tip_y, 0.5 - 0.08 * rf]), rf, 0.08 * rf, "fuselage"),
            Capsule(np.array([0, 0.75 * rf, nose_z - 0.03]), np.array([0, 0.75 * rf, nose_z - 0.13]), 0.65 * rf, "fuselage"),
            RoundCone(np.array([0, 0, tail_z]), tail_tip, rf, exhaust, "fuselage"),
        ]
        return prims, tail_tip, tip_y
    if style == "light":
        rc = LIGHT_CABIN * r
        zc = _wing_z(p)  # the cabin sits under the wing
        front, back = zc + LIGHT_CABIN_LEN / 2, zc - LIGHT_CABIN_LEN / 2
        tip_y = -0.2 * rc
        # a deep, flat-sided cabin drawn from the side: floor, raked windscreen, a flat roof
        # that carries a high wing; the cowl runs from its front down to the propeller; the
        # boom's top follows the roof line down while its belly sweeps up to the tail
        roof = LIGHT_ROOF * rc
        cabin = [(front, -rc), (front, 0.55 * rc), (front - LIGHT_SCREEN, roof), (back, roof), (back, -rc)]
        tail_tip = np.array([0.0, (0.35 + 0.3 * p["tail_up"]) * rc, -0.5])
        prims = [
            side_prism(cabin, 0.8 * rc, "fuselage", 0.4 * rc),
            RoundCone(np.array([0, 0, front - 0.02]), np.array([0, tip_y, 0.5 - 0.45 * rc]), 0.9 * rc, 0.45 * rc, "fuselage"),
            RoundCone(np.array([0, 0.1 * rc, back + 0.06]), tail_tip, rc, LIGHT_BOOM * r, "fuselage"),
        ]
        return prims, tail_tip, tip_y
    nose_z, tail_z = 0.5 - p["nose"], -0.25
    tail_tip = np.array([0.0, p["tail_up"] * r, -0.5])
    prims = [
        Capsule(np.array([0, 0, tail_z]), np.array([0, 0, nose_z]), r, "fuselage"),
        RoundCone(np.array([0, 0, nose_z]), np.array([0, -0.15 * r, 0.5 - 0.35 * r]), r, 0.35 * r, "fuselage"),
        RoundCone(np.array([0, 0, tail_z]), tail_tip, r, 0.3 * r, "fuselage"),
    ]
    return prims, tail_tip, -0.15 * r


def build(p: Mapping, a: Mapping[str, bool]) -> list:
    r = p["fus_r"]
    prims, tail_tip, nose_y = _fuselage(p)
    prims += _wings(p, a)
    fin_z = -0.47 + p["fin_chord"] / 2
    fin_rot = rotation(pitch=0.45)  # swept-back fin
    hstab_y = p["fin_h"] + tail_tip[1] if a["t_tail"] else tail_tip[1]
    hstab_c = np.array([0.0, hstab_y, -0.46 + p["hstab_chord"] / 2])
    prims.append(Box(hstab_c, np.array([p["hstab_span"] / 2, 0.006, p["hstab_chord"] / 2]), "tail_h", np.eye(3), 0.003))
    if a["twin_tail"]:
        for sx in (1, -1):
            c = np.array([sx * p["hstab_span"] / 2, hstab_y + 0.6 * p["fin_h"] / 2, fin_z])
            prims.append(Box(c, np.array([0.006, 0.6 * p["fin_h"] / 2, p["fin_chord"] / 2 * 0.8]), "tail_v", fin_rot, 0.003))
    else:
        c = np.array([0.0, tail_tip[1] + p["fin_h"] / 2, fin_z])
        prims.append(Box(c, np.array([0.007, p["fin_h"] / 2, p["fin_chord"] / 2]), "tail_v", fin_rot, 0.003))
    if a["winglets"]:
        for side in (1, -1):
            offset, half_chord = _winglet_place(p)
            tip = _wing_point(p, a, side, 1.0, chord_off=offset)
            c = tip + np.array([0, p["winglet_h"] / 2, 0])
            prims.append(Box(c, np.array([0.005, p["winglet_h"] / 2, half_chord]), "winglet", rotation(pitch=0.3), 0.003))
    if a["engines"]:
        spots = (0.35,) if p["n_engines"] == 2 else (0.3, 0.6)
        for side in (1, -1):
            for along in spots:
                chord, center = _chord_at(p, along)
                mount = _wing_point(p, a, side, along, chord_off=center + 0.45 * chord)
                front = mount + np.array([0, -p["wing_t"] / 2 - 1.2 * p["engine_r"], 0.25 * p["engine_l"]])
                back = front - np.array([0, 0, p["engine_l"]])
                prims.append(Cylinder(back, front, p["engine_r"], "engine"))
                if p.get("planform", "straight") == "straight":
                    pylon_top = _wing_point(p, a, side, along)
                else:
                    # straight above the pod's middle: on a long or swept chord the
                    # mid-chord point can lie beside the pod rather than over it
                    pylon_top = mount - np.array([0, 0, 0.25 * p["engine_l"]])
                prims.append(
                    Box(
                        (pylon_top + front - [0, 0, p["engine_l"] / 2]) / 2,
                        np.array([0.004, 0.6 * p["engine_r"], 0.3 * p["engine_l"]]),
                        "engine",
                    )
                )
    if a["propeller"]:
        hub = np.array([0.0, nose_y, 0.5 + 0.2 * r])
        prims.append(Capsule(hub, hub, 0.5 * r, "propeller"))
        for k in range(PROP_BLADES):
            ang = 2 * np.pi * k / PROP_BLADES
            rot = np.array([[np.cos(ang), -np.sin(ang), 0], [np.sin(ang), np.cos(ang), 0], [0, 0, 1]])
            c = hub + rot @ np.array([0, p["prop_r"] / 2, 0.01])
            prims.append(Box(c, np.array([0.012, p["prop_r"] / 2, 0.004]), "propeller", rot, 0.003))
    return prims


PARTS = {
    "engines": frozenset({"engine"}),
    "propeller": frozenset({"propeller"}),
    "t_tail": frozenset({"tail_h", "tail_v"}),  # twin fins ride on the stabiliser's tips
    "swept_wings": frozenset({"wing", "winglet", "engine"}),
    "winglets": frozenset({"winglet"}),
    "twin_tail": frozenset({"tail_v"}),
    "high_wing": frozenset({"wing", "winglet", "engine"}),
}
CONFLICTS = {"t_tail": frozenset({"twin_tail"}), "twin_tail": frozenset({"t_tail"})}

HAS_WORDS = {
    "engines": ["jet engines", "engines under the wings", "engine pods", "turbofans"],
    "propeller": ["a propeller", "a nose propeller", "a prop on the nose"],
    "t_tail": ["a T-tail", "a T-shaped tail", "the stabiliser on top of the fin"],
    "swept_wings": ["swept wings", "swept-back wings", "angled wings"],
    "winglets": ["winglets", "upturned wing tips", "wingtip fins"],
    "twin_tail": ["a twin tail", "two tail fins", "twin vertical stabilisers"],
    "high_wing": ["high wings", "wings on top of the fuselage", "a high-mounted wing"],
}
LACKS_WORDS = {
    "engines": ["no engines under the wings", "without engines", "no engine pods"],
    "propeller": ["no propeller", "without a propeller"],
    "t_tail": ["a conventional tail", "without a T-tail", "the stabiliser low on the tail"],
    "swept_wings": ["straight wings", "unswept wings", "without swept wings"],
    "winglets": ["no winglets", "without winglets", "flat wing tips"],
    "twin_tail": ["a single tail fin", "without a twin tail", "one vertical stabiliser"],
    "high_wing": ["low wings", "wings under the fuselage", "without high wings"],
}


# the styled world's words: nouns and adjectives per fuselage, a phrase per planform
_FUSELAGE_NOUNS = {
    "airliner": ["passenger plane", "airliner"],
    "fighter": ["fighter jet", "jet fighter", "fighter plane"],
    "light": ["light aircraft", "small plane", "private plane"],
}
_FUSELAGE_ADJECTIVES = {"fighter": ["slender", "sleek", "needle-nosed"], "light": ["short", "little", "stubby"]}
_PLANFORM_HAS = {
    "tapered": ["tapered wings", "wings that narrow to the tips", "trapezoidal wings"],
    "delta": ["delta wings", "a delta wing", "triangular wings"],
}


def captions(shape, rng: np.random.Generator, n: int) -> list[str]:
    p, a = shape.params, shape.attributes
    fuselage, planform = p.get("fuselage"), p.get("planform")
    nouns = ["airplane", "plane", "aircraft"]
    if a["engines"] and a["swept_wings"] and fuselage in (None, "airliner"):
        nouns += ["jet", "airliner", "jetliner"]
    if a["propeller"]:
        nouns += ["propeller plane", "light aircraft"]
    if fuselage is not None:
        nouns += [w for w in _FUSELAGE_NOUNS[fuselage] if w not in nouns]
        if a["propeller"]:  # a propeller makes a warbird or a turboprop, not a jet
            nouns = [w for w in nouns if w not in ("fighter jet", "jet fighter", "airliner")]
    adjectives = [["simple", "small", "model"]]
    if _span_chord(p)[0] > 1.05:
        adjectives.append(["long-winged", "wide-span"])
    if p["fus_r"] > 0.058 and fuselage in (None, "airliner"):
        adjectives.append(["wide-bodied", "stout"])
    if fuselage in _FUSELAGE_ADJECTIVES:
        adjectives.append(_FUSELAGE_ADJECTIVES[fuselage])
    if planform == "delta":
        adjectives.append(["delta-winged"])
    has = [HAS_WORDS[k] for k in ATTRIBUTES if a[k]]
    if planform in _PLANFORM_HAS:
        has.append(_PLANFORM_HAS[planform])
    if fuselage == "light" and a["high_wing"]:
        has.append(["wing struts", "struts under the wings"])
    lacks = [LACKS_WORDS[k] for k in ATTRIBUTES if not a[k]]
    if planform == "delta" and not a["swept_wings"]:
        # a delta's leading edge is swept whatever the attribute says: name the trailing edge
        lacks = [["without swept wings", "a straight trailing edge"] if k == LACKS_WORDS["swept_wings"] else k for k in lacks]
    return compose(Description(nouns, adjectives, has, lacks), rng, n)


GENERATOR = register(
    Generator(
        "airplane", ATTRIBUTES, PARTS, CONFLICTS, sample_params, build, captions, sample_styles=sample_styles, styles=STYLES
    )
)
