"""What the real-mesh run (``scripts/bench/bench_realshapes.py``) does to each file, shared
with its test (``tests/reliability/test_realshapes.py``): the deterministic sketch edit and
the one direction per mode that every real mesh is explored along.

- :func:`edited_sketch`: the rendered sketch with its lowest quarter of ink erased and a bar
  drawn across the middle, a stand-in for a designer's edit;
- :func:`mode_specs`: attribute (the category's first attribute toggled), text ("a <category>
  with <first attribute>" from the start's own description) and sketch (:func:`edited_sketch`);
- :func:`run_modes`: each of them at the mode's default α, the result's face count or the error.
"""

from __future__ import annotations

import time

import cv2
import numpy as np

from core.explore.contract import MODES, DirectionSpec, ExplorerProtocol, Mode, StartResult
from core.vl.prompts import attribute_prompt_pair

ModeResult = dict[str, bool | int | float | str]


def edited_sketch(sketch: np.ndarray) -> np.ndarray:
    """A deterministic edit: the lowest quarter of the ink erased, a bar drawn across the middle."""
    out = sketch.copy()
    rows = np.nonzero((sketch < 128).any(axis=1))[0]
    cols = np.nonzero((sketch < 128).any(axis=0))[0]
    if len(rows) == 0:
        return out
    top, bottom = int(rows[0]), int(rows[-1])
    out[bottom - (bottom - top) // 4 : bottom + 1] = 255
    mid = (top + bottom) // 2
    cv2.line(out, (int(cols[0]), mid), (int(cols[-1]), mid), 0, 3)
    return out


def mode_specs(ex: ExplorerProtocol, start: StartResult) -> dict[Mode, DirectionSpec]:
    """One direction per mode for ``start``: its first attribute toggled, its text, its sketch edited."""
    first = ex.attributes[0]
    sign = -1.0 if start.present.get(first) else 1.0
    return {
        "attribute": DirectionSpec("attribute", weights={first: sign}),
        "text": DirectionSpec("text", target=attribute_prompt_pair(ex.category, first)[0]),
        "sketch": DirectionSpec("sketch", sketch=edited_sketch(start.sketch)),
    }


def run_modes(ex: ExplorerProtocol, start: StartResult) -> dict[Mode, ModeResult]:
    """Each mode at its default α: the preview mesh's face count and the time, or the error (never raised)."""
    specs = mode_specs(ex, start)
    out: dict[Mode, ModeResult] = {}
    for mode in MODES:
        t0 = time.perf_counter()
        try:
            mesh = ex.mesh_at(start, ex.direction(specs[mode], start), ex.default_alpha(mode), "preview")
            faces = len(mesh.faces)
            out[mode] = {"faces": faces, "ok": faces > 0, "seconds": round(time.perf_counter() - t0, 3)}
        except Exception as exc:  # recorded: the run reports every failure
            out[mode] = {"ok": False, "error": f"{type(exc).__name__}: {exc}"}
    return out
