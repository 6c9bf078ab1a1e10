"""Car generator: body, hood, cabin, wheels, and seven optional parts.

Units are metres before normalisation; the floor is y = 0, the front points to +z.
The body is a rear block plus a hood block of the same section, so ``long_hood`` only
lengthens the front.

Styles (the styled world, :data:`STYLES`): ``body`` is the 1.1 "sedan" (a roof block on a
three-box body), a "hatchback" (short, its roof running to a raked tailgate), an "suv"
(tall, boxy, big wheels, an upright tail), a "van" (a short hood and cab before a tall
cargo box, ambulance-like) or a "coupe" (low, long hood, a fastback roof). Drawn from
the side, the new cabins are one raked greenhouse (:func:`side_prism`). Continuous
styles: ``hood_scale`` (hood length), ``wheel_scale`` (wheel size) and ``roof_line``
(how far a hatchback's, coupe's or SUV's tail leans; how tall a van's box is). Every
attribute toggles on every body: a van's box gives way to the pickup bed and opens with
``open_top``; a spoiler rides on the roof's rear edge where the roof runs to the tail.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from core.shapes.caption_templates import Description, compose
from core.shapes.parts import uniform
from core.shapes.primitives import Box, Cylinder, Primitive, rotation, side_prism
from core.shapes.world import Generator, register

ATTRIBUTES = ("spoiler", "roof_rack", "pickup_bed", "open_top", "tall_body", "spare_wheel", "long_hood")
RACK_BARS = 3
HOOD_DROP = 0.03  # hood top below the body's (m)
SPARE_SCALE = 0.8  # spare wheel radius / road wheel radius
SPARE_OFFSET = 0.42  # spare wheel centre ahead of the hood's start (m); clears the windscreen

# --- the styled world ---------------------------------------------------------------------
BODIES = ("sedan", "hatchback", "suv", "van", "coupe")  # "sedan" is the 1.1 body
STYLES = {"body": BODIES}
BODY_RATES = (0.3, 0.2, 0.2, 0.12, 0.18)
HOOD_SCALE = (0.88, 1.15)  # hood_scale's range: hood length / the body's own
WHEEL_SCALE = (0.93, 1.1)  # wheel_scale's range: wheel radius / the body's own


@dataclass(frozen=True)
class Body:
    """How a body style reshapes the 1.1 record: factors on its dimensions, its cabin's lines.

    ``rear`` is the cabin's tail: "trunk" (the 1.1 roof block over a rear deck), "hatch"
    (the roof runs to a tailgate near the rear), "fastback" (a long slope to a short deck)
    or "box" (a tall cargo box behind the cab). ``tail_lean`` is the range the rear
    window leans back from vertical (radians), drawn by ``roof_line``; for a box it is
    the box height range, times the cabin height. ``roof_drop`` is how much lower the
    roof ends at the back than at the windscreen, times the cabin height.
    """

    length: float  # x the drawn length
    body_h: float  # x the drawn body height
    clearance: float  # added to the drawn ground clearance (m)
    hood: float  # x the drawn hood length
    cabin_h: float  # x the drawn cabin height
    rake: float  # added to the windscreen's lean (radians)
    wheel: float  # x the drawn wheel radius
    rear: str
    tail_lean: tuple[float, float] = (0.0, 0.0)
    roof_drop: float = 0.0


BODY = {
    "sedan": Body(1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0, "trunk"),
    "hatchback": Body(0.86, 1.1, 0.02, 0.75, 1.0, 0.45, 0.95, "hatch", (0.3, 0.65), 0.15),
    "suv": Body(0.92, 1.35, 0.12, 0.95, 1.15, -0.12, 1.15, "hatch", (0.0, 0.12)),
    "van": Body(1.05, 1.1, 0.03, 0.55, 1.0, 0.05, 1.0, "box", (1.5, 1.9)),
    "coupe": Body(0.96, 0.88, -0.04, 1.15, 0.8, 0.4, 1.04, "fastback", (0.95, 1.2), 0.1),
}
HATCH_GAP = {"hatchback": 0.1, "suv": 0.05}  # the tailgate's foot ahead of the rear (m)
REAR_DECK = 0.5  # the deck a fastback leaves behind it (m): the spoiler stands there
VAN_CAB = 0.24  # a van's cab length / its length
VAN_BOX_WIDTH = 0.49  # its cargo box's half width / the width: wider than the cab
BOX_WALL = 0.04  # the box's walls when its top is open (m)
GREENHOUSE_ROUNDING = 0.08  # as the 1.1 roof block's
SCREEN_FOOT = 0.1  # the greenhouse's windscreen foot behind the cabin front (m)
MIN_ROOF = 0.3  # a greenhouse keeps at least this much roof (m)
MIN_RACK = 0.4  # and a rack at least this long, even on a pickup's short cab (m)
SUNK = 0.02  # how far the styled world seats the rack, spare wheel and open-top pieces into what carries them


def sample_params(rng: np.random.Generator) -> dict:
    return {
        "length": uniform(rng, 3.7, 4.8),
        "width": uniform(rng, 1.65, 1.95),
        "body_h": uniform(rng, 0.4, 0.5),
        "clearance": uniform(rng, 0.24, 0.32),
        "suv_lift": uniform(rng, 0.15, 0.25),
        "suv_body": uniform(rng, 0.12, 0.22),
        "cabin_h": uniform(rng, 0.5, 0.65),
        "cabin_len": uniform(rng, 0.38, 0.5),
        "cabin_z": uniform(rng, -0.14, 0.0),
        "hood_len": uniform(rng, 0.22, 0.3),
        "hood_ext": uniform(rng, 0.35, 0.55),
        "wheel_r": uniform(rng, 0.3, 0.37),
        "wheel_w": uniform(rng, 0.2, 0.27),
        "rounding": uniform(rng, 0.05, 0.12),
        "rake": uniform(rng, 0.25, 0.5),
        "spoiler_h": uniform(rng, 0.12, 0.2),
        "bed_wall": uniform(rng, 0.25, 0.35),
    }


def sample_styles(rng: np.random.Generator) -> dict:
    """The styled world's draw: a body, and the hood, wheel and roof-line variations."""
    return {
        "body": BODIES[int(rng.choice(len(BODIES), p=BODY_RATES))],
        "hood_scale": uniform(rng, *HOOD_SCALE),
        "wheel_scale": uniform(rng, *WHEEL_SCALE),
        "roof_line": uniform(rng, 0.0, 1.0),
    }


def _styled(p: Mapping) -> Mapping:
    """The record's dimensions as its body style and continuous styles make them.

    A 1.1 record (no style keys) is returned as it is, so the 1.1 world builds bit for bit.
    """
    if not any(k in p for k in ("body", "hood_scale", "wheel_scale", "roof_line")):
        return p
    k = BODY[p.get("body", "sedan")]
    return {
        **p,
        "length": p["length"] * k.length,
        "body_h": p["body_h"] * k.body_h,
        "clearance": p["clearance"] + k.clearance,
        "hood_len": p["hood_len"] * k.hood * p.get("hood_scale", 1.0),
        "cabin_h": p["cabin_h"] * k.cabin_h,
        "rake": p["rake"] + k.rake,
        "wheel_r": p["wheel_r"] * k.wheel * p.get("wheel_scale", 1.0),
    }


def _dims(p: Mapping, a: Mapping[str, bool]):
    lift = p["suv_lift"] if a["tall_body"] else 0.0
    body_h = p["body_h"] + (p["suv_body"] if a["tall_body"] else 0.0)
    y0 = p["clearance"] + lift  # underside of the body
    return y0, body_h


def _lerp(span: tuple[float, float], t: float) -> float:
    return span[0] + t * (span[1] - span[0])


def _greenhouse(
    foot_front: float, foot_back: float, y_foot: float, height: float, rake: float, lean: float, drop: float, half_w: float
):
    """A raked cabin drawn from the side, and its roof (back, front, height at the back, at the front).

    The windscreen leans back by ``rake`` from its foot, the tail by ``lean`` from its
    foot (a hatch or a fastback); the roof falls by ``drop`` from front to back and keeps
    at least :data:`MIN_ROOF` of length by leaning the tail less.
    """
    y_front, y_back = y_foot + height, y_foot + height - drop
    roof_front = foot_front - height * np.tan(rake)
    roof_back = min(foot_back + (height - drop) * np.tan(lean), roof_front - MIN_ROOF)
    profile = [(foot_front, y_foot), (roof_front, y_front), (roof_back, y_back), (foot_back, y_foot)]
    return side_prism(profile, half_w, "cabin", GREENHOUSE_ROUNDING), (roof_back, roof_front, y_back, y_front)


def _closed_roof(q: Mapping, body: str, L: float, cab_front: float) -> tuple[float, float, float]:
    """(foot of the tail, its lean, the roof's drop) of a styled cabin with its roof on and no bed;
    for a van, (the cargo box's back, 0, the box's height): the roof that runs to its tail.

    The spoiler rides on this roof's rear edge, whatever ``open_top`` or ``pickup_bed`` do.
    """
    k = BODY[body]
    z_rear = -L / 2
    t = q.get("roof_line", 0.5)
    if k.rear == "box":
        return z_rear + 0.02, 0.0, _lerp(k.tail_lean, t) * q["cabin_h"]
    drop = k.roof_drop * q["cabin_h"]
    if k.rear == "fastback":
        return z_rear + REAR_DECK, _lerp(k.tail_lean, t), drop
    return z_rear + HATCH_GAP[body], _lerp(k.tail_lean, t), drop


def _rack(z0: float, z1: float, y0: float, y1: float, W: float) -> list[Primitive]:
    """A roof rack: two rails along the roof from (z0, y0) to (z1, y1) and RACK_BARS bars across them."""
    prims: list[Primitive] = []
    for sx in (1, -1):
        prims.append(Cylinder(np.array([sx * 0.38 * W, y0, z0]), np.array([sx * 0.38 * W, y1, z1]), 0.025, "roof_rack"))
    for z in np.linspace(z0 + 0.1, z1 - 0.1, RACK_BARS):
        y = y0 + (z - z0) / (z1 - z0) * (y1 - y0)
        prims.append(Cylinder(np.array([-0.4 * W, y, z]), np.array([0.4 * W, y, z]), 0.02, "roof_rack"))
    return prims


def _open_cab(q: Mapping, W: float, y_top: float, cab_front: float, cab_back: float, sink: float) -> list[Primitive]:
    """An open top: a raked windscreen and two rows of seat backs.

    The styled world (``sink`` > 0) seats them a little into the body and keeps one row
    when the cab is too short for two (a van's, a pickup's).
    """
    screen = rotation(pitch=q["rake"] - np.pi / 2)
    prims: list[Primitive] = [
        Box(np.array([0, y_top + 0.18 - sink, cab_front - 0.1]), np.array([0.46 * W, 0.02, 0.22]), "cabin", screen, 0.01)
    ]
    seats = [cab_front - 0.55, cab_back + 0.35]
    if sink > 0 and seats[1] > seats[0] - 0.45:
        seats.pop()
    for z in seats:
        prims.append(
            Box(np.array([0, y_top + 0.2 - sink, z]), np.array([0.4 * W, 0.2, 0.06]), "cabin", rotation(pitch=0.15), 0.03)
        )
    return prims


def _styled_cabin(q: Mapping, a: Mapping[str, bool], body: str, L: float, W: float, y_top: float, cab_front: float):
    """A styled body's cabin: its primitives, where its back stands (the bed starts there)
    and the roof (back, front, height at the back, at the front) a rack rides on."""
    k = BODY[body]
    ch = q["cabin_h"]
    y_foot = y_top - 0.02
    tail, lean, drop = _closed_roof(q, body, L, cab_front)
    if k.rear == "box":
        cab_back, cab_lean, cab_drop = cab_front - VAN_CAB * L, 0.0, 0.0  # a short cab, then the cargo box
    elif a["pickup_bed"]:
        cab_back, cab_lean, cab_drop = cab_front - q["cabin_len"] * L * 0.62, 0.08, 0.0  # the 1.1 pickup's cab
    else:
        cab_back, cab_lean, cab_drop = tail, lean, drop
    prims: list[Primitive] = []
    if a["open_top"]:
        prims += _open_cab(q, W, y_top, cab_front, cab_back, SUNK)
        roof = (cab_back, cab_front, y_foot + ch, y_foot + ch)  # no rack rides on an open top
    else:
        cab, roof = _greenhouse(cab_front - SCREEN_FOOT, cab_back, y_foot, ch, q["rake"], cab_lean, cab_drop, 0.45 * W)
        prims.append(cab)
    if k.rear == "box" and not a["pickup_bed"]:
        box_h = drop  # a van's "drop" is its box's height (see _closed_roof)
        z0, z1 = tail, cab_back + 0.04
        hw = VAN_BOX_WIDTH * W
        if a["open_top"]:
            # a box without its roof: two side walls, a front and a tailgate
            mid, half_z, wall_y = (z0 + z1) / 2, (z1 - z0) / 2, y_foot + box_h / 2
            t = BOX_WALL / 2
            for sx in (1, -1):
                prims.append(Box(np.array([sx * (hw - t), wall_y, mid]), np.array([t, box_h / 2, half_z]), "cabin"))
            for z in (z0 + t, z1 - t):
                prims.append(Box(np.array([0, wall_y, z]), np.array([hw, box_h / 2, t]), "cabin"))
        else:
            center = np.array([0, y_foot + box_h / 2, (z0 + z1) / 2])
            prims.append(Box(center, np.array([hw, box_h / 2, (z1 - z0) / 2]), "cabin", rounding=0.04))
            roof = (z0, z1, y_foot + box_h, y_foot + box_h)
    return prims, cab_back, roof


def _roof_spoiler(q: Mapping, body: str, L: float, W: float, y_top: float, cab_front: float) -> list[Primitive]:
    """A spoiler on the rear edge of a roof that runs to the tail, on struts down to the body.

    The struts hide in the cabin; with the top open they carry the wing on their own.
    """
    tail, lean, drop = _closed_roof(q, body, L, cab_front)
    y_foot = y_top - 0.02
    if BODY[body].rear == "box":
        roof_back, y_roof = tail, y_foot + drop
    else:
        _, (roof_back, _, y_roof, _) = _greenhouse(
            cab_front - SCREEN_FOOT, tail, y_foot, q["cabin_h"], q["rake"], lean, drop, 0.45 * W
        )
    zs = roof_back + 0.06
    h = y_roof - y_foot
    prims: list[Primitive] = []
    for sx in (1, -1):
        prims.append(Box(np.array([sx * 0.32 * W, y_foot + h / 2, zs]), np.array([0.03, h / 2, 0.05]), "spoiler"))
    wing = Box(np.array([0, y_roof + 0.02, zs]), np.array([0.47 * W, 0.025, 0.14]), "spoiler", rotation(pitch=-0.12), 0.01)
    return [*prims, wing]


def build(p: Mapping, a: Mapping[str, bool]) -> list:
    q = _styled(p)
    styled = q is not p
    body = p.get("body", "sedan")
    L, W = q["length"], q["width"]
    y0, bh = _dims(q, a)
    rnd = q["rounding"]
    z_rear = -L / 2
    z_hood = L / 2 - q["hood_len"] * L  # where the hood block starts
    z_front = L / 2 + (q["hood_ext"] if a["long_hood"] else 0.0)
    yc = y0 + bh / 2
    hood_start = z_hood - 0.3
    prims: list[Primitive] = [
        Box(np.array([0, yc, (z_rear + z_hood) / 2]), np.array([W / 2, bh / 2, (z_hood - z_rear) / 2]), "body", rounding=rnd),
        # the hood sits a little lower and narrower than the body: a designer draws that line
        Box(
            np.array([0, yc - HOOD_DROP / 2, (hood_start + z_front) / 2]),
            np.array([W / 2 - HOOD_DROP, (bh - HOOD_DROP) / 2, (z_front - hood_start) / 2]),
            "hood",
            rounding=rnd,
        ),
    ]
    y_top = y0 + bh
    cab_front = z_hood + 0.05 + q["cabin_z"]
    ch = q["cabin_h"]
    # the styled world seats the open top's pieces on the body
    sink = SUNK if styled else 0.0
    if BODY[body].rear == "trunk":
        # cabin: a roof block whose front is raked like a windscreen
        cab_len = q["cabin_len"] * L * (0.62 if a["pickup_bed"] else 1.0)
        cab_back = cab_front - cab_len
        if not a["open_top"]:
            prims.append(
                Box(
                    np.array([0, y_top + ch / 2 - 0.02, (cab_front + cab_back) / 2 - 0.1]),
                    np.array([0.45 * W, ch / 2, cab_len / 2 - 0.1]),
                    "cabin",
                    rounding=0.08,
                )
            )
            screen = rotation(pitch=q["rake"] - np.pi / 2)
            prims.append(
                Box(
                    np.array([0, y_top + ch / 2 - 0.05, cab_front - 0.22]),
                    np.array([0.44 * W, 0.03, ch / 2 / np.cos(q["rake"])]),
                    "cabin",
                    screen,
                    0.02,
                )
            )
        else:
            prims += _open_cab(q, W, y_top, cab_front, cab_back, sink)
        roof_y = y_top + ch - 0.02 + (SUNK if styled else 0.05)  # the 1.1 rack hovers over its roof
        rack = (cab_back + 0.15, cab_front - 0.35, roof_y, roof_y)
    else:
        cabin, cab_back, (z_back, z_front_roof, y_back, y_front) = _styled_cabin(q, a, body, L, W, y_top, cab_front)
        prims += cabin
        z0, z1 = z_back + 0.12, z_front_roof - 0.12
        if z1 - z0 < MIN_RACK:  # a short cab roof still carries a rack of some length
            mid = (z0 + z1) / 2
            z0, z1 = mid - MIN_RACK / 2, mid + MIN_RACK / 2
        # the rails follow the roof's fall, seated on it
        slope = (y_front - y_back) / (z_front_roof - z_back)
        rack = (z0, z1, y_back + (z0 - z_back) * slope + SUNK, y_back + (z1 - z_back) * slope + SUNK)
    if a["pickup_bed"]:
        wall_h = q["bed_wall"]
        bed_front, bed_back = cab_back - 0.05, z_rear + 0.02
        mid = (bed_front + bed_back) / 2
        half = (bed_front - bed_back) / 2
        for sx in (1, -1):
            prims.append(Box(np.array([sx * (W / 2 - 0.04), y_top + wall_h / 2, mid]), np.array([0.04, wall_h / 2, half]), "bed"))
        prims.append(Box(np.array([0, y_top + wall_h / 2, bed_back + 0.04]), np.array([W / 2, wall_h / 2, 0.04]), "bed"))
    if a["roof_rack"] and not a["open_top"]:
        prims += _rack(*rack, W)
    if a["spoiler"]:
        if BODY[body].rear in ("trunk", "fastback"):
            h = q["spoiler_h"]
            zs = z_rear + 0.2
            for sx in (1, -1):
                prims.append(Box(np.array([sx * 0.32 * W, y_top + h / 2, zs]), np.array([0.03, h / 2, 0.05]), "spoiler"))
            prims.append(
                Box(
                    np.array([0, y_top + h, zs - 0.03]), np.array([0.47 * W, 0.025, 0.14]), "spoiler", rotation(pitch=-0.12), 0.01
                )
            )
        else:
            prims += _roof_spoiler(q, body, L, W, y_top, cab_front)
    wheel_r, wheel_w = q["wheel_r"], q["wheel_w"]
    axle_rear = z_rear + 0.22 * L
    axle_front = z_front - 0.17 * L
    for z, part in ((axle_rear, "wheel"), (axle_front, "wheel_front")):
        for sx in (1, -1):
            x = sx * (W / 2 - wheel_w / 2 + 0.06)
            prims.append(
                Cylinder(np.array([x - wheel_w / 2, wheel_r, z]), np.array([x + wheel_w / 2, wheel_r, z]), wheel_r, part)
            )
    if a["spare_wheel"]:
        # carried flat on the hood, Land Rover style: a wheel on the back would be hidden
        # from the canonical front three-quarter view, and sketches must show every part
        r = SPARE_SCALE * wheel_r
        if styled:  # on the hood itself (the 1.1 wheel hovers a hood drop above it), mid-hood
            c = np.array([0, y_top - HOOD_DROP - SUNK / 2 + wheel_w / 4, (cab_front - SCREEN_FOOT + L / 2) / 2])
        else:
            c = np.array([0, y_top + wheel_w / 4, z_hood + SPARE_OFFSET])
        half = np.array([0, wheel_w / 4, 0])
        prims.append(Cylinder(c - half, c + half, r, "spare_wheel"))
    return prims


PARTS = {
    "spoiler": frozenset({"spoiler"}),
    "roof_rack": frozenset({"roof_rack"}),
    "pickup_bed": frozenset({"cabin", "bed", "roof_rack"}),  # a pickup's cab is shorter
    "open_top": frozenset({"cabin", "roof_rack"}),
    "tall_body": frozenset({"body", "hood", "cabin", "bed", "roof_rack", "spoiler", "spare_wheel"}),
    "spare_wheel": frozenset({"spare_wheel"}),
    "long_hood": frozenset({"hood", "wheel_front"}),
}
CONFLICTS = {
    "open_top": frozenset({"roof_rack"}),
    "roof_rack": frozenset({"open_top"}),
    "pickup_bed": frozenset({"spoiler"}),
    "spoiler": frozenset({"pickup_bed"}),
}

HAS_WORDS = {
    "spoiler": ["a rear spoiler", "a spoiler", "a wing on the back"],
    "roof_rack": ["a roof rack", "roof bars", "a luggage rack on the roof"],
    "pickup_bed": ["a pickup bed", "an open cargo bed", "a truck bed"],
    "open_top": ["an open top", "no roof", "a convertible top down"],
    "tall_body": ["a tall body", "high ground clearance", "a raised body"],
    "spare_wheel": ["a spare wheel on the hood", "a spare tire on the bonnet", "a spare tire"],
    "long_hood": ["a long hood", "a long bonnet", "an extended front"],
}
LACKS_WORDS = {
    "spoiler": ["no spoiler", "without a spoiler"],
    "roof_rack": ["no roof rack", "without a roof rack", "a bare roof"],
    "pickup_bed": ["no pickup bed", "without a truck bed", "a closed rear"],
    "open_top": ["a closed roof", "a hard top", "without an open top"],
    "tall_body": ["a low body", "low ground clearance", "without a raised body"],
    "spare_wheel": ["no spare wheel", "without a spare tire"],
    "long_hood": ["a short hood", "a short front", "without a long hood"],
}


# the styled world's words for each body (the sedan keeps the 1.1 words)
_BODY_NOUNS = {
    "hatchback": ["hatchback", "hatchback car", "compact hatchback"],
    "suv": ["SUV", "sport utility vehicle", "crossover"],
    "van": ["van", "box van", "delivery van"],
    "coupe": ["coupe", "sports coupe", "two-door coupe"],
}
_BODY_ADJECTIVES = {
    "hatchback": ["compact", "short"],
    "suv": ["tall", "rugged", "chunky"],
    "van": ["tall", "boxy"],
    "coupe": ["sleek", "low", "sporty"],
}


def captions(shape, rng: np.random.Generator, n: int) -> list[str]:
    p, a = shape.params, shape.attributes
    body = p.get("body")
    q = _styled(p)
    nouns = ["car", "automobile", "vehicle"]
    if a["pickup_bed"]:
        nouns += ["pickup truck", "pickup", "truck"]
    if a["tall_body"]:
        nouns += ["SUV", "jeep", "off-roader"]
    if a["open_top"]:
        nouns += ["convertible", "roadster"]
    if a["spoiler"] and not a["tall_body"] and body in (None, "sedan", "hatchback", "coupe"):
        nouns += ["sports car"]
    if not (a["pickup_bed"] or a["tall_body"] or a["open_top"]) and body in (None, "sedan"):
        nouns += ["sedan", "saloon car"]
    if body in _BODY_NOUNS and not a["pickup_bed"]:  # with a bed, a hatchback or a van is a pickup
        nouns += [w for w in _BODY_NOUNS[body] if w not in nouns]
    adjectives = [["simple", "toy", "boxy"]]
    if q["length"] > 4.4:
        adjectives.append(["long", "large"])
    if q["length"] < 4.0:
        adjectives.append(["compact", "small"])
    if body in _BODY_ADJECTIVES:
        adjectives.append(_BODY_ADJECTIVES[body])
    if body == "coupe" and p.get("roof_line", 0.0) > 0.6 and not (a["open_top"] or a["pickup_bed"]):
        adjectives.append(["fastback"])
    if q["wheel_r"] / p["wheel_r"] > 1.15:
        adjectives.append(["big-wheeled"])
    has = [HAS_WORDS[k] for k in ATTRIBUTES if a[k]]
    if body == "van" and not a["pickup_bed"]:
        has.append(["an open cargo box"] if a["open_top"] else ["a tall cargo box", "a box body", "a cargo box"])
    lacks = [LACKS_WORDS[k] for k in ATTRIBUTES if not a[k]]
    return compose(Description(nouns, adjectives, has, lacks), rng, n)


GENERATOR = register(
    Generator("car", ATTRIBUTES, PARTS, CONFLICTS, sample_params, build, captions, sample_styles=sample_styles, styles=STYLES)
)
