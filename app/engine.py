"""The real engine for the window: its factory, and how many torch threads it gets.

No Qt here: the window gets ``engine_factory(settings)`` injected (tests inject a fake),
and ``core.explore`` is imported only when the first explorer is made, on the worker, so
the window opens and explains the problem when the engine or a bundle is missing.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import TYPE_CHECKING

from app.jobs import ExplorerFactory
from app.settings import DEFAULT_VL_BACKEND

if TYPE_CHECKING:
    from app.settings import AppSettings
    from core.explore.contract import ExplorerProtocol
    from core.shapes import Shape


def engine_threads(environ: Mapping[str, str] | None = None, cpus: int | None = None) -> int | None:
    """Torch threads for the engine's worker: ``CLIPXPLORE_ENGINE_THREADS`` if set, nothing
    (torch's own choice) where ``OMP_NUM_THREADS`` says, else one core less than the machine
    has, so the GUI thread and the 3D view keep one. Torch's default (every core) makes its
    threads spin against the GUI's; on a busy 2-core machine that made every engine call
    10-100 times slower (a co-optimization step 0.7 ms on one thread, 200 ms on two)."""
    env: Mapping[str, str] = os.environ if environ is None else environ
    if env.get("CLIPXPLORE_ENGINE_THREADS", "").strip():
        return max(1, int(env["CLIPXPLORE_ENGINE_THREADS"]))
    if env.get("OMP_NUM_THREADS", "").strip():
        return None
    return max(1, (cpus if cpus is not None else os.cpu_count() or 1) - 1)


class EngineFactory:
    """``category -> Explorer`` with the real engine, importing it only when first used.

    :meth:`demo_shapes` lists a category's demos from its shipped bundle's manifest without
    loading the engine, so the window lists them (with thumbnails) while torch and the bundle
    load behind it (:meth:`app.controller.Controller.load_demos`).
    """

    def __init__(self, settings: AppSettings) -> None:
        self.settings = settings

    def __call__(self, category: str) -> ExplorerProtocol:
        from core.explore import load_explorer  # lazy: the window opens even without the engine

        threads = engine_threads()
        if threads is not None:
            import torch

            torch.set_num_threads(threads)  # called on the worker, where every engine call runs
        return load_explorer(category, vl=self.settings.vl_backend)

    def demo_shapes(self, category: str, n: int) -> list[Shape] | None:
        """The demos of the shipped bundle (None for another VL model's: the engine lists those)."""
        if self.settings.vl_backend != DEFAULT_VL_BACKEND:
            return None
        from core.explore.demos import demo_shapes

        return demo_shapes(category, n)


def engine_factory(settings: AppSettings) -> ExplorerFactory:
    """The real engine's factory (:class:`EngineFactory`)."""
    return EngineFactory(settings)
