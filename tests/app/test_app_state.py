"""The exploration state (app.state), without Qt: one version number decides which results are shown."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from app.jobs import EngineInfo, Started
from app.state import RECONSTRUCTION_CAPTION, ExplorationState, same_spec
from core.explore.contract import Candidate, Direction, DirectionSpec

REPO = Path(__file__).resolve().parents[2]
GUI_PACKAGES = ("PySide6", "shiboken6", "pyvista", "pyvistaqt", "vtkmodules")


def _started() -> Started:
    info = EngineInfo("chair", ("armrests",), {"attribute": (-1.0, 2.0)}, {"attribute": 1.0})
    return Started("chair", object(), object(), object(), info)  # stand-ins: the state never looks inside


def _state_with_a_start() -> ExplorationState:
    state = ExplorationState()
    state.begin("chair", object(), {"kind": "shape"})
    state.started = _started()
    return state


def _candidates(n: int = 3) -> list[Candidate]:
    return [Candidate(float(a), trimesh.creation.box(), np.zeros(4, np.float32)) for a in range(n)]


def test_the_state_and_the_jobs_import_no_qt():
    code = f"import sys, app.state, app.jobs\nprint(sorted({{m.split('.')[0] for m in sys.modules}} & set({GUI_PACKAGES!r})))"
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def test_a_new_input_makes_every_earlier_job_out_of_date():
    state = ExplorationState()
    assert state.is_current(state.version) and state.is_current(None)
    first = state.begin("chair", object(), {"kind": "shape"})
    assert state.starting and state.category == "chair" and state.started is None
    second = state.begin("table", object(), {"kind": "shape"})
    assert second == first + 1
    assert not state.is_current(first) and state.is_current(second)
    assert state.is_current(None)  # jobs that belong to no exploration (file writes) always are


def test_nothing_is_asked_before_a_start():
    state = ExplorationState()
    state.begin("chair", object(), {"kind": "shape"})
    version = state.version
    assert not state.ask(DirectionSpec("attribute", weights={"armrests": 1.0}))
    assert state.version == version and state.spec is None


def test_a_new_direction_is_a_new_version_the_same_one_again_is_not():
    state = _state_with_a_start()
    spec = DirectionSpec("attribute", weights={"armrests": 1.0})
    v0 = state.version
    assert state.ask(spec) and state.version == v0 + 1
    assert state.spec == spec and state.direction is None and not state.can_move()
    assert not state.ask(DirectionSpec("attribute", weights={"armrests": 1.0}))  # found or being found: once
    assert state.version == v0 + 1
    assert state.ask(spec, force=True) and state.version == v0 + 2  # auto α always asks again
    state.found(Direction(np.ones(4, np.float32), "attribute", "armrests"))
    assert state.can_move() and state.version == v0 + 2  # the answer is no new version
    assert state.ask(None) and state.version == v0 + 3 and state.direction is None
    assert state.ask(None) and state.version == v0 + 4  # no direction: the reconstruction, each time


def test_sketch_requests_compare_their_pixels():
    a = np.full((8, 8), 255, np.uint8)
    b = a.copy()
    b[3, 3] = 0
    assert same_spec(DirectionSpec("sketch", sketch=a), DirectionSpec("sketch", sketch=a.copy()))
    assert not same_spec(DirectionSpec("sketch", sketch=a), DirectionSpec("sketch", sketch=b))
    assert not same_spec(DirectionSpec("sketch", sketch=a), None) and same_spec(None, None)
    state = _state_with_a_start()
    assert state.ask(DirectionSpec("sketch", sketch=a))
    assert not state.ask(DirectionSpec("sketch", sketch=a.copy()))
    assert state.ask(DirectionSpec("sketch", sketch=b))


def test_moving_along_a_direction_keeps_the_version():
    # a drag shows each newer alpha as it arrives: the shape at another alpha is no new version
    state = _state_with_a_start()
    state.ask(DirectionSpec("text", target="a chair with armrests"))
    state.found(Direction(np.ones(4, np.float32), "text", "a chair → a chair with armrests"))
    version, mesh = state.version, trimesh.creation.box()
    state.show(mesh, 0.25, "preview")
    state.show(mesh, 0.5, "final")
    assert state.version == version
    assert (state.mesh, state.alpha, state.resolution) == (mesh, 0.5, "final")


def test_picking_a_candidate_is_a_new_version_and_leaving_it_is_not():
    state = _state_with_a_start()
    state.ask(DirectionSpec("attribute", weights={"armrests": 1.0}))
    state.found(Direction(np.ones(4, np.float32), "attribute", "armrests"))
    state.set_candidates(_candidates(3))
    version = state.version
    assert state.pick(5) is None and state.version == version and state.picked is None
    cand = state.pick(1)
    assert cand is state.candidates[1] and state.picked == 1
    assert state.version == version + 1  # a mesh asked for before the pick is out of date
    assert state.unpick() and state.picked is None and not state.unpick()
    assert state.version == version + 1


def test_a_failed_direction_goes_back_to_none_as_a_new_version():
    state = _state_with_a_start()
    state.ask(DirectionSpec("attribute", weights={"armrests": 1.0}))
    state.set_candidates(_candidates(2))
    version = state.version
    state.lose_direction()
    assert state.version == version + 1
    assert state.spec is None and state.direction is None and state.candidates == []


def test_a_new_direction_drops_the_candidates_and_the_pick():
    state = _state_with_a_start()
    state.ask(DirectionSpec("attribute", weights={"armrests": 1.0}))
    state.set_candidates(_candidates(3))
    state.pick(2)
    state.ask(DirectionSpec("attribute", weights={"armrests": -1.0}))
    assert state.candidates == [] and state.picked is None


@pytest.mark.parametrize(
    ("spec", "label", "caption"),
    [
        (DirectionSpec("text", target="a tall chair"), "", "“a tall chair” · α = 0.50 · preview"),
        (DirectionSpec("sketch", sketch=np.zeros((2, 2), np.uint8)), "", "your sketch · α = 0.50 · preview"),
        (DirectionSpec("attribute", weights={"tall_back": 1.0}), "tall_back", "tall back · α = 0.50 · preview"),
    ],
)
def test_the_caption_names_the_direction(spec, label, caption):
    state = _state_with_a_start()
    state.ask(spec)
    state.found(Direction(np.ones(4, np.float32), spec.mode, label))
    assert state.caption(0.5, "preview") == caption
    assert state.caption(1.0, "final").endswith("α = 1.00")
    assert RECONSTRUCTION_CAPTION.startswith("Your shape")  # at α = 0 the result is the input itself
    assert "α" not in RECONSTRUCTION_CAPTION  # the slider shows the default α before any direction


def test_a_failed_start_forgets_the_session_to_restore():
    state = ExplorationState()
    restore = object()
    state.begin("chair", object(), {"kind": "shape"}, restore)
    assert state.restore is restore
    state.start_failed()
    assert not state.starting and state.restore is None


def test_a_failed_start_goes_back_to_the_last_good_state_and_a_finished_one_lets_it_go():
    state = ExplorationState()
    state.begin("chair", "first", {"kind": "shape"})
    assert state.start_failed() is False and state.started is None  # nothing before it
    state.begin("chair", "first", {"kind": "shape"})
    state.start_done("started-first")
    spec = DirectionSpec("attribute", weights={"armrests": 1.0})
    state.ask(spec)
    state.alpha = 0.7
    version = state.begin("table", "second", {"kind": "mesh"})
    assert state.started is None and state.spec is None
    assert state.start_failed() is True and state.version > version
    assert state.started == "started-first" and state.spec == spec and state.alpha == 0.7 and state.category == "chair"
    state.begin("table", "third", {"kind": "mesh"})
    state.start_done("started-third")
    assert state.start_failed() is False and state.started == "started-third"  # the older one was let go
