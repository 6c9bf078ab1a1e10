"""The procedural shape world: chairs, tables, airplanes and cars with exact SDFs and part labels.

Entry points: :func:`generate`, :func:`toggle`, :func:`sdf`, :func:`sdf_grid`,
:func:`captions`, :func:`build_dataset`, :func:`load_mesh` and the mesh helpers.
"""

from core.shapes.world import (
    CATEGORIES,
    DEFAULT_TRUNCATION,
    GENERATOR_VERSION,
    STYLED_WORLD,
    WORLDS,
    Shape,
    attributes,
    captions,
    changed_primitives,
    generate,
    generator,
    grid_axis,
    grid_points,
    part_region,
    primitive_mesh,
    sdf,
    sdf_grid,
    toggle,
    toggled_attributes,
    with_style,
)

__all__ = [
    "CATEGORIES",
    "DEFAULT_TRUNCATION",
    "GENERATOR_VERSION",
    "STYLED_WORLD",
    "WORLDS",
    "Shape",
    "attributes",
    "captions",
    "changed_primitives",
    "generate",
    "generator",
    "grid_axis",
    "grid_points",
    "part_region",
    "primitive_mesh",
    "sdf",
    "sdf_grid",
    "toggle",
    "toggled_attributes",
    "with_style",
]
