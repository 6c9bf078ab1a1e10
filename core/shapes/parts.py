"""Part builders shared by the furniture generators: legs, stretchers, bars.

Leg profiles (:data:`LEG_PROFILES`): the 1.1 world's "square", "round" and "tapered" give
exactly their 1.1 primitive; the styled world adds "turned" (a lathe-turned vase and bead
profile), "cabriole" (an S-curved leg: knee out, ankle in, a small pad foot) and
"splayed" (a round leg whose foot is pushed well out). A profiled leg is one
:class:`Chain`, a union of primitives with one part label, so every profile is still
one primitive to its callers.
"""

from __future__ import annotations

import numpy as np

from core.shapes.primitives import Box, Capsule, Chain, Cylinder, Primitive, RoundCone

LEG_STYLES = ("square", "round", "tapered")  # the 1.1 world's draw: keep this tuple as it is
LEG_PROFILES = (*LEG_STYLES, "turned", "cabriole", "splayed")
TAPER_RATIO = 0.6  # foot radius / top radius of a tapered leg
SPLAY_RATIO = 0.22  # how far a splayed leg's foot moves out, as a fraction of its height
SPLAY_TAPER = 0.75  # foot radius / top radius of a splayed leg

# Turned leg: (position along the leg from top 0 to foot 1, radius / thickness). A square
# pommel at the top, a bead, a neck, a vase that swells and tapers to the ankle, a small foot.
TURNED_KNOTS = (
    (0.00, 1.00),
    (0.16, 1.00),
    (0.20, 0.62),
    (0.25, 1.22),
    (0.30, 0.62),
    (0.36, 0.78),
    (0.55, 1.18),
    (0.82, 0.62),
    (0.90, 0.88),
    (0.95, 0.60),
    (1.00, 0.70),
)
TURNED_POMMEL = 0.16  # the square block at the top of a turned leg (fraction of its length)
# Cabriole leg: (position from top 0 to foot 1, outward offset / thickness, radius /
# thickness): the knee swells out under the seat, the ankle curves in, the foot steps out.
CABRIOLE_KNOTS = (
    (0.00, 0.00, 1.05),
    (0.10, 0.55, 1.15),
    (0.22, 0.95, 1.20),
    (0.36, 0.80, 1.00),
    (0.52, 0.20, 0.80),
    (0.68, -0.35, 0.64),
    (0.82, -0.55, 0.56),
    (0.92, -0.30, 0.60),
    (1.00, 0.25, 0.00),  # the foot pad's place; its radius is CABRIOLE_FOOT
)
CABRIOLE_FOOT = 0.95  # the pad foot's radius / thickness
CONE_STEEPEST = 0.9  # the largest radius step per length along a chain of round cones


def _outward(top: np.ndarray, foot: np.ndarray, outward=None) -> np.ndarray:
    """The horizontal unit direction a leg leans or curves to: away from the piece's centre.

    ``outward`` wins when given; else a leg that already leans (foot off its top) leans on,
    and a vertical leg goes out along its top's own direction from the vertical axis
    through the origin (furniture is centred there); a leg on that axis goes towards +z.
    """
    for v in (outward, foot - top, top):
        if v is None:
            continue
        h = np.array([v[0], 0.0, v[2]], dtype=float)
        n = float(np.linalg.norm(h))
        if n > 1e-9:
            return h / n
    return np.array([0.0, 0.0, 1.0])


def leg_axis(style: str, top, foot, outward=None) -> tuple[np.ndarray, np.ndarray]:
    """The (top, foot) a leg of ``style`` really stands on: a splayed leg moves its foot out."""
    top, foot = np.asarray(top, float), np.asarray(foot, float)
    if style == "splayed":
        foot = foot + SPLAY_RATIO * abs(top[1] - foot[1]) * _outward(top, foot, outward)
    return top, foot


def leg_point(style: str, top, foot, thickness: float, y: float, outward=None) -> np.ndarray:
    """The centre of a leg of ``style`` at height ``y`` (where a stretcher meets it)."""
    top, foot = leg_axis(style, top, foot, outward)
    base = along(top, foot, y)
    if style != "cabriole" or abs(top[1] - foot[1]) < 1e-12:
        return base
    s = float(np.clip((top[1] - y) / (top[1] - foot[1]), 0.0, 1.0))
    s_knots = [k[0] for k in CABRIOLE_KNOTS]
    offsets = [k[1] * thickness for k in CABRIOLE_KNOTS]
    return base + float(np.interp(s, s_knots, offsets)) * _outward(top, foot, outward)


def leg(style: str, top, foot, thickness: float, part: str, outward=None) -> Primitive:
    """A leg from ``top`` down to ``foot`` in one of :data:`LEG_PROFILES`.

    Square legs stay vertical (no splay); ``thickness`` is the half width (the radius of a
    round leg at its top). ``outward`` (a horizontal direction) says where a cabriole's
    knee and a splayed foot go; by default away from the vertical axis through the origin.
    The styled profiles rest on the floor at ``foot``'s height.
    """
    top, foot = np.asarray(top, float), np.asarray(foot, float)
    if style == "square":
        center = (top + foot) / 2
        half = np.array([thickness, abs(top[1] - foot[1]) / 2, thickness])
        return Box(center, half, part)
    if style == "round":
        return Cylinder(foot, top, thickness, part)
    if style == "tapered":
        return RoundCone(top, foot, thickness, thickness * TAPER_RATIO, part)
    if style == "splayed":
        top, foot = leg_axis(style, top, foot, outward)
        r_foot = thickness * SPLAY_TAPER
        # the end spheres stay inside the leg's span: under its top, on the floor
        height = max(abs(top[1] - foot[1]), 1e-12)
        a = top + min(thickness / height, 0.25) * (foot - top)
        b = foot + min(r_foot / height, 0.25) * (top - foot)
        return Chain((RoundCone(a, b, thickness, r_foot, part),), part)
    if style == "turned":
        return _turned(top, foot, thickness, part)
    if style == "cabriole":
        return _cabriole(top, foot, thickness, part, _outward(top, foot, outward))
    raise ValueError(f"unknown leg profile {style!r}: choose one of {', '.join(LEG_PROFILES)}")


def _cone_chain(points: list[np.ndarray], radii: list[float], part: str) -> list[Primitive]:
    """Round cones through ``points`` with ``radii``; a step in radius too steep for its
    length (one sphere swallowing the next, which has no cone) is eased to fit."""
    out: list[Primitive] = []
    radii = list(radii)
    for i in range(len(points) - 1):
        length = float(np.linalg.norm(points[i + 1] - points[i]))
        step = radii[i + 1] - radii[i]
        if abs(step) > CONE_STEEPEST * length:
            radii[i + 1] = radii[i] + np.sign(step) * CONE_STEEPEST * length
        out.append(RoundCone(points[i], points[i + 1], radii[i], radii[i + 1], part))
    return out


def _turned(top, foot, t, part) -> Chain:
    axis = foot - top
    height = max(float(np.linalg.norm(axis)), 1e-12)
    pieces: list[Primitive] = []
    knots = [(s, r * t) for s, r in TURNED_KNOTS]
    if np.hypot(axis[0], axis[2]) < 1e-9:  # a vertical leg keeps a square pommel where rails meet it
        y1 = top[1] + TURNED_POMMEL * axis[1]
        pieces.append(Box(np.array([top[0], (top[1] + y1) / 2, top[2]]), np.array([t, abs(y1 - top[1]) / 2, t]), part))
        knots = [(s, r) for s, r in knots if s >= TURNED_POMMEL]
    else:  # the top sphere stays below the leg's top
        knots[0] = (min(knots[0][1] / height, 0.5 * knots[1][0]), knots[0][1])
    # the foot's sphere rests on the floor
    knots[-1] = (max(1.0 - knots[-1][1] / height, 0.5 * (knots[-2][0] + 1.0)), knots[-1][1])
    pieces += _cone_chain([top + s * axis for s, _ in knots], [r for _, r in knots], part)
    return Chain(tuple(pieces), part)


def _cabriole(top, foot, t, part, out) -> Chain:
    length = max(float(np.linalg.norm(foot - top)), 1e-12)
    s_knots = [k[0] for k in CABRIOLE_KNOTS]
    s_knots[0] = min(CABRIOLE_KNOTS[0][2] * t / length, 0.5 * s_knots[1])  # the knee block stays under the top
    pts = [top + s * (foot - top) + d * t * out for s, (_, d, _) in zip(s_knots, CABRIOLE_KNOTS, strict=True)]
    radii = [r * t for _, _, r in CABRIOLE_KNOTS]
    pad_r, pad_h = CABRIOLE_FOOT * t, 0.5 * CABRIOLE_FOOT * t
    pad, pad_top = pts[-1], pts[-1] + np.array([0.0, pad_h, 0.0])
    # the ankle runs down into a small flat pad foot standing on the floor
    pieces = _cone_chain([*pts[:-1], pad_top], [*radii[:-1], 0.6 * pad_r], part)
    pieces.append(Cylinder(pad, pad_top, pad_r, part))
    return Chain(tuple(pieces), part)


def bar(a, b, radius: float, part: str) -> Primitive:
    """A round bar between two points (stretchers, spindles, rails)."""
    return Cylinder(np.asarray(a, float), np.asarray(b, float), radius, part)


def along(p0, p1, y: float) -> np.ndarray:
    """The point at height ``y`` on the segment p0-p1 (a splayed leg's axis)."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    if abs(p1[1] - p0[1]) < 1e-12:
        return p0.copy()
    t = (y - p0[1]) / (p1[1] - p0[1])
    return p0 + t * (p1 - p0)


def stretchers(
    legs: list[tuple[np.ndarray, np.ndarray]],
    y: float,
    radius: float,
    style: str,
    part: str,
    profile: str | None = None,
    thickness: float = 0.0,
):
    """Bars between four legs at height ``y``.

    ``legs`` are (top, foot) pairs ordered front-left, front-right, back-left, back-right.
    Style "H": two side bars and one cross bar; "box": a ring of four bars. With a leg
    ``profile`` (and the legs' ``thickness``) the bars meet the legs where that profile
    really is (a splayed foot, a cabriole's curve); without one, on the straight axis.
    """
    if profile is None:
        fl, fr, bl, br = (along(t, f, y) for t, f in legs)
    else:
        fl, fr, bl, br = (leg_point(profile, t, f, thickness, y) for t, f in legs)
    if style == "H":
        mid_l, mid_r = (fl + bl) / 2, (fr + br) / 2
        return [bar(fl, bl, radius, part), bar(fr, br, radius, part), bar(mid_l, mid_r, radius, part)]
    return [
        bar(fl, fr, radius, part),
        bar(bl, br, radius, part),
        bar(fl, bl, radius, part),
        bar(fr, br, radius, part),
    ]


def arc_chain(points: np.ndarray, radius: float, part: str) -> list[Primitive]:
    """A curved rod as a chain of capsules through ``points`` (rockers, rails)."""
    return [Capsule(points[i], points[i + 1], radius, part) for i in range(len(points) - 1)]


def uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def choice(rng: np.random.Generator, options):
    return options[int(rng.integers(len(options)))]
