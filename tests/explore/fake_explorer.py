"""A stand-in for the engine that ``clipxplore explore`` drives: instant, and able to stop mid-run.

``install(monkeypatch)`` makes :func:`core.explore.explorer.load_explorer` return it, so the
command's checks, writes and folder handling run for real while no model is loaded. With
``CLIPXPLORE_FAKE_BLOCK=PATH`` set, the start waits until PATH exists (a test kills it there,
or runs a second command beside it).
"""

from __future__ import annotations

import os
import time
from types import SimpleNamespace

import numpy as np
import trimesh

from core.explore.config import DEFAULT_CONFIG
from core.explore.contract import Direction, StartResult

ATTRIBUTES = ("armrests", "stretchers")


class FakeExplorer:
    def __init__(self, category: str = "chair") -> None:
        self.category = category
        self.attributes = ATTRIBUTES
        self.vl = SimpleNamespace(describe=lambda: {"name": "fake"}, encode_images=lambda img: np.ones((1, 4), np.float32))
        self.fail_after_start: Exception | None = None

    def _mesh(self, alpha: float = 0.0) -> trimesh.Trimesh:
        box = trimesh.creation.box((0.5, 0.5 + 0.1 * alpha, 0.5))
        return trimesh.Trimesh(box.vertices, box.faces, process=False)

    def start(self, obj):
        block = os.environ.get("CLIPXPLORE_FAKE_BLOCK")
        result = StartResult(
            source=obj,
            sketch=np.full((256, 256), 255, np.uint8),
            clip_code=np.ones(4, np.float32),
            clip_code_opt=np.ones(4, np.float32),
            shape_code=np.ones(4, np.float32),
            loss_curve=[1.0, 0.5],
            iterations=2,
            seconds=0.0,
            input_mesh=self._mesh(),
            reconstruction=self._mesh(),
            description="a chair",
            present={a: False for a in ATTRIBUTES},
        )
        if block:
            open(block + ".started", "w").close()
            while not os.path.exists(block):
                time.sleep(0.02)
        return result

    def decode(self, code, resolution="preview"):
        return self._mesh()

    def attribute_calibration(self, name, add):
        return ("svm", 1.0)

    def direction(self, spec, start=None):
        if self.fail_after_start is not None:
            raise self.fail_after_start
        return Direction(np.ones(4, np.float32), spec.mode, f"fake {spec.mode}")

    def alpha_range(self, mode):
        return dict(DEFAULT_CONFIG.alpha_ranges)[mode]

    def default_alpha(self, mode):
        return 1.0

    def candidates(self, start, direction, n=8, resolution="preview"):
        return [SimpleNamespace(alpha=a, mesh=self._mesh(a), code=None) for a in np.linspace(0, 1, n)]

    def auto_alpha(self, start, direction, edited, n=16):
        cands = self.candidates(start, direction, n)
        return SimpleNamespace(
            alpha=cands[0].alpha, index=0, measure="drawing", candidates=cands, similarities=[1.0] * n, distances=[0.0] * n
        )

    def mesh_at(self, start, direction, alpha, resolution="preview"):
        return self._mesh(alpha)

    def render_sketch(self, mesh):
        return np.full((256, 256), 255, np.uint8)


def install(monkeypatch, engine: FakeExplorer | None = None) -> FakeExplorer:
    import core.explore.explorer as explorer

    engine = engine or FakeExplorer()
    monkeypatch.setattr(explorer, "load_explorer", lambda category, vl="embedded", *a, **k: engine)
    return engine
