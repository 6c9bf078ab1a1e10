"""Part builders shared by the furniture generators: legs, stretchers, bars."""

from __future__ import annotations

import numpy as np

from core.shapes.primitives import Box, Capsule, Cylinder, Primitive, RoundCone

LEG_STYLES = ("square", "round", "tapered")
TAPER_RATIO = 0.6  # foot radius / top radius of a tapered leg


def leg(style: str, top, foot, thickness: float, part: str) -> Primitive:
    """A leg from ``top`` down to ``foot``; square legs stay vertical (no splay)."""
    top, foot = np.asarray(top, float), np.asarray(foot, float)
    if style == "square":
        center = (top + foot) / 2
        half = np.array([thickness, abs(top[1] - foot[1]) / 2, thickness])
        return Box(center, half, part)
    if style == "round":
        return Cylinder(foot, top, thickness, part)
    return RoundCone(top, foot, thickness, thickness * TAPER_RATIO, part)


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


def stretchers(legs: list[tuple[np.ndarray, np.ndarray]], y: float, radius: float, style: str, part: str):
    """Bars between four legs at height ``y``.

    ``legs`` are (top, foot) pairs ordered front-left, front-right, back-left, back-right.
    Style "H": two side bars and one cross bar; "box": a ring of four bars.
    """
    fl, fr, bl, br = (along(t, f, y) for t, f in legs)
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
