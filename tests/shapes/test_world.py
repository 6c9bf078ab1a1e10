"""The shape world: determinism, attributes and toggles, SDF correctness, captions."""

from __future__ import annotations

import importlib

import numpy as np
import pytest
import trimesh

from core.errors import ShapeError
from core.shapes import (
    CATEGORIES,
    DEFAULT_TRUNCATION,
    attributes,
    captions,
    changed_primitives,
    generate,
    generator,
    grid_points,
    part_region,
    sdf,
    sdf_grid,
    toggle,
    toggled_attributes,
)
from core.shapes.mesh import grid_to_mesh

SEEDS = range(6)


@pytest.mark.parametrize("category", CATEGORIES)
def test_same_seed_gives_the_same_sdf_bytes(category):
    a = sdf_grid(generate(category, 11), 48)
    b = sdf_grid(generate(category, 11), 48)
    assert a.dtype == np.float32 and a.shape == (48, 48, 48)
    assert a.tobytes() == b.tobytes()
    c = sdf_grid(generate(category, 12), 48)
    assert a.tobytes() != c.tobytes()


@pytest.mark.parametrize("category", CATEGORIES)
def test_shapes_fit_the_unit_cube_and_vary(category):
    volumes = []
    for seed in range(8):
        shape = generate(category, seed)
        lo = np.min([p.aabb()[0] for p in shape.primitives], axis=0)
        hi = np.max([p.aabb()[1] for p in shape.primitives], axis=0)
        assert np.all(lo >= -0.5) and np.all(hi <= 0.5), (seed, lo, hi)
        volumes.append((sdf_grid(shape, 32) < 0).mean())
    assert min(volumes) > 0.002
    assert np.std(volumes) > 0.1 * np.mean(volumes), "shapes of a category should vary"


@pytest.mark.parametrize("category", CATEGORIES)
def test_every_attribute_combination_fits_the_unit_cube(category):
    import itertools

    names = attributes(category)
    for seed in range(3):
        base = generate(category, seed)
        for values in itertools.product((False, True), repeat=len(names)):
            try:
                shape = generate(category, seed, dict(zip(names, values, strict=True)))
            except ShapeError:
                continue  # a combination of parts that exclude each other
            assert shape.params == base.params
            lo = np.min([p.aabb()[0] for p in shape.primitives], axis=0)
            hi = np.max([p.aabb()[1] for p in shape.primitives], axis=0)
            assert np.all(lo >= -0.5) and np.all(hi <= 0.5), (seed, values, lo, hi)


def test_every_category_has_seven_attributes_with_part_labels():
    for category in CATEGORIES:
        attrs = attributes(category)
        assert len(attrs) >= 7
        gen = generator(category)
        for a in attrs:
            assert gen.parts[a], f"{category}.{a} names no parts"


def test_unknown_names_give_clear_errors():
    with pytest.raises(ShapeError, match="unknown category 'sofa'"):
        generate("sofa", 0)
    with pytest.raises(ShapeError, match="unknown attribute 'wings' for chair"):
        toggle(generate("chair", 0), "wings")
    with pytest.raises(ShapeError, match="cannot have both"):
        generate("chair", 0, {"swivel_base": True, "rockers": True})


def test_attribute_override_resolves_conflicts():
    shape = generate("chair", 3, {"swivel_base": True})
    assert shape.has("swivel_base") and not shape.has("rockers") and not shape.has("stretchers")


def _toggle_cases():
    for category in CATEGORIES:
        for attribute in attributes(category):
            yield category, attribute


@pytest.mark.parametrize("category,attribute", list(_toggle_cases()))
def test_toggle_changes_the_part_and_nothing_else(category, attribute):
    res = 48
    step = 1.0 / (res - 1)
    gen = generator(category)
    for seed in SEEDS:
        shape = generate(category, seed)
        other = toggle(shape, attribute)
        flipped = toggled_attributes(shape, other)
        assert attribute in flipped and other.has(attribute) != shape.has(attribute)
        assert toggle(other, attribute).has(attribute) == shape.has(attribute)
        # only the parts this attribute (and any conflict it switched off) may touch change
        allowed = frozenset().union(*(gen.parts[a] for a in flipped))
        changed = changed_primitives(shape, other)
        assert changed, f"toggling {attribute} changed nothing"
        assert {p.part for p in changed} <= allowed
        # the SDF changes only near the part: within its region grown by the truncation
        a, b = sdf_grid(shape, res), sdf_grid(other, res)
        lo, hi = part_region(shape, attribute, margin=DEFAULT_TRUNCATION + 1.5 * step)
        pts = grid_points(res)
        inside = np.all((pts >= lo) & (pts <= hi), axis=-1)
        assert np.array_equal(a[~inside], b[~inside]), "the SDF changed away from the part"
        assert np.abs(a - b)[inside].max() > 0.25 * step


@pytest.mark.parametrize("category", CATEGORIES)
def test_local_attributes_change_a_small_region(category):
    gen = generator(category)
    everything = frozenset().union(*gen.parts.values())
    for attribute in attributes(category):
        if gen.parts[attribute] == everything:
            continue  # 'tall' tables, 'tall_body' cars: the whole shape grows
        sizes = []
        for seed in SEEDS:
            lo, hi = part_region(generate(category, seed), attribute)
            sizes.append(np.prod(hi - lo))
        assert np.median(sizes) < 0.35, f"{attribute} changes a region of {np.median(sizes):.2f} of the cube"


@pytest.mark.slow
@pytest.mark.parametrize("category", CATEGORIES)
def test_sdf_sign_agrees_with_the_marching_cubes_mesh(category):
    rng = np.random.default_rng(0)
    agree = []
    for seed in range(3):
        shape = generate(category, seed)
        mesh = grid_to_mesh(sdf_grid(shape, 64))
        assert mesh.is_watertight
        # half the points uniform, half near the shape so the test sees the surface
        lo = mesh.bounds[0] - 0.05
        hi = mesh.bounds[1] + 0.05
        pts = np.concatenate([rng.uniform(-0.5, 0.5, (1000, 3)), rng.uniform(lo, hi, (1000, 3))])
        inside_mesh = mesh.contains(pts)
        inside_sdf = sdf(shape, pts) < 0
        agree.append(np.mean(inside_mesh == inside_sdf))
    assert min(agree) >= 0.99, agree


def test_truncated_grid_is_exact_below_the_truncation():
    shape = generate("airplane", 4)
    exact = sdf_grid(shape, 40, truncation=None)
    tsdf = sdf_grid(shape, 40)
    near = np.abs(exact) < DEFAULT_TRUNCATION
    np.testing.assert_allclose(tsdf[near], exact[near], atol=1e-6)
    assert np.all(np.abs(tsdf[~near]) == np.float32(DEFAULT_TRUNCATION))


@pytest.mark.parametrize("category", CATEGORIES)
def test_sdf_is_a_distance(category):
    """Outside the solid, the SDF equals the distance to its surface (an exact SDF)."""
    shape = generate(category, 2)
    mesh = grid_to_mesh(sdf_grid(shape, 128, truncation=None))
    rng = np.random.default_rng(1)
    pts = rng.uniform(-0.5, 0.5, (600, 3))
    d = sdf(shape, pts)
    pts, d = pts[d > 0.03], d[d > 0.03]
    _, dist, _ = trimesh.proximity.closest_point(mesh, pts)
    # the marching-cubes surface sits within about a voxel of the true one
    assert np.max(np.abs(dist - d)) < 1.5 / 127


def test_points_sdf_accepts_any_shape_of_array():
    shape = generate("car", 0)
    pts = np.zeros((2, 5, 3))
    assert sdf(shape, pts).shape == (10,)
    assert sdf(shape, pts).dtype == np.float32


def test_records_round_trip_through_json():
    from core.shapes import Shape

    shape = toggle(generate("table", 9), "drawer")
    again = Shape.from_json(shape.to_json())
    assert again == shape
    assert sdf_grid(again, 32).tobytes() == sdf_grid(shape, 32).tobytes()
    with pytest.raises(ShapeError, match="not a shape record"):
        Shape.from_json({"category": "table"})


@pytest.mark.parametrize("category", CATEGORIES)
def test_captions_are_varied_true_and_deterministic(category):
    shape = generate(category, 5)
    caps = captions(shape, 6)
    assert len(caps) == 6 and len(set(caps)) == 6
    assert caps == captions(shape, 6)
    assert all(c == c.strip() and "  " not in c and "{" not in c for c in caps)
    assert not any(" a a" in f" {c}" or " a e" in f" {c}" for c in caps)
    # the parts named in captions are the ones the shape has
    if category == "chair":
        for seed in range(20):
            s = generate("chair", seed)
            text = " ".join(captions(s, 6))
            for negation in ("no armrests", "without armrests", "without arms"):
                text = text.replace(negation, "")
            if "armrest" in text or " arms" in text:
                assert s.has("armrests"), text


def test_captions_stays_the_function_after_every_module_is_imported():
    import core.shapes

    for name in ("chair", "table", "airplane", "car", "caption_templates", "dataset", "mesh"):
        importlib.import_module(f"core.shapes.{name}")
    assert callable(core.shapes.captions) and core.shapes.captions(generate("car", 0), 2)


@pytest.mark.parametrize("category", CATEGORIES)
def test_captions_say_what_a_shape_lacks_for_every_attribute(category):
    """Zero-shot part presence compares 'with X' and 'without X': both must be taught."""
    gen = generator(category)
    said = {a: 0 for a in gen.attributes}
    module = importlib.import_module(f"core.shapes.{category}")
    lacks = module.LACKS_WORDS  # the generator's "without X" phrases
    for seed in range(150):
        shape = generate(category, seed)
        text = " | ".join(captions(shape, 6))
        for a in gen.attributes:
            if not shape.attributes[a] and any(neg in text for neg in lacks[a]):
                said[a] += 1
    assert all(v > 0 for v in said.values()), said
