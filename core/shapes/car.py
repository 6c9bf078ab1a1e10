"""Car generator: body, hood, cabin, wheels, and seven optional parts.

Units are metres before normalisation; the floor is y = 0, the front points to +z.
The body is a rear block plus a hood block of the same section, so ``long_hood`` only
lengthens the front.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from core.shapes.caption_templates import Description, compose
from core.shapes.parts import uniform
from core.shapes.primitives import Box, Cylinder, Primitive, rotation
from core.shapes.world import Generator, register

ATTRIBUTES = ("spoiler", "roof_rack", "pickup_bed", "open_top", "tall_body", "spare_wheel", "long_hood")
RACK_BARS = 3
HOOD_DROP = 0.03  # hood top below the body's (m)
SPARE_SCALE = 0.8  # spare wheel radius / road wheel radius
SPARE_OFFSET = 0.42  # spare wheel centre ahead of the hood's start (m); clears the windscreen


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


def _dims(p: Mapping, a: Mapping[str, bool]):
    lift = p["suv_lift"] if a["tall_body"] else 0.0
    body_h = p["body_h"] + (p["suv_body"] if a["tall_body"] else 0.0)
    y0 = p["clearance"] + lift  # underside of the body
    return y0, body_h


def build(p: Mapping, a: Mapping[str, bool]) -> list:
    L, W = p["length"], p["width"]
    y0, bh = _dims(p, a)
    rnd = p["rounding"]
    z_rear = -L / 2
    z_hood = L / 2 - p["hood_len"] * L  # where the hood block starts
    z_front = L / 2 + (p["hood_ext"] if a["long_hood"] else 0.0)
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
    # cabin: a roof block whose front is raked like a windscreen
    y_top = y0 + bh
    cab_len = p["cabin_len"] * L * (0.62 if a["pickup_bed"] else 1.0)
    cab_front = z_hood + 0.05 + p["cabin_z"]
    cab_back = cab_front - cab_len
    ch = p["cabin_h"]
    if not a["open_top"]:
        prims.append(
            Box(
                np.array([0, y_top + ch / 2 - 0.02, (cab_front + cab_back) / 2 - 0.1]),
                np.array([0.45 * W, ch / 2, cab_len / 2 - 0.1]),
                "cabin",
                rounding=0.08,
            )
        )
        screen = rotation(pitch=p["rake"] - np.pi / 2)
        prims.append(
            Box(
                np.array([0, y_top + ch / 2 - 0.05, cab_front - 0.22]),
                np.array([0.44 * W, 0.03, ch / 2 / np.cos(p["rake"])]),
                "cabin",
                screen,
                0.02,
            )
        )
    else:
        screen = rotation(pitch=p["rake"] - np.pi / 2)
        prims.append(Box(np.array([0, y_top + 0.18, cab_front - 0.1]), np.array([0.46 * W, 0.02, 0.22]), "cabin", screen, 0.01))
        for z in (cab_front - 0.55, cab_back + 0.35):
            prims.append(Box(np.array([0, y_top + 0.2, z]), np.array([0.4 * W, 0.2, 0.06]), "cabin", rotation(pitch=0.15), 0.03))
    if a["pickup_bed"]:
        wall_h = p["bed_wall"]
        bed_front, bed_back = cab_back - 0.05, z_rear + 0.02
        mid = (bed_front + bed_back) / 2
        half = (bed_front - bed_back) / 2
        for sx in (1, -1):
            prims.append(Box(np.array([sx * (W / 2 - 0.04), y_top + wall_h / 2, mid]), np.array([0.04, wall_h / 2, half]), "bed"))
        prims.append(Box(np.array([0, y_top + wall_h / 2, bed_back + 0.04]), np.array([W / 2, wall_h / 2, 0.04]), "bed"))
    if a["roof_rack"] and not a["open_top"]:
        roof_y = y_top + ch - 0.02 + 0.05
        z0, z1 = cab_back + 0.15, cab_front - 0.35
        for sx in (1, -1):
            prims.append(
                Cylinder(np.array([sx * 0.38 * W, roof_y, z0]), np.array([sx * 0.38 * W, roof_y, z1]), 0.025, "roof_rack")
            )
        for z in np.linspace(z0 + 0.1, z1 - 0.1, RACK_BARS):
            prims.append(Cylinder(np.array([-0.4 * W, roof_y, z]), np.array([0.4 * W, roof_y, z]), 0.02, "roof_rack"))
    if a["spoiler"]:
        h = p["spoiler_h"]
        zs = z_rear + 0.2
        for sx in (1, -1):
            prims.append(Box(np.array([sx * 0.32 * W, y_top + h / 2, zs]), np.array([0.03, h / 2, 0.05]), "spoiler"))
        prims.append(
            Box(np.array([0, y_top + h, zs - 0.03]), np.array([0.47 * W, 0.025, 0.14]), "spoiler", rotation(pitch=-0.12), 0.01)
        )
    wheel_r, wheel_w = p["wheel_r"], p["wheel_w"]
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

_HAS = {
    "spoiler": ["a rear spoiler", "a spoiler", "a wing on the back"],
    "roof_rack": ["a roof rack", "roof bars", "a luggage rack on the roof"],
    "pickup_bed": ["a pickup bed", "an open cargo bed", "a truck bed"],
    "open_top": ["an open top", "no roof", "a convertible top down"],
    "tall_body": ["a tall body", "high ground clearance", "a raised body"],
    "spare_wheel": ["a spare wheel on the hood", "a spare tire on the bonnet", "a spare tire"],
    "long_hood": ["a long hood", "a long bonnet", "an extended front"],
}
_LACKS = {
    "spoiler": ["no spoiler", "without a spoiler"],
    "roof_rack": ["no roof rack", "without a roof rack", "a bare roof"],
    "pickup_bed": ["no pickup bed", "without a truck bed", "a closed rear"],
    "open_top": ["a closed roof", "a hard top", "without an open top"],
    "tall_body": ["a low body", "low ground clearance", "without a raised body"],
    "spare_wheel": ["no spare wheel", "without a spare tire"],
    "long_hood": ["a short hood", "a short front", "without a long hood"],
}


def captions(shape, rng: np.random.Generator, n: int) -> list[str]:
    p, a = shape.params, shape.attributes
    nouns = ["car", "automobile", "vehicle"]
    if a["pickup_bed"]:
        nouns += ["pickup truck", "pickup", "truck"]
    if a["tall_body"]:
        nouns += ["SUV", "jeep", "off-roader"]
    if a["open_top"]:
        nouns += ["convertible", "roadster"]
    if a["spoiler"] and not a["tall_body"]:
        nouns += ["sports car"]
    if not (a["pickup_bed"] or a["tall_body"] or a["open_top"]):
        nouns += ["sedan", "saloon car"]
    adjectives = [["simple", "toy", "boxy"]]
    if p["length"] > 4.4:
        adjectives.append(["long", "large"])
    if p["length"] < 4.0:
        adjectives.append(["compact", "small"])
    has = [_HAS[k] for k in ATTRIBUTES if a[k]]
    lacks = [_LACKS[k] for k in ATTRIBUTES if not a[k]]
    return compose(Description(nouns, adjectives, has, lacks), rng, n)


GENERATOR = register(Generator("car", ATTRIBUTES, PARTS, CONFLICTS, sample_params, build, captions))
