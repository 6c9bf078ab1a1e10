"""Table generator: top, legs or pedestal, apron, and seven optional parts.

Units are metres before normalisation; the floor is y = 0, the long side runs along x.
Legs sit where both a rectangular and a round (stadium) top cover them, so ``round_top``
changes the top alone.

The styled world (:data:`STYLES`) adds the base (four legs, two side panels, trestle
ends, three splayed legs, an X of two crossed boards), the top's outline (square or
rounded corners; a stadium or an ellipse when ``round_top``), a desk layout (a drawer
cabinet at one end or a modesty panel at the back) and the legs' profile. Every base
keeps every attribute: ``pedestal`` replaces the whole base, ``middle_legs`` adds a
middle pair of legs (a middle panel, a middle trestle, a centre leg), ``stretchers`` add
low bars or a stretcher beam, ``shelf`` and ``drawer`` fit between what the base has.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from core.shapes.caption_templates import Description, compose
from core.shapes.parts import LEG_PROFILES, LEG_STYLES, bar, choice, leg, leg_point, stretchers, uniform
from core.shapes.primitives import Box, Capsule, Cylinder, Primitive, Slab, rotation
from core.shapes.world import Generator, register

ATTRIBUTES = ("drawer", "shelf", "stretchers", "round_top", "pedestal", "middle_legs", "tall")
PEDESTAL_FEET = 4
LEG_CLEARANCE = 0.015  # gap between a leg and the edge of a round top
DRAWER_PROUD = 0.01  # how far a drawer front stands out of the apron
DRAWER_SETBACK = 0.015  # drawer front behind the top's edge

# The styled world's categorical styles and how often each option is drawn; the 1.1 look
# (four legs, rectangular top, no desk, the 1.1 leg style) is the first option of each.
BASES = ("legs", "panel", "trestle", "tripod", "x")
BASE_RATES = (0.35, 0.25, 0.15, 0.1, 0.15)
TOP_SHAPES = ("rectangle", "rounded", "oval")
TOP_SHAPE_RATES = (0.4, 0.35, 0.25)
DESKS = ("none", "cabinet", "modesty")
DESK_RATES = (0.6, 0.2, 0.2)
DESK_BASES = ("legs", "panel", "trestle")  # a desk stands on two ends; tripod and X desks stand on legs
# "straight" keeps the record's 1.1 leg style (square, round or tapered)
LEG_PROFILE_OPTIONS = ("straight", *(s for s in LEG_PROFILES if s not in LEG_STYLES))
LEG_PROFILE_RATES = {"straight": 0.4, "turned": 0.2, "cabriole": 0.15, "splayed": 0.25}
STYLES = {"base": BASES, "top_shape": TOP_SHAPES, "desk": DESKS, "leg_profile": LEG_PROFILE_OPTIONS}
# Continuous style parameters, drawn on every styled record (so a forced style always
# finds its sizes) as (low, high); a record forced to a style without them gets the middle.
STYLE_RANGES = {
    "top_round": (0.12, 0.3),  # corner radius of a rounded top / its shorter side
    "panel_t": (0.02, 0.05),  # side panel thickness
    "panel_inset": (0.0, 0.06),  # how far the side panels stand in from the top's ends
    "panel_depth": (0.8, 0.95),  # side panel depth / top depth
    "trestle_t": (0.04, 0.07),  # trestle upright and bars, thickness along x
    "trestle_w": (0.12, 0.35),  # trestle upright width / the legs' half depth
    "trestle_foot_h": (0.04, 0.07),
    "beam_h": (0.05, 0.1),  # the trestle's beam under the top
    "tripod_top": (0.3, 0.5),  # where the tripod's legs meet the top / the legs' reach
    "tripod_foot": (0.85, 1.0),  # where its feet stand / the legs' reach
    "x_t": (0.025, 0.05),  # X base board thickness
    "x_reach": (0.6, 0.9),  # how far its boards reach towards the legs' corners
    "cabinet_w": (0.3, 0.45),  # a desk's drawer cabinet width
    "modesty_h": (0.3, 0.55),  # a desk's modesty panel height / the top's height
}
OVAL_PIECES = 7  # stadiums whose union is an oval top
OVAL_ERROR = 0.006  # how far that union may fall inside the true ellipse (m)
BOARD_T = 0.01  # half thickness of modesty panels
CABINET_PLINTH = 0.03  # a desk cabinet's kick plate under its lowest drawer
CABINET_GAP = 0.006  # between a cabinet's drawer fronts
CABINET_FRONT = 0.012  # how far its drawer fronts stand out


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


def _pick(rng: np.random.Generator, options: tuple[str, ...], rates) -> str:
    return options[int(rng.choice(len(options), p=np.asarray(rates, float) / np.sum(rates)))]


def sample_styles(rng: np.random.Generator) -> dict:
    """The styled world's table styles: base, top outline, desk layout, leg profile, sizes."""
    base = _pick(rng, BASES, BASE_RATES)
    top_shape = _pick(rng, TOP_SHAPES, TOP_SHAPE_RATES)
    desk = _pick(rng, DESKS, DESK_RATES)
    profile = _pick(rng, LEG_PROFILE_OPTIONS, [LEG_PROFILE_RATES.get(o, 0.1) for o in LEG_PROFILE_OPTIONS])
    out: dict = {"base": base, "top_shape": top_shape, "desk": desk if base in DESK_BASES else "none"}
    out["leg_profile"] = profile
    out.update({k: uniform(rng, lo, hi) for k, (lo, hi) in STYLE_RANGES.items()})
    return out


def _s(p: Mapping, key: str) -> float:
    """A continuous style parameter, the middle of its range where the record has none."""
    lo, hi = STYLE_RANGES[key]
    return float(p.get(key, (lo + hi) / 2))


def _base(p: Mapping) -> str:
    """The base the table stands on: a desk layout needs two ends, so it puts tripods and X bases on legs."""
    base = p.get("base", "legs")
    if p.get("desk", "none") != "none" and base not in DESK_BASES:
        return "legs"
    return base


def _desk(p: Mapping) -> str:
    return p.get("desk", "none")


def _profile(p: Mapping) -> str:
    """The legs' profile: the 1.1 leg style unless the styled world gives another."""
    profile = p.get("leg_profile", "straight")
    return p["leg_style"] if profile == "straight" else profile


def _height(p: Mapping, a: Mapping[str, bool]) -> float:
    return p["h_tall"] if a["tall"] else p["h_normal"]


def _oval_pieces(a: float, b: float) -> list[tuple[float, float]]:
    """An ellipse with semi-axes a >= b as stadiums (reach s along the major axis, radius rho).

    The ellipse is the union of its inscribed circles centred on its medial axis (the
    major axis within ±(a - b²/a)); each stadium is the hull of two of them, so inside it.
    The stadiums crowd towards the ends, where the circles shrink fastest.
    """
    reach = a - b * b / a
    if reach < 1e-6:
        return [(0.0, b)]
    c2 = a * a - b * b
    out = []
    for k in range(OVAL_PIECES):
        s = reach * float(np.sin(0.5 * np.pi * k / (OVAL_PIECES - 1)))
        out.append((s, b * float(np.sqrt(max(1.0 - s * s / c2, 0.0)))))
    return out


def _oval(center, hx: float, hy: float, hz: float, part: str) -> list[Primitive]:
    """An elliptic slab (semi-axes hx along x, hz along z, half height hy) as a union of stadiums."""
    a, b = max(hx, hz), min(hx, hz)
    prims: list[Primitive] = []
    for s, rho in _oval_pieces(a, b):
        half = np.array([s + rho, hy, rho]) if hx >= hz else np.array([rho, hy, s + rho])
        prims.append(Slab(np.asarray(center, float), half, part, rho))
    return prims


def _oval_edge(a: float, b: float, x: float) -> float:
    """|z| of the oval's (a along x) edge at |x|, as its stadiums really cover it."""
    best = 0.0
    for s, rho in _oval_pieces(a, b):
        dx = max(abs(x) - s, 0.0)
        if dx <= rho:
            best = max(best, float(np.sqrt(rho * rho - dx * dx)))
    return best


def _corner_in_ellipse(a: float, b: float) -> float:
    """How far in from both edges a point must be to lie on an ellipse: (a-u)²/a² + (b-u)²/b² = 1."""
    al, be = 1 / a, 1 / b
    return float(((al + be) - np.sqrt(2 * al * be)) / (al * al + be * be))


def _leg_xz(p: Mapping) -> tuple[float, float]:
    """Leg centres (±x, ±z), inside both the rectangular and the stadium top (and the oval)."""
    w, d, t = p["top_w"], p["top_d"], p["leg_t"]
    r = min(w, d) / 2
    e = p["leg_inset"] + t
    # a corner leg at (w/2 - e, d/2 - e) must lie inside the stadium's corner circle
    e = max(e, r - (r - t - LEG_CLEARANCE) / np.sqrt(2))
    if p.get("top_shape") == "oval":
        e = max(e, _corner_in_ellipse(w / 2, d / 2) + t + LEG_CLEARANCE + OVAL_ERROR)
    return w / 2 - e, d / 2 - e


def _stadium_edge(p: Mapping, x: float) -> float:
    """z of the front edge of the round (stadium) top at |x|; the rectangle's is d/2."""
    w, d = p["top_w"], p["top_d"]
    r = min(w, d) / 2
    cx, cz = w / 2 - r, d / 2 - r  # centre of the corner circle
    if abs(x) <= cx:
        return d / 2
    return cz + float(np.sqrt(max(r * r - (abs(x) - cx) ** 2, 0.0)))


def _round_edge(p: Mapping, x: float) -> float:
    """z of the round top's front edge at |x| (the stadium, or the oval where that is the round top)."""
    edge = _stadium_edge(p, x)
    if p.get("top_shape") == "oval":
        edge = min(edge, _oval_edge(p["top_w"] / 2, p["top_d"] / 2, x))
    return edge


def _round_reach(p: Mapping, z: float) -> float:
    """The largest |x| at which the round top still covers depth |z| (a bisection on its edge)."""
    lo, hi = 0.0, p["top_w"] / 2
    if _round_edge(p, 0.0) < z:
        return 0.0
    for _ in range(40):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if _round_edge(p, mid) >= z else (lo, mid)
    return lo


def _top(p: Mapping, a: Mapping[str, bool], h: float) -> list[Primitive]:
    w, d, tt = p["top_w"], p["top_d"], p["top_t"]
    center = np.array([0, h - tt / 2, 0])
    shape = p.get("top_shape", "rectangle")
    if a["round_top"] and shape == "oval":
        return _oval(center, w / 2, tt / 2, d / 2, "top")
    if a["round_top"]:
        corner = min(w, d) / 2
    elif shape == "rounded":
        corner = _s(p, "top_round") * min(w, d)
    else:
        corner = min(p["top_corner"], w / 2, d / 2)
    return [Slab(center, np.array([w / 2, tt / 2, d / 2]), "top", corner)]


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
        # a tripod table's pedestal stands on three feet (one at the back), others on four
        feet, turn = (3, -np.pi / 2) if _base(p) == "tripod" else (PEDESTAL_FEET, np.pi / 4)
        for k in range(feet):
            ang = 2 * np.pi * k / feet + turn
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


# ---- the styled world's bases ---------------------------------------------------------


def _panel_frame(p: Mapping) -> tuple[float, float, float]:
    """Side panels' centre x, half depth and thickness, under every top the record can have."""
    w, d = p["top_w"], p["top_d"]
    pt = _s(p, "panel_t")
    dp = min(_s(p, "panel_depth") * d / 2, d / 2 - 2 * LEG_CLEARANCE - OVAL_ERROR)
    xp = w / 2 - _s(p, "panel_inset") - pt / 2
    # the panel's outer front corner stays under the round top too
    xp = min(xp, _round_reach(p, dp + LEG_CLEARANCE) - pt / 2 - LEG_CLEARANCE)
    return max(xp, 2 * pt), dp, pt


def _inner_x(p: Mapping) -> float:
    """How far from the middle the base leaves room under the top (for a drawer or a cabinet)."""
    if _base(p) == "panel":
        xp, _, pt = _panel_frame(p)
        return xp - pt / 2
    return _leg_xz(p)[0]


def _panel_side(p: Mapping, h: float, x: float, part: str) -> Box:
    _, dp, pt = _panel_frame(p)
    y_top = h - p["top_t"]
    return Box(np.array([x, y_top / 2, 0]), np.array([pt / 2, y_top / 2, dp]), part)


def _trestle_t(p: Mapping) -> float:
    """Half thickness (along x) of a trestle's upright and bars, no thicker than a leg."""
    return min(_s(p, "trestle_t") / 2, p["leg_t"])


def _trestle_end(p: Mapping, h: float, x: float, part: str) -> list[Primitive]:
    """One trestle end at ``x``: a foot bar on the floor, an upright, a bar under the top."""
    _, z = _leg_xz(p)
    t, ht = p["leg_t"], _trestle_t(p)
    y_top = h - p["top_t"]
    fh = _s(p, "trestle_foot_h")
    uw = _s(p, "trestle_w") * z
    return [
        Box(np.array([x, fh / 2, 0]), np.array([1.25 * ht, fh / 2, z + t]), part),
        Box(np.array([x, y_top / 2, 0]), np.array([ht, y_top / 2, uw]), part),
        Box(np.array([x, y_top - 0.75 * fh / 2, 0]), np.array([ht, 0.75 * fh / 2, z + 0.5 * t]), part),
    ]


def _trestle_beam(p: Mapping, h: float) -> Box:
    """The long beam joining the trestle ends, under the top towards the back."""
    x, z = _leg_xz(p)
    bh = _s(p, "beam_h")
    y_top = h - p["top_t"]
    return Box(np.array([0, y_top - bh / 2, -0.6 * z]), np.array([x, bh / 2, 0.6 * _trestle_t(p)]), "beam")


def _tripod_legs(p: Mapping, h: float) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(top, foot, outward) of three legs leaning out from under the top, one at the back.

    A "splayed" profile leans its own way from a vertical axis, so it gets one.
    """
    x, z = _leg_xz(p)
    y_top = h - p["top_t"]
    ri, ro = _s(p, "tripod_top"), _s(p, "tripod_foot")
    out = []
    for k in range(3):
        ang = -np.pi / 2 + 2 * np.pi * k / 3
        c, s = float(np.cos(ang)), float(np.sin(ang))
        top = np.array([ri * x * c, y_top, ri * z * s])
        foot = np.array([ri * x * c, 0.0, ri * z * s]) if _profile(p) == "splayed" else np.array([ro * x * c, 0.0, ro * z * s])
        out.append((top, foot, np.array([c, 0.0, s])))
    return out


def _leaning_leg(profile: str, top, foot, t: float, part: str, outward) -> Primitive:
    """A leg along top-foot; a square leg is a box turned onto that axis (it cannot splay)."""
    if profile != "square":
        return leg(profile, top, foot, t, part, outward)
    axis = (top - foot) / np.linalg.norm(top - foot)
    side = np.cross(axis, np.asarray(outward, float))
    side /= np.linalg.norm(side)
    rot = np.column_stack([side, axis, np.cross(side, axis)])
    return Box((top + foot) / 2, np.array([t, np.linalg.norm(top - foot) / 2, t]), part, rot)


def _x_ends(p: Mapping, h: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """(top, foot) of the X base's four board ends, ordered like :func:`_legs`."""
    k = _s(p, "x_reach")
    return [(k * top * [1, 0, 1] + [0, top[1], 0], k * foot) for top, foot in _legs(p, h)]


def _x_boards(p: Mapping, h: float) -> list[Primitive]:
    """Two vertical boards crossed under the top, each along a diagonal towards the corners."""
    x, z = _leg_xz(p)
    y_top = h - p["top_t"]
    half = np.array([_s(p, "x_reach") * float(np.hypot(x, z)), y_top / 2, min(_s(p, "x_t") / 2, p["leg_t"])])
    yaw = float(np.arctan2(z, x))
    return [Box(np.array([0, y_top / 2, 0]), half, "leg", rotation(yaw=sgn * yaw)) for sgn in (1, -1)]


def _cabinet(p: Mapping, h: float, x_out: float, dz: float) -> list[Primitive]:
    """A desk's drawer cabinet standing at the left end, outer face at ``x_out`` < 0.

    Two or three drawer fronts with handles, over a kick plate; narrow enough to leave the
    knee space, the middle legs and the top's own drawer (on the right) clear.
    """
    y_top = h - p["top_t"]
    # in from the end as far as the round top needs to cover its front and drawer fronts
    x_out = -min(-x_out, _round_reach(p, dz + CABINET_FRONT + LEG_CLEARANCE))
    cw = min(_s(p, "cabinet_w"), 0.7 * _inner_x(p))
    cx = x_out + cw / 2
    prims: list[Primitive] = [Box(np.array([cx, y_top / 2, 0]), np.array([cw / 2, y_top / 2, dz]), "cabinet")]
    n = 3 if y_top > 0.55 else 2
    step = (y_top - CABINET_PLINTH) / n
    for i in range(n):
        yc = CABINET_PLINTH + (i + 0.5) * step
        prims.append(Box(np.array([cx, yc, dz + 0.006]), np.array([cw / 2 - 0.012, step / 2 - CABINET_GAP, 0.006]), "cabinet"))
        hy = yc + 0.25 * step
        prims.append(Capsule(np.array([cx - 0.035, hy, dz + 0.022]), np.array([cx + 0.035, hy, dz + 0.022]), 0.008, "cabinet"))
    return prims


def _modesty(p: Mapping, h: float, half_x: float, z: float) -> Box:
    """A desk's modesty panel hanging from the top at the back (depth ``z`` < 0)."""
    y_top = h - p["top_t"]
    mh = _s(p, "modesty_h") * y_top
    return Box(np.array([0, y_top - mh / 2, z]), np.array([half_x, mh / 2, BOARD_T]), "modesty")


def _legs_base(p: Mapping, a: Mapping[str, bool], h: float) -> list[Primitive]:
    """Four legs (the 1.1 base), an apron, stretchers, middle legs; a desk's cabinet or modesty panel."""
    tt, t = p["top_t"], p["leg_t"]
    x, z = _leg_xz(p)
    profile, desk = _profile(p), _desk(p)
    styled = "leg_profile" in p
    legs = _legs(p, h)
    # a desk cabinet stands in for the two left legs (front-left and back-left)
    kept = [pair for i, pair in enumerate(legs) if desk != "cabinet" or i % 2 == 1]
    prims: list[Primitive] = [leg(profile, top, foot, t, "leg") for top, foot in kept]
    if p["apron_h"] > 0.035:
        prims += _apron(p, h)
    if desk == "cabinet":
        prims += _cabinet(p, h, -(x + t), z + t)
    elif desk == "modesty":
        prims.append(_modesty(p, h, x, -z))
    if a["stretchers"]:
        y, r, style = p["stretcher_y"] * h, 0.55 * t, p["stretcher_style"]
        if styled:
            prims += stretchers(legs, y, r, style, "stretcher", profile=profile, thickness=t)
        else:
            prims += stretchers(legs, y, r, style, "stretcher")
    if a["middle_legs"]:
        for sz in (1, -1):
            top, foot = np.array([0, h - tt, sz * z]), np.array([0, 0.0, sz * z])
            prims.append(leg(profile, top, foot, t, "leg_mid"))
    return prims


def _panel_base(p: Mapping, a: Mapping[str, bool], h: float) -> list[Primitive]:
    """Two solid side panels (Lack, Expedit, panel desks); a middle panel; rails between them."""
    xp, dp, pt = _panel_frame(p)
    desk = _desk(p)
    prims: list[Primitive] = [_panel_side(p, h, xp, "panel")]
    if desk == "cabinet":
        prims += _cabinet(p, h, -(xp + pt / 2), dp)
    else:
        prims.append(_panel_side(p, h, -xp, "panel"))
    if desk == "modesty":
        prims.append(_modesty(p, h, xp, -dp + BOARD_T))
    if a["stretchers"]:
        y, r = p["stretcher_y"] * h, 0.55 * p["leg_t"]
        zs = (0.0,) if p["stretcher_style"] == "H" else (0.8 * dp, -0.8 * dp)
        prims += [bar([-xp, y, zz], [xp, y, zz], r, "stretcher") for zz in zs]
    if a["middle_legs"]:
        prims.append(_panel_side(p, h, 0.0, "leg_mid"))
    return prims


def _trestle_base(p: Mapping, a: Mapping[str, bool], h: float) -> list[Primitive]:
    """Two trestle ends joined by a beam (a desk's cabinet may stand for the left end)."""
    x, z = _leg_xz(p)
    t, ht = p["leg_t"], _trestle_t(p)
    desk = _desk(p)
    prims: list[Primitive] = _trestle_end(p, h, x, "trestle")
    if desk == "cabinet":
        prims += _cabinet(p, h, -(x + 1.25 * ht), z + t)
    else:
        prims += _trestle_end(p, h, -x, "trestle")
    prims.append(_trestle_beam(p, h))
    if desk == "modesty":
        prims.append(_modesty(p, h, x, -0.6 * z - 0.6 * ht - BOARD_T))
    if a["stretchers"]:
        # a low stretcher beam through the uprights ("H"), or a pair of round bars
        y, r = p["stretcher_y"] * h, 0.55 * t
        if p["stretcher_style"] == "H":
            prims.append(Box(np.array([0, y, 0]), np.array([x, 1.6 * r, 0.8 * ht]), "stretcher"))
        else:
            zs = 0.6 * _s(p, "trestle_w") * z
            prims += [bar([-x, y, sz * zs], [x, y, sz * zs], r, "stretcher") for sz in (1, -1)]
    if a["middle_legs"]:
        prims += _trestle_end(p, h, 0.0, "leg_mid")
    return prims


def _tripod_base(p: Mapping, a: Mapping[str, bool], h: float) -> list[Primitive]:
    """Three legs leaning out from under the top; a ring or a Y of stretchers; a centre leg."""
    t, profile = p["leg_t"], _profile(p)
    legs = _tripod_legs(p, h)
    prims: list[Primitive] = [_leaning_leg(profile, top, foot, t, "leg", out) for top, foot, out in legs]
    if a["stretchers"]:
        y, r = p["stretcher_y"] * h, 0.55 * t
        pts = [leg_point(profile, top, foot, t, y, out) for top, foot, out in legs]
        if p["stretcher_style"] == "H":
            prims += [bar(q, np.array([0.0, y, 0.0]), r, "stretcher") for q in pts]
        else:
            prims += [bar(pts[k], pts[(k + 1) % 3], r, "stretcher") for k in range(3)]
    if a["middle_legs"]:
        # a centre leg: turned if the legs are, else straight (a splay or a curve has no side to go to)
        centre = "turned" if profile == "turned" else p["leg_style"]
        prims.append(leg(centre, np.array([0, h - p["top_t"], 0]), np.zeros(3), t, "leg_mid"))
    return prims


def _x_base(p: Mapping, a: Mapping[str, bool], h: float) -> list[Primitive]:
    """An X of two crossed boards; stretchers between the board ends; a middle pair of legs."""
    _, z = _leg_xz(p)
    tt, t = p["top_t"], p["leg_t"]
    prims = _x_boards(p, h)
    if a["stretchers"]:
        prims += stretchers(_x_ends(p, h), p["stretcher_y"] * h, 0.55 * t, p["stretcher_style"], "stretcher")
    if a["middle_legs"]:
        for sz in (1, -1):
            top, foot = np.array([0, h - tt, sz * z]), np.array([0, 0.0, sz * z])
            prims.append(leg(_profile(p), top, foot, t, "leg_mid"))
    return prims


_BASES = {"legs": _legs_base, "panel": _panel_base, "trestle": _trestle_base, "tripod": _tripod_base, "x": _x_base}


def _shelf(p: Mapping, h: float) -> list[Primitive]:
    """A lower shelf that meets the base (it never depends on ``pedestal``, which leaves it on the column)."""
    sy, st, t = p["shelf_y"] * h, p["shelf_t"], p["leg_t"]
    base, profile = _base(p), _profile(p)
    if base == "panel":
        xp, dp, _ = _panel_frame(p)
        return [Slab(np.array([0, sy, 0]), np.array([xp, st / 2, dp]), "shelf")]
    if base == "tripod":
        # an oval shelf through the three legs where they cross its height
        x, z = _leg_xz(p)
        pts = [leg_point(profile, top, foot, t, sy, out) for top, foot, out in _tripod_legs(p, h)]
        k = max(float(np.hypot(q[0] / x, q[2] / z)) for q in pts)
        return _oval(np.array([0, sy, 0]), k * x + 0.6 * t, st / 2, k * z + 0.6 * t, "shelf")
    x, z = _leg_xz(p)
    if base == "x":
        x, z = _s(p, "x_reach") * x, _s(p, "x_reach") * z  # out to the board ends
    if base == "legs" and profile in ("splayed", "cabriole"):
        # out to where the legs really are at the shelf's height
        pts = [leg_point(profile, top, foot, t, sy) for top, foot in _legs(p, h)]
        x, z = max(abs(float(q[0])) for q in pts), max(abs(float(q[2])) for q in pts)
    return [Slab(np.array([0, sy, 0]), np.array([x + 0.6 * t, st / 2, z + 0.6 * t]), "shelf")]


def _drawer(p: Mapping, h: float) -> list[Primitive]:
    tt, dh = p["top_t"], p["drawer_h"]
    x, z = _leg_xz(p)
    base = _base(p)
    xi = _inner_x(p) if base == "panel" else x
    x0, x1 = 0.1 * xi, 0.1 * xi + p["drawer_w"] * 0.9 * xi
    y = h - tt - dh / 2
    # as far forward as both tops allow (so the top's overhang does not hide it), and
    # proud of the apron, whose front face is at z + 0.6 leg_t
    front = max(z + 0.6 * p["leg_t"] + DRAWER_PROUD, _round_edge(p, x1) - DRAWER_SETBACK)
    # shallow where legs or boards run under the middle of the top
    depth = {"tripod": 0.3 * z, "x": 0.12 * z}.get(base, 0.8 * z)
    prims: list[Primitive] = [
        Box(np.array([(x0 + x1) / 2, y, front - depth]), np.array([(x1 - x0) / 2, dh / 2, depth]), "drawer")
    ]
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


def build(p: Mapping, a: Mapping[str, bool]) -> list:
    h = _height(p, a)
    prims: list[Primitive] = _top(p, a, h)
    if a["pedestal"]:
        prims += _pedestal(p, h)
    else:
        prims += _BASES[_base(p)](p, a, h)
    if a["shelf"]:
        prims += _shelf(p, h)
    if a["drawer"]:
        prims += _drawer(p, h)
    return prims


_BASE_PARTS = frozenset({"leg", "leg_mid", "apron", "stretcher", "pedestal", "panel", "trestle", "beam", "cabinet", "modesty"})
_TABLE_PARTS = _BASE_PARTS | {"top", "shelf", "drawer"}
PARTS = {
    "drawer": frozenset({"drawer"}),
    "shelf": frozenset({"shelf"}),
    "stretchers": frozenset({"stretcher"}),
    "round_top": frozenset({"top"}),
    "pedestal": _BASE_PARTS,  # the column replaces whatever base there is
    "middle_legs": frozenset({"leg_mid"}),
    "tall": _TABLE_PARTS,  # a bar table is the whole table made taller
}
CONFLICTS = {
    "pedestal": frozenset({"stretchers", "middle_legs"}),
    "stretchers": frozenset({"pedestal"}),
    "middle_legs": frozenset({"pedestal"}),
}

HAS_WORDS = {
    "drawer": ["a drawer", "a small drawer under the top", "one drawer"],
    "shelf": ["a lower shelf", "a shelf underneath", "a bottom shelf"],
    "stretchers": ["stretchers between the legs", "cross bars", "leg braces"],
    "round_top": ["a round top", "a rounded tabletop", "an oval top"],
    "pedestal": ["a pedestal base", "a single central column", "a pedestal"],
    "middle_legs": ["six legs", "extra legs in the middle", "middle legs"],
}
LACKS_WORDS = {
    "drawer": ["no drawer", "without a drawer", "without drawers"],
    "shelf": ["no shelf", "without a shelf", "nothing under the top"],
    "stretchers": ["no stretchers", "without stretchers", "no cross bars"],
    "round_top": ["a rectangular top", "a square-cornered top", "without a round top"],
    "pedestal": ["four legs", "without a pedestal", "no central column"],
    "middle_legs": ["only four legs", "without middle legs", "no extra legs"],
    "tall": ["a low height", "normal height", "without tall legs"],
}
# the styled world's words: what a base, a top outline, a desk and a leg profile add, and
# the attribute phrases that a base other than four legs makes untrue
_BASE_NOUNS = {"panel": ["panel table"], "trestle": ["trestle table"], "tripod": ["tripod table"], "x": ["cross-base table"]}
_BASE_HAS = {
    "panel": ["solid side panels", "two panel sides", "panel legs"],
    "trestle": ["trestle ends", "a trestle base", "two trestle legs joined by a beam"],
    "tripod": ["three splayed legs", "a tripod base", "three legs"],
    "x": ["an X-shaped base", "two crossed boards under the top", "a cross base"],
}
_BASE_WORDS = {  # base -> attribute -> (has, lacks)
    "panel": {
        "stretchers": (["a low rail between the sides", "cross bars"], ["no rails between the sides", "no cross bars"]),
        "middle_legs": (["a middle panel", "a third panel in the middle"], ["no middle panel", "only two side panels"]),
        "pedestal": ([], ["two side panels", "without a pedestal", "no central column"]),
    },
    "trestle": {
        "stretchers": (["a low stretcher beam", "a stretcher between the trestles"], ["no low stretcher", "no stretchers"]),
        "middle_legs": (["a third trestle in the middle", "a middle trestle"], ["only two trestle ends", "no middle trestle"]),
        "pedestal": ([], ["trestle ends", "without a pedestal", "no central column"]),
    },
    "tripod": {
        "stretchers": (["stretchers between the legs", "leg braces"], ["no stretchers", "no leg braces"]),
        "middle_legs": (["a fourth leg in the middle", "a centre leg"], ["no centre leg", "only three legs"]),
        "pedestal": ([], ["three legs", "without a pedestal", "no central column"]),
    },
    "x": {
        "stretchers": (["low bars between the board ends", "cross bars"], ["no stretchers", "no cross bars"]),
        "middle_legs": (["two middle legs", "extra legs in the middle"], ["no middle legs", "without middle legs"]),
        "pedestal": ([], ["a cross base", "without a pedestal", "no central column"]),
    },
}
_DESK_HAS = {
    "cabinet": ["a drawer cabinet at one end", "a bank of drawers on one side", "a drawer pedestal"],
    "modesty": ["a modesty panel at the back", "a back panel", "a panel across the back"],
}
_PROFILE_HAS = {
    "turned": ["turned legs", "lathe-turned legs", "spindle-turned legs"],
    "cabriole": ["cabriole legs", "curved legs", "S-shaped legs"],
    "splayed": ["splayed legs", "angled legs", "legs leaning outward"],
}
_TOP_HAS = {"rounded": ["rounded corners", "a top with rounded corners", "soft corners"]}
_ROUND_TOP_WORDS = {
    "rounded": (None, ["a rectangular top", "a rounded rectangular top", "without a round top"]),
    "oval": (["an oval top", "an elliptical top", "an oval tabletop"], None),
}


def _style_words(p: Mapping, a: Mapping[str, bool], nouns: list[str], has: dict, lacks: dict) -> None:
    """Add the styled world's words (a record with style keys) to a table's description."""
    base, desk, top_shape = _base(p), _desk(p), p.get("top_shape", "rectangle")
    on_base = not a["pedestal"]
    if on_base and base in _BASE_NOUNS:
        nouns += _BASE_NOUNS[base]
        has["base"] = _BASE_HAS[base]
    for attribute, (yes, no) in (_BASE_WORDS.get(base, {}) if on_base else {}).items():
        if yes:
            has[attribute] = yes
        lacks[attribute] = no
    if on_base and desk in _DESK_HAS:
        nouns += [noun for noun in ("desk", "writing desk") if noun not in nouns]
        has["desk"] = _DESK_HAS[desk]
    if on_base and base in ("legs", "tripod") and p.get("leg_profile") in _PROFILE_HAS:
        has["leg_style"] = _PROFILE_HAS[p["leg_profile"]]
    if not a["round_top"] and top_shape in _TOP_HAS:
        has["top_shape"] = _TOP_HAS[top_shape]
    yes_round, no_round = _ROUND_TOP_WORDS.get(top_shape, (None, None))
    if yes_round:
        has["round_top"] = yes_round
        if a["round_top"]:
            nouns += ["oval table"]
    if no_round:
        lacks["round_top"] = no_round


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
    has_words, lacks_words = dict(HAS_WORDS), dict(LACKS_WORDS)
    extra: dict[str, list[str]] = {}
    if not a["pedestal"]:
        extra["leg_style"] = {"square": ["square legs"], "round": ["round legs", "thin round legs"], "tapered": ["tapered legs"]}[
            p["leg_style"]
        ]
    if any(k in p for k in STYLES):
        if _base(p) not in ("legs", "tripod"):
            extra.pop("leg_style", None)  # panels, trestles and boards have no legs to describe
        _style_words(p, a, nouns, extra, lacks_words)
        for k in list(extra):
            if k in has_words:
                has_words[k] = extra.pop(k)
    has = [has_words[k] for k in ATTRIBUTES if k in has_words and a[k]]
    has += list(extra.values())
    lacks = [lacks_words[k] for k in ATTRIBUTES if not a[k]]
    return compose(Description(nouns, adjectives, has, lacks), rng, n)


GENERATOR = register(
    Generator(
        "table",
        ATTRIBUTES,
        PARTS,
        CONFLICTS,
        sample_params,
        build,
        captions,
        sample_styles=sample_styles,
        styles=STYLES,
    )
)
