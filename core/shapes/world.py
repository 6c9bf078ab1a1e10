"""The procedural shape world: shape records, generation, attribute toggles and their SDFs.

A :class:`Shape` is a small record (category, seed, continuous parameters, binary
attributes). Its solid is the union of primitives that the category's generator builds
from that record, placed in the unit cube [-0.5, 0.5]^3 (y up, front facing +z) by a
normalisation that depends on the continuous parameters only, so toggling an attribute
never moves or rescales the rest of the shape.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, cast

import numpy as np

from core.errors import ShapeError
from core.shapes.primitives import Primitive

if TYPE_CHECKING:  # trimesh (and scipy with it) is imported where used: the window opens sooner
    import trimesh

GENERATOR_VERSION = "1.1.0"  # 1.1: visible drawers, spare wheel on the hood
# The worlds a record can be drawn from. "1.1.0" is the one the shipped models learned and
# stays the default until they are retrained; "2.0.0" adds each category's style
# parameters (leg profiles, backs, bases, bodies, planforms), drawn from their own random
# stream after the 1.1 draw, so a 2.0 record is its 1.1 twin plus styles.
STYLED_WORLD = "2.0.0"
WORLDS = (GENERATOR_VERSION, STYLED_WORLD)
CATEGORIES = ("chair", "table", "airplane", "car")
FIT_EXTENT = 0.9  # the envelope's longest side in the unit cube, leaving a margin
DEFAULT_TRUNCATION = 0.1  # grid SDFs are exact for |d| < this, clipped beyond it
ATTRIBUTE_ON_RATE = 0.5


@dataclass(frozen=True)
class Generator:
    """A category's generator: its attributes and how to build a shape from a record.

    ``conflicts`` lists attributes that cannot be on together (a swivel base has no
    rockers); ``parts`` says which part labels an attribute may change, the contract the
    toggle tests check; ``build(params, attributes)`` returns primitives in the
    generator's own units (metres). ``sample_styles(rng)`` draws the style parameters of
    the styled world; ``build`` must give the 1.1 shape when a record has none of them.
    """

    category: str
    attributes: tuple[str, ...]
    parts: Mapping[str, frozenset[str]]
    conflicts: Mapping[str, frozenset[str]]
    sample_params: Callable[[np.random.Generator], dict]
    build: Callable[[Mapping, Mapping[str, bool]], list[Primitive]]
    captions: Callable[[Shape, np.random.Generator, int], list[str]]
    sample_styles: Callable[[np.random.Generator], dict] | None = None
    # the styled world's categorical style parameters and their options ("leg_profile":
    # ("straight", "turned", ...)), so tests and contact sheets can visit every style
    styles: Mapping[str, tuple[str, ...]] = field(default_factory=dict)


_REGISTRY: dict[str, Generator] = {}


def register(gen: Generator) -> Generator:
    missing = set(gen.attributes) - set(gen.parts)
    if missing:
        raise ShapeError(f"generator {gen.category}: no part labels for {sorted(missing)}")
    _REGISTRY[gen.category] = gen
    return gen


def generator(category: str) -> Generator:
    _load_generators()
    try:
        return _REGISTRY[category]
    except KeyError:
        raise ShapeError(f"unknown category {category!r}: choose one of {', '.join(CATEGORIES)}") from None


def _load_generators() -> None:
    if len(_REGISTRY) < len(CATEGORIES):
        from core.shapes import airplane, car, chair, table  # noqa: F401  (registers them)


def attributes(category: str) -> tuple[str, ...]:
    """The binary attributes (parts that are there or not) of a category."""
    return generator(category).attributes


@dataclass(frozen=True)
class Shape:
    """One shape of the world: everything needed to rebuild it exactly."""

    category: str
    seed: int
    params: Mapping = field(repr=False)
    attributes: Mapping[str, bool]

    @cached_property
    def primitives(self) -> tuple[Primitive, ...]:
        """The shape's primitives, normalised into the unit cube."""
        gen = generator(self.category)
        scale, offset = normalisation(self.category, self.params)
        raw = gen.build(self.params, self.attributes)
        return tuple(p.transformed(scale, offset) for p in raw)

    def has(self, attribute: str) -> bool:
        _check_attribute(self.category, attribute)
        return bool(self.attributes[attribute])

    def to_json(self) -> dict:
        return {
            "category": self.category,
            "seed": int(self.seed),
            "params": _jsonable(self.params),
            "attributes": {k: bool(v) for k, v in self.attributes.items()},
        }

    @staticmethod
    def from_json(data: Mapping) -> Shape:
        try:
            category = data["category"]
            gen = generator(category)
            attrs = {a: bool(data["attributes"][a]) for a in gen.attributes}
            return Shape(category, int(data["seed"]), dict(data["params"]), attrs)
        except (KeyError, TypeError) as exc:
            raise ShapeError(f"not a shape record: missing or bad field {exc}") from None

    def key(self) -> str:
        return json.dumps(self.to_json(), sort_keys=True)


def _jsonable(obj):
    if isinstance(obj, Mapping):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating,)):
        return float(obj)
    return obj


def _check_attribute(category: str, attribute: str) -> None:
    known = generator(category).attributes
    if attribute not in known:
        raise ShapeError(f"unknown attribute {attribute!r} for {category}: choose one of {', '.join(known)}")


def _rng(category: str, seed: int) -> np.random.Generator:
    return np.random.default_rng([CATEGORIES.index(category), int(seed)])


def _style_rng(category: str, seed: int) -> np.random.Generator:
    """The styles' own stream: drawing styles never shifts the 1.1 parameters' draw."""
    return np.random.default_rng([CATEGORIES.index(category), int(seed), 2])


def check_world(world: str) -> str:
    if world not in WORLDS:
        raise ShapeError(f"unknown shape world {world!r}: choose one of {', '.join(WORLDS)}")
    return world


def sample_attributes(
    category: str,
    rng: np.random.Generator,
    on_rate: Mapping[str, float] | None = None,
) -> dict[str, bool]:
    """Draw a consistent set of attributes: each on with its rate, conflicts respected.

    Attributes are visited in a random order, so no attribute of a conflicting pair is
    favoured by its position in the list.
    """
    gen = generator(category)
    on: dict[str, bool] = {a: False for a in gen.attributes}
    for idx in rng.permutation(len(gen.attributes)):
        a = gen.attributes[idx]
        rate = ATTRIBUTE_ON_RATE if on_rate is None else on_rate[a]
        if rng.random() < rate and not any(on[b] for b in gen.conflicts.get(a, ())):
            on[a] = True
    return on


def generate(category: str, seed: int, attributes: Mapping[str, bool] | None = None, world: str = GENERATOR_VERSION) -> Shape:
    """The shape of ``category`` drawn with ``seed``: same seed, same shape, bit for bit.

    ``attributes`` overrides the drawn ones (a partial mapping is fine); conflicting
    combinations are refused. ``world`` picks the world (:data:`WORLDS`): the styled world
    adds style parameters to the same record.
    """
    gen = generator(category)
    check_world(world)
    rng = _rng(category, seed)
    params = gen.sample_params(rng)
    attrs = sample_attributes(category, rng)
    if world != GENERATOR_VERSION and gen.sample_styles is not None:
        params.update(gen.sample_styles(_style_rng(category, seed)))
    if attributes:
        for a, v in attributes.items():
            _check_attribute(category, a)
            attrs[a] = bool(v)
            if v:
                for b in gen.conflicts.get(a, ()):
                    if b not in attributes:
                        attrs[b] = False
        _check_conflicts(gen, attrs)
    return Shape(category, int(seed), params, attrs)


def _check_conflicts(gen: Generator, attrs: Mapping[str, bool]) -> None:
    for a in gen.attributes:
        for b in gen.conflicts.get(a, ()):
            if attrs[a] and attrs[b]:
                raise ShapeError(f"a {gen.category} cannot have both {a} and {b}")


def toggle(shape: Shape, attribute: str) -> Shape:
    """The same shape with ``attribute``'s part added or removed, everything else unchanged.

    Adding a part that excludes another (rockers on a swivel chair) removes the other:
    :func:`toggled_attributes` says which attributes flipped.
    """
    gen = generator(shape.category)
    _check_attribute(shape.category, attribute)
    attrs = dict(shape.attributes)
    attrs[attribute] = not attrs[attribute]
    if attrs[attribute]:
        for b in gen.conflicts.get(attribute, ()):
            attrs[b] = False
    return Shape(shape.category, shape.seed, shape.params, attrs)


def with_style(shape: Shape, **styles: str) -> Shape:
    """The same record with some style parameters set (``with_style(s, leg_profile="turned")``)."""
    known = generator(shape.category).styles
    for name, option in styles.items():
        if name not in known or option not in known[name]:
            raise ShapeError(f"unknown {shape.category} style {name}={option!r}")
    return Shape(shape.category, shape.seed, {**shape.params, **styles}, shape.attributes)


def toggled_attributes(a: Shape, b: Shape) -> list[str]:
    return [k for k in generator(a.category).attributes if a.attributes[k] != b.attributes[k]]


def envelope_variants(category: str) -> list[dict[str, bool]]:
    """Attribute sets whose union of bounding boxes bounds every shape of these params:
    all parts on, all off, each part alone, and each part missing alone."""
    names = generator(category).attributes
    variants = [{a: True for a in names}, {a: False for a in names}]
    for a in names:
        variants.append({b: b == a for b in names})
        variants.append({b: b != a for b in names})
    return variants


def normalisation(category: str, params: Mapping) -> tuple[float, np.ndarray]:
    """Scale and offset that fit the shape's envelope into the unit cube.

    The envelope bounds the shape built with the attribute sets of
    :func:`envelope_variants`; it depends on the parameters only, never on the
    attributes, so a toggle never rescales the rest of the shape. ``FIT_EXTENT`` leaves a
    margin for combinations the variants do not list.
    """
    gen = generator(category)
    boxes: list[tuple[np.ndarray, np.ndarray]] = []
    for variant in envelope_variants(category):
        boxes.extend(p.aabb() for p in gen.build(params, variant))
    lo = np.min([b[0] for b in boxes], axis=0)
    hi = np.max([b[1] for b in boxes], axis=0)
    scale = FIT_EXTENT / float(np.max(hi - lo))
    offset = -scale * (lo + hi) / 2
    return scale, offset


def sdf(shape: Shape, points: np.ndarray) -> np.ndarray:
    """Exact signed distance (negative inside) of the shape at (N, 3) points, float32."""
    pts = np.ascontiguousarray(points, dtype=np.float32).reshape(-1, 3)
    out = np.full(len(pts), np.inf, dtype=np.float32)
    for prim in shape.primitives:
        np.minimum(out, prim.sdf(pts), out=out)
    return out


def grid_axis(resolution: int) -> np.ndarray:
    """Sample positions of a grid along one axis: ``resolution`` points from -0.5 to 0.5."""
    return np.linspace(-0.5, 0.5, int(resolution), dtype=np.float32)


def grid_points(resolution: int) -> np.ndarray:
    """All grid points, shape (R, R, R, 3), indexed [x, y, z]."""
    ax = grid_axis(resolution)
    return np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), axis=-1)


def sdf_grid(
    shape: Shape,
    resolution: int = 64,
    truncation: float | None = DEFAULT_TRUNCATION,
) -> np.ndarray:
    """The SDF on a ``resolution``^3 grid over the unit cube, indexed [x, y, z], float32.

    With a ``truncation`` the values are exact where |d| < truncation and clipped to
    ±truncation elsewhere (a TSDF), which lets each primitive be evaluated only on the
    sub-grid of its bounding box grown by the truncation: this is what makes a 64³ grid
    take milliseconds. ``truncation=None`` gives the exact SDF everywhere (slower).
    """
    res = int(resolution)
    if res < 2:
        raise ShapeError(f"grid resolution must be at least 2, got {res}")
    if truncation is None:
        return sdf(shape, grid_points(res).reshape(-1, 3)).reshape(res, res, res)
    t = np.float32(truncation)
    ax = grid_axis(res)
    step = 1.0 / (res - 1)
    grid = np.full((res, res, res), t, dtype=np.float32)
    for prim in shape.primitives:
        lo, hi = prim.aabb()
        i0 = np.clip(np.floor((np.asarray(lo) - t + 0.5) / step).astype(int), 0, res)
        i1 = np.clip(np.ceil((np.asarray(hi) + t + 0.5) / step).astype(int) + 1, 0, res)
        if np.any(i1 <= i0):
            continue
        sub = np.stack(
            np.meshgrid(ax[i0[0] : i1[0]], ax[i0[1] : i1[1]], ax[i0[2] : i1[2]], indexing="ij"),
            axis=-1,
        )
        d = prim.sdf(sub.reshape(-1, 3)).reshape(sub.shape[:3])
        view = grid[i0[0] : i1[0], i0[1] : i1[1], i0[2] : i1[2]]
        np.minimum(view, d, out=view)
    np.maximum(grid, -t, out=grid)
    return grid


def primitive_mesh(shape: Shape) -> trimesh.Trimesh:
    """The shape as the plain concatenation of its primitives' meshes (for rendering).

    Not a boolean union: overlapping solids leave inner faces, which a z-buffer hides, so
    renders and sketches are exact and cheap. Use :func:`core.shapes.mesh.shape_mesh` for a
    watertight mesh to export.
    """
    import trimesh

    key = shape.key()
    mesh = _MESH_CACHE.get(key)
    if mesh is None:
        # concatenating Trimeshes gives a Trimesh (trimesh types it as any Geometry)
        mesh = cast(trimesh.Trimesh, trimesh.util.concatenate([p.mesh() for p in shape.primitives]))
        if len(_MESH_CACHE) >= _MESH_CACHE_SIZE:
            _MESH_CACHE.pop(next(iter(_MESH_CACHE)))
        _MESH_CACHE[key] = mesh
    return mesh.copy()


_MESH_CACHE: dict[str, trimesh.Trimesh] = {}
_MESH_CACHE_SIZE = 32  # render meshes are up to a few MB each


def changed_primitives(a: Shape, b: Shape) -> list[Primitive]:
    """Primitives present in one shape and not the other (the symmetric difference)."""
    ka = {p.key(): p for p in a.primitives}
    kb = {p.key(): p for p in b.primitives}
    return [ka[k] for k in ka.keys() - kb.keys()] + [kb[k] for k in kb.keys() - ka.keys()]


def part_region(shape: Shape, attribute: str, margin: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Bounding box (lo, hi) of what toggling ``attribute`` changes, in unit-cube coordinates.

    It covers the part in both states (e.g. both back heights for ``tall_back``), grown by
    ``margin``. This is the exact part-region test the benchmark's judge can build on.
    """
    other = toggle(shape, attribute)
    changed = changed_primitives(shape, other)
    if not changed:
        raise ShapeError(f"toggling {attribute} changes nothing on this {shape.category}")
    boxes = [p.aabb() for p in changed]
    lo = np.min([b[0] for b in boxes], axis=0) - margin
    hi = np.max([b[1] for b in boxes], axis=0) + margin
    return lo, hi


def captions(shape: Shape, n: int = 6) -> list[str]:
    """Several natural-language descriptions of the shape, deterministic by its seed."""
    rng = np.random.default_rng([CATEGORIES.index(shape.category), int(shape.seed), 7])
    return generator(shape.category).captions(shape, rng, n)
