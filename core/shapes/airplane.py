"""Airplane generator: fuselage, wings, tail, and seven optional parts.

Units are fuselage lengths before normalisation; the nose points to +z, the span runs
along x, y is up.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from core.shapes.caption_templates import Description, compose
from core.shapes.parts import uniform
from core.shapes.primitives import Box, Capsule, Cylinder, RoundCone, rotation
from core.shapes.world import Generator, register

ATTRIBUTES = ("engines", "propeller", "t_tail", "swept_wings", "winglets", "twin_tail", "high_wing")
PROP_BLADES = 3
TIP_THICKNESS = 0.7  # outer wing panel thickness / root panel thickness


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


def _wing_frame(p: Mapping, a: Mapping[str, bool], side: int):
    """Root point and rotation of one wing (side = +1 right, -1 left)."""
    r = p["fus_r"]
    y = 0.75 * r if a["high_wing"] else -0.55 * r
    root = np.array([0.0, y, p["wing_z"]])
    sweep = p["sweep"] if a["swept_wings"] else p["straight_sweep"]
    rot = rotation(yaw=side * sweep, roll=side * p["dihedral"])
    return root, rot


def _wing_point(p, a, side, along: float, chord_off: float = 0.0, up: float = 0.0):
    """A point on a wing: ``along`` in [0, 1] of the half span, offsets in local frame."""
    root, rot = _wing_frame(p, a, side)
    return root + rot @ np.array([side * along * p["span"] / 2, up, chord_off])


def _wings(p, a) -> list:
    prims = []
    half = p["span"] / 2
    # two boxes per side give a tapered planform: a root panel and a narrower outer panel
    for side in (1, -1):
        root, rot = _wing_frame(p, a, side)
        # the outer panel is thinner too, as real wings are, so the two never share a face
        panels = (((0.0, 0.55), p["chord"], 1.0), ((0.5, 1.0), p["chord"] * p["taper"], TIP_THICKNESS))
        for (a0, a1), chord, thick in panels:
            center = root + rot @ np.array([side * (a0 + a1) / 2 * half, 0.0, 0.0])
            t = thick * p["wing_t"]
            prims.append(Box(center, np.array([(a1 - a0) / 2 * half, t / 2, chord / 2]), "wing", rot, 0.3 * t))
    return prims


def build(p: Mapping, a: Mapping[str, bool]) -> list:
    r = p["fus_r"]
    nose_z, tail_z = 0.5 - p["nose"], -0.25
    tail_tip = np.array([0.0, p["tail_up"] * r, -0.5])
    prims = [
        Capsule(np.array([0, 0, tail_z]), np.array([0, 0, nose_z]), r, "fuselage"),
        RoundCone(np.array([0, 0, nose_z]), np.array([0, -0.15 * r, 0.5 - 0.35 * r]), r, 0.35 * r, "fuselage"),
        RoundCone(np.array([0, 0, tail_z]), tail_tip, r, 0.3 * r, "fuselage"),
    ]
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
            tip = _wing_point(p, a, side, 1.0, chord_off=-0.2 * p["chord"] * p["taper"])
            c = tip + np.array([0, p["winglet_h"] / 2, 0])
            prims.append(
                Box(
                    c, np.array([0.005, p["winglet_h"] / 2, 0.3 * p["chord"] * p["taper"]]), "winglet", rotation(pitch=0.3), 0.003
                )
            )
    if a["engines"]:
        spots = (0.35,) if p["n_engines"] == 2 else (0.3, 0.6)
        for side in (1, -1):
            for along in spots:
                front = _wing_point(p, a, side, along, chord_off=0.45 * p["chord"])
                front = front + np.array([0, -p["wing_t"] / 2 - 1.2 * p["engine_r"], 0.25 * p["engine_l"]])
                back = front - np.array([0, 0, p["engine_l"]])
                prims.append(Cylinder(back, front, p["engine_r"], "engine"))
                pylon_top = _wing_point(p, a, side, along)
                prims.append(
                    Box(
                        (pylon_top + front - [0, 0, p["engine_l"] / 2]) / 2,
                        np.array([0.004, 0.6 * p["engine_r"], 0.3 * p["engine_l"]]),
                        "engine",
                    )
                )
    if a["propeller"]:
        hub = np.array([0.0, -0.15 * r, 0.5 + 0.2 * r])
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

_HAS = {
    "engines": ["jet engines", "engines under the wings", "engine pods", "turbofans"],
    "propeller": ["a propeller", "a nose propeller", "a prop on the nose"],
    "t_tail": ["a T-tail", "a T-shaped tail", "the stabiliser on top of the fin"],
    "swept_wings": ["swept wings", "swept-back wings", "angled wings"],
    "winglets": ["winglets", "upturned wing tips", "wingtip fins"],
    "twin_tail": ["a twin tail", "two tail fins", "twin vertical stabilisers"],
    "high_wing": ["high wings", "wings on top of the fuselage", "a high-mounted wing"],
}
_LACKS = {
    "engines": ["no engines under the wings", "without engines", "no engine pods"],
    "propeller": ["no propeller", "without a propeller"],
    "t_tail": ["a conventional tail", "without a T-tail", "the stabiliser low on the tail"],
    "swept_wings": ["straight wings", "unswept wings", "without swept wings"],
    "winglets": ["no winglets", "without winglets", "flat wing tips"],
    "twin_tail": ["a single tail fin", "without a twin tail", "one vertical stabiliser"],
    "high_wing": ["low wings", "wings under the fuselage", "without high wings"],
}


def captions(shape, rng: np.random.Generator, n: int) -> list[str]:
    p, a = shape.params, shape.attributes
    nouns = ["airplane", "plane", "aircraft"]
    if a["engines"] and a["swept_wings"]:
        nouns += ["jet", "airliner", "jetliner"]
    if a["propeller"]:
        nouns += ["propeller plane", "light aircraft"]
    adjectives = [["simple", "small", "model"]]
    if p["span"] > 1.05:
        adjectives.append(["long-winged", "wide-span"])
    if p["fus_r"] > 0.058:
        adjectives.append(["wide-bodied", "stout"])
    has = [_HAS[k] for k in ATTRIBUTES if a[k]]
    lacks = [_LACKS[k] for k in ATTRIBUTES if not a[k]]
    return compose(Description(nouns, adjectives, has, lacks), rng, n)


GENERATOR = register(Generator("airplane", ATTRIBUTES, PARTS, CONFLICTS, sample_params, build, captions))
