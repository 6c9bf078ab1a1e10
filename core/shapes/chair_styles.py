"""The styled chair world (2.0): leg profiles, backs, seat shapes and bases (legs, sled,
cantilever, stool), built on the 1.1 chair's parts (:mod:`core.shapes.chair_parts`), and the
words its captions add.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from core.shapes.chair_parts import LACKS_WORDS, LEG_WORDS, ROCKER_SEGMENTS, plain_armrests, swivel
from core.shapes.parts import arc_chain, bar, leg, leg_axis, leg_point, stretchers, uniform
from core.shapes.primitives import Box, Cylinder, Primitive, Slab, Torus, rotation

STYLES = {
    "leg_profile": ("straight", "tapered", "turned", "cabriole", "splayed"),
    "back_style": ("panel", "ladder", "slats", "splat", "windsor"),
    "seat_shape": ("square", "rounded_front", "round"),
    "base_style": ("legs", "sled", "cantilever", "stool"),
}
STYLE_WEIGHTS = {
    "leg_profile": (0.32, 0.14, 0.2, 0.14, 0.2),
    "back_style": (0.3, 0.2, 0.17, 0.13, 0.2),
    "seat_shape": (0.5, 0.25, 0.25),
    "base_style": (0.45, 0.17, 0.15, 0.23),
}
STOOL_SEAT_WEIGHTS = (0.25, 0.15, 0.6)  # stools are mostly round
# what a record that names only some styles (with_style on a 1.1 record) builds with
STYLE_DEFAULTS = {
    "leg_profile": "straight",
    "back_style": "panel",
    "seat_shape": "square",
    "base_style": "legs",
    "n_rails": 3,
    "n_slats": 4,
    "rail_h": 0.045,
    "splat_w": 0.38,
    "crest_bow": 0.025,
    "crest_arch": 0.02,
    "front_round": 0.7,
    "tube_r": 0.012,
    "sled_lean": 0.03,
    "stool_h": 0.68,
    "stool_back_h": 0.14,
}
ROUND_SEAT_BACK = 0.72  # a round seat's back stands this far back, as a fraction of its radius
STOOL_BACK_SPAN = 0.9  # a stool's rest ring spans this fraction of its radius either side
STOOL_TALL = 0.6  # share of tall_extra a stool's backrest grows by with tall_back
STOOL_SPLAY = 0.035  # extra splay of a stool's legs per metre of seat height
SPINDLE_FOOT = 0.3  # a curved back's spindles meet the seat this fraction of the bow back
SPLAT_PROFILE = (0.55, 0.62, 0.8, 0.96, 1.0, 0.9, 0.7, 0.55, 0.6, 0.8)  # width, bottom to top
SPLAT_SEGMENTS = 16  # stacked boards that make the splat's outline
CURVE_SEGMENTS = 8  # flat boards that make a curved rail across the whole back
ROCKER_MIN_HALF = 0.16  # a rocker bends as if its feet were at least this far apart
FILLET = 0.05  # bend radius of tubular frames (metres)
FILLET_POINTS = 4


def _weighted(rng: np.random.Generator, options: tuple, weights: tuple):
    return options[int(rng.choice(len(options), p=np.asarray(weights) / np.sum(weights)))]


def sample_styles(rng: np.random.Generator) -> dict:
    """The styled world's chair styles, drawn from their own stream (see world.generate)."""
    out: dict = {name: _weighted(rng, STYLES[name], STYLE_WEIGHTS[name]) for name in ("leg_profile", "back_style", "base_style")}
    seat_weights = STOOL_SEAT_WEIGHTS if out["base_style"] == "stool" else STYLE_WEIGHTS["seat_shape"]
    out["seat_shape"] = _weighted(rng, STYLES["seat_shape"], seat_weights)
    out.update(
        n_rails=int(rng.integers(2, 5)),
        n_slats=int(rng.integers(3, 6)),
        rail_h=uniform(rng, 0.035, 0.06),
        splat_w=uniform(rng, 0.3, 0.45),
        crest_bow=uniform(rng, 0.015, 0.04),
        crest_arch=uniform(rng, 0.0, 0.04),
        front_round=uniform(rng, 0.55, 0.9),
        tube_r=uniform(rng, 0.01, 0.015),
        sled_lean=uniform(rng, 0.0, 0.06),
        stool_h=uniform(rng, 0.6, 0.76) if rng.random() < 0.6 else uniform(rng, 0.44, 0.52),
        stool_back_h=uniform(rng, 0.1, 0.18),
    )
    return out


def is_styled(p: Mapping) -> bool:
    return any(name in p for name in STYLES)


def style_params(p: Mapping) -> dict:
    """The record's params with style defaults filled in; a stool raises the seat."""
    q = {**STYLE_DEFAULTS, **p}
    if q["base_style"] == "stool":
        q["seat_h"] = q["stool_h"]
    return q


def _seat_radius(q: Mapping) -> float:
    return (q["seat_w"] + q["seat_d"]) / 4 + 0.02


def _front_radius(q: Mapping) -> float:
    return q["front_round"] * min(q["seat_w"], q["seat_d"]) / 2


def _seat_half_width(q: Mapping, z: float) -> float:
    """Half the seat's width at depth ``z`` (front +z): where arms and backs may stand."""
    w, d = q["seat_w"], q["seat_d"]
    if q["seat_shape"] == "round":
        r = _seat_radius(q)
        return float(np.sqrt(max(r * r - z * z, 0.0)))
    if q["seat_shape"] == "rounded_front":
        rc = _front_radius(q)
        dz = z - (d / 2 - rc)
        if dz > 0:
            return w / 2 - rc + float(np.sqrt(max(rc * rc - dz * dz, 0.0)))
    return w / 2


def _seat(q: Mapping) -> list[Primitive]:
    w, d, t = q["seat_w"], q["seat_d"], q["seat_t"]
    y = q["seat_h"] - t / 2
    corner = min(q["seat_corner"], w / 2, d / 2)
    if q["seat_shape"] == "round":
        r = _seat_radius(q)
        return [Slab(np.array([0.0, y, 0.0]), np.array([r, t / 2, r]), "seat", r)]
    if q["seat_shape"] == "rounded_front":
        rc = _front_radius(q)
        back_d = (rc + 0.01) / 2  # a square-cornered strip at the back under the rounded slab
        return [
            Slab(np.array([0.0, y, 0.0]), np.array([w / 2, t / 2, d / 2]), "seat", rc),
            Slab(np.array([0.0, y, -d / 2 + back_d]), np.array([w / 2, t / 2, back_d]), "seat", min(corner, back_d)),
        ]
    return [Slab(np.array([0.0, y, 0.0]), np.array([w / 2, t / 2, d / 2]), "seat", corner)]


def _cushion(q: Mapping) -> list[Primitive]:
    ct, w, d = q["cushion_t"], q["seat_w"], q["seat_d"]
    y = q["seat_h"] + ct / 2 - 0.01
    if q["seat_shape"] == "round":
        r = _seat_radius(q) - 0.015
        edge = 0.45 * ct
        return [
            Slab(np.array([0.0, y, 0.0]), np.array([r - edge, ct / 2, r - edge]), "cushion", r - edge),
            Torus(np.array([0.0, y, 0.0]), r - edge, ct / 2, "cushion"),
        ]
    if q["seat_shape"] == "rounded_front":
        rc = max(_front_radius(q) - 0.015, 0.0)
        return [Slab(np.array([0.0, y, 0.005]), np.array([w / 2 - 0.015, ct / 2, d / 2 - 0.01]), "cushion", rc)]
    return [Box(np.array([0, y, 0.005]), np.array([w / 2 - 0.015, ct / 2, d / 2 - 0.01]), "cushion", rounding=0.45 * ct)]


def _leg_xz(q: Mapping) -> list[tuple[float, float]]:
    """Where the legs meet the seat (x, z), front-left, front-right, back-left, back-right."""
    t, inset, w, d = q["leg_t"], q["leg_inset"], q["seat_w"], q["seat_d"]
    x, z = w / 2 - inset - t, d / 2 - inset - t
    if q["seat_shape"] == "round":
        c = (_seat_radius(q) - inset - t) / np.sqrt(2.0)
        return [(sx * c, sz * c) for sz in (1, -1) for sx in (-1, 1)]
    xf, zf = x, z
    if q["seat_shape"] == "rounded_front":  # the front legs move in along the corner's diagonal
        rc = _front_radius(q)
        reach = max(rc - inset - t, 0.0) / np.sqrt(2.0)
        xf, zf = min(x, w / 2 - rc + reach), min(z, d / 2 - rc + reach)
    return [(-xf, zf), (xf, zf), (-x, -z), (x, -z)]


def _leg_name(q: Mapping) -> str:
    """The parts.leg profile a styled chair's legs are built with."""
    profile = q["leg_profile"]
    if profile == "straight":
        return "round" if q["leg_style"] == "round" else "square"
    return profile


def _styled_legs(q: Mapping) -> list[tuple[np.ndarray, np.ndarray]]:
    """(top, foot) handed to parts.leg for the four legs (a splayed profile splays itself)."""
    name = _leg_name(q)
    splay = q["leg_splay"] if name in ("round", "tapered", "turned") else 0.0
    if q["base_style"] == "stool" and name != "square" and name != "cabriole":
        splay += STOOL_SPLAY * q["seat_h"]
    y_top = q["seat_h"] - q["seat_t"] / 2
    out = []
    for x, z in _leg_xz(q):
        top = np.array([x, y_top, z])
        out.append((top, np.array([x + np.sign(x) * splay, 0.0, z + np.sign(z) * splay])))
    return out


def _stretcher_y(q: Mapping) -> float:
    """Stretchers rise with a stool's seat (a bar stool's footrest)."""
    return q["stretcher_h"] * (q["seat_h"] / 0.44 if q["base_style"] == "stool" else 1.0)


def _leg_base(q: Mapping, a: Mapping[str, bool]) -> list[Primitive]:
    name, t = _leg_name(q), q["leg_t"]
    legs = _styled_legs(q)
    prims: list[Primitive] = [leg(name, top, foot, t, "leg") for top, foot in legs]
    if a["stretchers"]:
        y, r = _stretcher_y(q), 0.55 * t
        if q["base_style"] == "stool" and q["seat_shape"] == "round" and q["stretcher_style"] == "box":
            # a footrest ring through the four legs (the legs stand on a square, so one radius)
            centre = leg_point(name, *legs[0], t, y)
            prims.append(Torus(np.array([0.0, y, 0.0]), float(np.hypot(centre[0], centre[2])), r, "stretcher"))
        else:
            prims += stretchers(legs, y, r, q["stretcher_style"], "stretcher", profile=name, thickness=t)
    if a["rockers"]:
        feet = [leg_axis(name, top, foot)[1] for top, foot in legs]
        radius = 0.6 * t + 0.008
        for front, back in ((feet[0], feet[2]), (feet[1], feet[3])):
            prims += _rocker(q, front, back, radius)
    return prims


def _rocker(q: Mapping, front: np.ndarray, back: np.ndarray, radius: float, sink: float = 0.0) -> list[Primitive]:
    """A curved rocker under two feet (or a runner's ends): it touches them, dips between."""
    zc, half = (front[2] + back[2]) / 2, (front[2] - back[2]) / 2
    k = q["rocker_dip"] / max(half, ROCKER_MIN_HALF) ** 2  # short runners do not curl up
    zs = np.linspace(-(half + q["rocker_ext"]), half + q["rocker_ext"], ROCKER_SEGMENTS + 1)
    xs = back[0] + (zs + half) / (2 * half) * (front[0] - back[0])
    ys = k * (zs**2 - half**2) - radius + sink
    return arc_chain(np.column_stack([xs, ys, zc + zs]), radius, "rocker")


def _fillet(points: list[np.ndarray], radius: float, closed: bool) -> np.ndarray:
    """A polyline with each corner rounded by a quadratic arc (bent tube frames)."""
    pts = [np.asarray(v, float) for v in points]
    n = len(pts)
    out: list[np.ndarray] = []
    corners = range(n) if closed else range(1, n - 1)
    if not closed:
        out.append(pts[0])
    for i in corners:
        prev, cur, nxt = pts[i - 1], pts[i], pts[(i + 1) % n]
        d = min(radius, 0.45 * float(np.linalg.norm(prev - cur)), 0.45 * float(np.linalg.norm(nxt - cur)))
        t1 = cur + d * (prev - cur) / np.linalg.norm(prev - cur)
        t2 = cur + d * (nxt - cur) / np.linalg.norm(nxt - cur)
        for s in np.linspace(0.0, 1.0, FILLET_POINTS + 1):
            out.append((1 - s) ** 2 * t1 + 2 * s * (1 - s) * cur + s**2 * t2)
    out.append(out[0] if closed else pts[-1])
    return np.array(out)


def _frame_ends(q: Mapping) -> tuple[float, float, float, float, float]:
    """x of a tube frame's sides, z of its front and back, the tube radius and its top y."""
    xz = _leg_xz(q)
    x = max(abs(xz[2][0]), abs(xz[0][0]))
    r = q["tube_r"]
    return x, xz[0][1], -xz[2][1], r, q["seat_h"] - q["seat_t"] - 0.6 * r


def _sled(q: Mapping, a: Mapping[str, bool]) -> list[Primitive]:
    """Two side loops: a runner on the floor, uprights leaning in, a bar under the seat."""
    x, zf, zb, r, y_top = _frame_ends(q)
    lean = q["sled_lean"]
    prims: list[Primitive] = []
    uprights = []
    for sx in (-1, 1):
        loop = [
            np.array([sx * x, y_top, zf]),
            np.array([sx * x, r, zf + lean]),
            np.array([sx * x, r, -zb - lean]),
            np.array([sx * x, y_top, -zb]),
        ]
        prims += arc_chain(_fillet(loop, FILLET, closed=True), r, "leg")
        uprights.append((loop[0], loop[1], loop[3], loop[2]))
    (fl_t, fl_f, bl_t, bl_f), (fr_t, fr_f, br_t, br_f) = uprights
    if a["stretchers"]:
        legs = [(fl_t, fl_f), (fr_t, fr_f), (bl_t, bl_f), (br_t, br_f)]
        prims += stretchers(legs, q["stretcher_h"] + r, 0.8 * r, q["stretcher_style"], "stretcher")
    if a["rockers"]:  # rockers under the runners, touching their ends
        for front, back in ((fl_f, bl_f), (fr_f, br_f)):  # where the runner's flat part ends
            ends = (front - np.array([0.0, r, FILLET]), back - np.array([0.0, r, -FILLET]))
            prims += _rocker(q, *ends, r + 0.004, sink=0.5 * r)
    return prims


def _cantilever(q: Mapping, a: Mapping[str, bool]) -> list[Primitive]:
    """One bent tube: under the seat, down at the front, back along the floor, across."""
    x, zf, zb, r, y_top = _frame_ends(q)
    z_seat, z_front = -0.55 * zb, zf + q["sled_lean"]
    side = [(y_top, z_seat), (y_top, zf), (r, z_front), (r, -zb)]
    path = [np.array([-x, y, z]) for y, z in side] + [np.array([x, y, z]) for y, z in side[::-1]]
    prims: list[Primitive] = arc_chain(_fillet(path, 1.5 * FILLET, closed=False), r, "leg")
    if a["stretchers"]:
        y = q["stretcher_h"] + r
        s = (y_top - y) / (y_top - r)
        zs = zf + s * (z_front - zf)
        prims.append(bar([-x, y, zs], [x, y, zs], 0.8 * r, "stretcher"))
        if q["stretcher_style"] == "box":  # and one across under the seat
            zm = (zf + z_seat) / 2
            prims.append(bar([-x, y_top, zm], [x, y_top, zm], 0.8 * r, "stretcher"))
    if a["rockers"]:
        for sx in (-1, 1):
            ends = np.array([sx * x, 0.0, z_front - 1.5 * FILLET]), np.array([sx * x, 0.0, -zb + 1.5 * FILLET])
            prims += _rocker(q, *ends, r + 0.004, sink=0.5 * r)
    return prims


@dataclass(frozen=True)
class _BackFrame:
    """Where a styled back stands: its half width, the pivot on the seat, tilt, bow, arch."""

    hw: float
    pivot: np.ndarray
    rot: np.ndarray
    bow: float  # how far the middle of a curved back sits behind its ends
    arch: float  # how far the middle of a curved crest rises above its ends
    height: float
    ring: float = 0.0  # a stool's rest follows a circle of this radius round the seat's centre
    spindle_foot: float = SPINDLE_FOOT  # spindles meet the seat this fraction of the bow back

    def bend(self, x: float) -> float:
        if self.ring:
            return -(np.sqrt(self.ring**2 - x * x) - np.sqrt(self.ring**2 - self.hw**2))
        return -self.bow * (1.0 - (x / self.hw) ** 2)

    def rise(self, x: float) -> float:
        return self.arch * (1.0 - (x / self.hw) ** 2)

    def at(self, x: float, y: float, z: float = 0.0) -> np.ndarray:
        """A point of the back's own frame (x across, y up its face) on the curved surface."""
        return self.pivot + self.rot @ np.array([x, y, z + self.bend(x)])


def _back_frame(q: Mapping, a: Mapping[str, bool]) -> _BackFrame:
    w, d, t = q["seat_w"], q["seat_d"], q["back_t"]
    curved = q["back_style"] == "windsor"
    if q["base_style"] == "stool":  # a low rest ring round the back of the seat
        ring = (_seat_radius(q) if q["seat_shape"] == "round" else min(w, d) / 2) - t
        hw = STOOL_BACK_SPAN * ring
        end_z = -float(np.sqrt(ring**2 - hw**2))
        height = q["stool_back_h"] + (STOOL_TALL * q["tall_extra"] if a["tall_back"] else 0.0)
        pivot = np.array([0.0, q["seat_h"], end_z])
        return _BackFrame(hw, pivot, rotation(pitch=-q["back_tilt"]), ring + end_z, 0.0, height, ring, 1.0)
    if q["seat_shape"] == "round":
        r = _seat_radius(q)
        z = -ROUND_SEAT_BACK * r + t
        hw = _seat_half_width(q, z - t)
    else:
        z, hw = -d / 2 + t, w / 2
    height = q["back_h"] + (q["tall_extra"] if a["tall_back"] else 0.0)
    bow, arch = (q["crest_bow"], q["crest_arch"]) if curved else (0.0, 0.0)
    return _BackFrame(hw, np.array([0.0, q["seat_h"], z]), rotation(pitch=-q["back_tilt"]), bow, arch, height)


def _board(fr: _BackFrame, x0: float, x1: float, y0: float, y1: float, thick: float, arch: bool = False) -> list[Primitive]:
    """A flat board on the back's face from x0 to x1 and y0 to y1, in segments if curved."""
    if fr.bow == 0.0:
        centre = fr.at((x0 + x1) / 2, (y0 + y1) / 2)
        return [Box(centre, np.array([(x1 - x0) / 2, (y1 - y0) / 2, thick]), "back", fr.rot)]
    n = max(1, int(np.ceil(CURVE_SEGMENTS * (x1 - x0) / (2 * fr.hw))))
    xs = np.linspace(x0, x1, n + 1)
    out: list[Primitive] = []
    for xa, xb in itertools.pairwise(xs):
        # each segment is the chord of the bow (and of the crest's arch), upright on the face
        ya, yb = (fr.rise(xa), fr.rise(xb)) if arch else (0.0, 0.0)
        step = np.array([xb - xa, yb - ya, fr.bend(xb) - fr.bend(xa)])
        chord = float(np.linalg.norm(step))
        u = step / chord
        up = np.array([0.0, 1.0, 0.0]) - u[1] * u
        up /= np.linalg.norm(up)
        local = np.array([(xa + xb) / 2, (y0 + y1 + ya + yb) / 2, (fr.bend(xa) + fr.bend(xb)) / 2])
        rot = fr.rot @ np.column_stack([u, up, np.cross(u, up)])
        half = np.array([chord / 2 + 0.6 * thick, (y1 - y0) / 2, thick])
        out.append(Box(fr.pivot + fr.rot @ local, half, "back", rot))
    return out


def _holed_board(fr: _BackFrame, x0, x1, y0, y1, thick, q: Mapping, scale: float = 1.0) -> list[Primitive]:
    """A board with a rectangular opening in it (back_hole): four boards round the hole."""
    ow = q["hole_w"] * (x1 - x0) / 2
    oh = float(np.clip(scale * q["hole_h"], 0.3, 0.75)) * (y1 - y0)
    xm, ym = (x0 + x1) / 2, (y0 + y1) / 2 + 0.05 * (y1 - y0)
    h0, h1 = ym - oh / 2, ym + oh / 2
    return [
        *_board(fr, x0, xm - ow, y0, y1, thick),
        *_board(fr, xm + ow, x1, y0, y1, thick),
        *_board(fr, xm - ow, xm + ow, h1, y1, thick),
        *_board(fr, xm - ow, xm + ow, y0, h0, thick),
    ]


def _spindles(
    fr: _BackFrame, n: int, x_in: float, y0: float, y1: float, radius: float, to_crest: bool = False
) -> list[Primitive]:
    """``n`` round spindles across the back between heights y0 and y1."""
    out: list[Primitive] = []
    for x in np.linspace(-x_in, x_in, n + 2)[1:-1]:
        foot = fr.at(x, y0, (fr.spindle_foot - 1.0) * fr.bend(x)) if y0 <= 0.0 else fr.at(x, y0)
        top = fr.at(x, y1 + (fr.rise(x) if to_crest else 0.0))
        out.append(bar(foot, top, radius, "back"))
    return out


def _styled_back(q: Mapping, a: Mapping[str, bool]) -> list[Primitive]:
    """The back in its style; spindles, a hole and a tall back change its filling and height."""
    style = "windsor" if q["base_style"] == "stool" else q["back_style"]
    fr = _back_frame(q, a)
    h, t, f, hw = fr.height, q["back_t"], q["frame_t"], fr.hw
    y0 = -0.4 * q["seat_t"]  # posts and boards standing on the seat reach into it
    if style == "panel":
        if a["back_spindles"]:
            rail = max(0.12 * h, 0.035)
            return [
                *_board(fr, -hw, -hw + 2 * f, 0.0, h, t),
                *_board(fr, hw - 2 * f, hw, 0.0, h, t),
                *_board(fr, -hw, hw, h - rail, h, t),
                *_board(fr, -hw, hw, 0.0, 0.03, t),
                *_spindles(fr, q["n_spindles"], hw - 2 * f, 0.0, h - rail / 2, 0.6 * f),
            ]
        if a["back_hole"]:
            return _holed_board(fr, -hw, hw, 0.0, h, t, q)
        return _board(fr, -hw, hw, 0.0, h, t)
    post_t = min(t, 1.3 * f)
    rh = min(q["rail_h"], 0.12 * h)
    inner = hw - 2 * f  # the posts' inner faces
    if style == "windsor":
        # round posts, a bowed crest rail (rising in the middle), and under it a bent
        # panel, a fan of spindles, or a bent panel with an opening
        crest = min(max(1.6 * q["rail_h"], 0.05), 0.45 * h)
        prims: list[Primitive] = [
            bar(fr.at(sx * (hw - f), y0), fr.at(sx * (hw - f), h - 0.3 * crest), 0.9 * f, "back") for sx in (-1, 1)
        ]  # the posts end inside the crest rail
        prims += _board(fr, -hw, hw, h - crest, h, max(0.7 * post_t, 0.9 * f), arch=True)
        lo, hi = 0.3 * h, h - 0.7 * crest
        if a["back_spindles"]:
            prims += _spindles(fr, q["n_spindles"] + 2, inner, 0.0, h - crest / 2, 0.45 * f, to_crest=True)
        elif a["back_hole"]:
            prims += _holed_board(fr, -hw + f, hw - f, lo, hi, 0.45 * t, q, scale=1.4)
        else:
            prims += _board(fr, -hw + f, hw - f, lo, hi, 0.45 * t)
        return prims
    prims = [*_board(fr, -hw, -hw + 2 * f, y0, h, post_t), *_board(fr, hw - 2 * f, hw, y0, h, post_t)]
    span = (-hw + f, hw - f)  # rails reach into the posts
    if style == "ladder":
        if a["back_spindles"]:
            low = 0.22 * h
            prims += _board(fr, *span, h - 1.4 * rh, h, 0.55 * post_t)
            prims += _board(fr, *span, low, low + 0.8 * rh, 0.55 * post_t)
            prims += _spindles(fr, q["n_spindles"], inner, low + 0.4 * rh, h - 0.7 * rh, 0.5 * f)
        elif a["back_hole"]:
            low = 0.2 * h
            prims += _board(fr, *span, low, low + 0.8 * rh, 0.55 * post_t)
            prims += _holed_board(fr, *span, 0.45 * h, h, 0.55 * post_t, q, scale=1.4)
        else:
            for y in np.linspace(0.4 * h, h - rh, q["n_rails"]):
                prims += _board(fr, *span, y, y + rh, 0.55 * post_t)
        return prims
    crest_lo = h - 1.3 * rh
    prims += _board(fr, *span, crest_lo, h, 0.6 * post_t)
    if style == "slats":
        low, top = 0.1 * h, 0.1 * h + 0.8 * rh
        prims += _board(fr, *span, low, top, 0.6 * post_t)
        if a["back_spindles"]:
            prims += _spindles(fr, q["n_spindles"], inner, (low + top) / 2, (crest_lo + h) / 2, 0.5 * f)
        elif a["back_hole"]:
            prims += _holed_board(fr, *span, top - 0.01, crest_lo + 0.01, 0.45 * post_t, q, scale=1.3)
        else:
            pitch = 2 * inner / q["n_slats"]
            for k in range(q["n_slats"]):
                x = -inner + (k + 0.5) * pitch
                prims += _board(fr, x - 0.3 * pitch, x + 0.3 * pitch, (low + top) / 2, (crest_lo + h) / 2, 0.45 * post_t)
        return prims
    # splat: one shaped board down the middle from the crest rail to the seat
    if a["back_spindles"]:
        return prims + _spindles(fr, q["n_spindles"], inner, 0.0, (crest_lo + h) / 2, 0.5 * f)
    ys = np.linspace(y0, (crest_lo + h) / 2, SPLAT_SEGMENTS + 1)
    knots = np.linspace(0.0, 1.0, len(SPLAT_PROFILE))
    half_w = q["splat_w"] * hw
    for k in range(SPLAT_SEGMENTS):
        s = (k + 0.5) / SPLAT_SEGMENTS
        sw = float(np.interp(s, knots, SPLAT_PROFILE)) * half_w
        lo, hi = ys[k], ys[k + 1] + 0.004
        pierced = a["back_hole"] and 0.3 < s < 0.75
        if pierced:  # a pierced splat: the middle of the board opens
            ow = 0.5 * sw
            prims += _board(fr, -sw, -ow, lo, hi, 0.5 * post_t) + _board(fr, ow, sw, lo, hi, 0.5 * post_t)
        else:
            prims += _board(fr, -sw, sw, lo, hi, 0.5 * post_t)
    return prims


def _styled_armrests(q: Mapping) -> list[Primitive]:
    """Armrests that stand on the seat's own outline (a round seat's arms move in)."""
    if q["seat_shape"] == "square":
        return plain_armrests(q)
    d, at, y = q["seat_d"], q["arm_t"], q["seat_h"] + q["arm_h"]
    reach = 0.55 * _seat_radius(q) if q["seat_shape"] == "round" else d / 2 - 0.5 * _front_radius(q)
    back = -reach if q["seat_shape"] == "round" else -d / 2
    x = _seat_half_width(q, reach) - at
    prims: list[Primitive] = []
    for sx in (-1, 1):
        if q["arm_style"] == "panel":
            centre = np.array([sx * x, q["seat_h"] + q["arm_h"] / 2, (reach + back) / 2])
            prims.append(Box(centre, np.array([at, q["arm_h"] / 2 + at, (reach - back) / 2]), "armrest"))
        else:
            post_z = reach - 0.04
            px = sx * (_seat_half_width(q, post_z) - 1.5 * at)
            prims.append(
                Box(np.array([px, y, (reach + back) / 2]), np.array([1.3 * at, 0.7 * at, (reach - back) / 2 + 0.02]), "armrest")
            )
            prims.append(Cylinder(np.array([px, q["seat_h"] - 0.01, post_z]), np.array([px, y, post_z]), 0.8 * at, "armrest"))
    return prims


def build_styled(p: Mapping, a: Mapping[str, bool]) -> list[Primitive]:
    q = style_params(p)
    prims: list[Primitive] = [*_seat(q), *_styled_back(q, a)]
    if a["swivel_base"]:
        prims += swivel(q)
    elif q["base_style"] == "sled":
        prims += _sled(q, a)
    elif q["base_style"] == "cantilever":
        prims += _cantilever(q, a)
    else:
        prims += _leg_base(q, a)
    if a["armrests"]:
        prims += _styled_armrests(q)
    if a["cushion"]:
        prims += _cushion(q)
    return prims


_BACK_WORDS = {  # what a styled back shows when neither spindles nor a hole replace its filling
    "ladder": ["a ladder back", "horizontal rails in the back", "a rail back"],
    "slats": ["vertical slats in the back", "a slatted back", "a slat back"],
    "splat": ["a central splat", "a shaped splat in the back", "a vase-shaped splat"],
}
_CREST_WORDS = ["a curved crest rail", "a bowed top rail", "a curved top rail"]
_STOOL_BACK_WORDS = ["a low backrest", "a low back rest ring", "a low curved backrest"]
_STOOL_TALL_BACK_WORDS = ["a curved backrest ring", "a backrest ring", "a curved backrest"]
_SEAT_WORDS = {
    "rounded_front": ["a rounded front edge", "a rounded seat front"],
    "round": ["a round seat", "a disc seat", "a circular seat"],
}
_BASE_WORDS = {
    "sled": ["a sled base", "tubular sled legs", "floor runners"],
    "cantilever": ["a cantilever frame", "a tubular cantilever base", "a bent tube frame"],
}
HIGH_STOOL = 0.58  # a stool whose seat is higher than this (metres) is a bar stool


def style_words(q: Mapping, a: Mapping[str, bool]) -> tuple[list[str], list[list[str]], list[list[str]]]:
    """Nouns, adjectives and part phrases the styles add to a styled record's captions."""
    nouns: list[str] = []
    adjectives: list[list[str]] = []
    has: list[list[str]] = []
    base, back = q["base_style"], q["back_style"]
    plain_back = not (a["back_spindles"] or a["back_hole"])
    if base == "stool":
        high = q["seat_h"] > HIGH_STOOL
        nouns += ["stool", "bar stool" if high else "low stool"]
        if high:
            adjectives.append(["tall", "high"])
        has.append(_STOOL_TALL_BACK_WORDS if a["tall_back"] else _STOOL_BACK_WORDS)
    elif back == "windsor":
        has.append(_CREST_WORDS)
    elif back in _BACK_WORDS and plain_back:
        has.append(_BACK_WORDS[back])
        nouns += {"ladder": ["ladder-back chair"], "slats": ["slat-back chair"], "splat": ["splat-back chair"]}[back]
    if q["seat_shape"] in _SEAT_WORDS:
        has.append(_SEAT_WORDS[q["seat_shape"]])
    if not a["swivel_base"]:
        if base in _BASE_WORDS:
            has.append(_BASE_WORDS[base])
            nouns += ["sled chair"] if base == "sled" else ["cantilever chair", "tubular steel chair"]
        else:
            has.append(LEG_WORDS[_leg_name(q)])
    return nouns, adjectives, has


def styled_lacks(q: Mapping, k: str) -> list[str]:
    """What a styled chair lacks, in words that stay true of its styles."""
    tubes = q["base_style"] in _BASE_WORDS
    if k == "back_spindles" and (q["base_style"] == "stool" or q["back_style"] in _BACK_WORDS):
        return ["without spindles", "no spindles in the back"]
    if k == "swivel_base" and tubes:
        return ["without a swivel base", "no wheels"]
    if k == "rockers" and tubes:
        return ["no rockers", "without rockers", "runners standing on the floor"]
    return LACKS_WORDS[k]
