"""How many torch threads the window gives the engine's worker (app.engine.engine_threads)."""

from __future__ import annotations

from app.engine import engine_threads


def test_one_core_is_left_to_the_gui_by_default():
    assert engine_threads({}, cpus=2) == 1
    assert engine_threads({}, cpus=8) == 7
    assert engine_threads({}, cpus=1) == 1


def test_the_environment_decides_when_it_says():
    assert engine_threads({"CLIPXPLORE_ENGINE_THREADS": "3"}, cpus=2) == 3
    assert engine_threads({"CLIPXPLORE_ENGINE_THREADS": "0"}, cpus=2) == 1
    assert engine_threads({"OMP_NUM_THREADS": "2"}, cpus=8) is None  # torch already follows it
