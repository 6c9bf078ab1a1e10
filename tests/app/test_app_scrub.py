"""Scrubbing α: once a direction is shown the engine decodes the trajectory's grids ahead in the
background (core.explore.scrub); a drag's previews are blended from them, the shape the hand
settles on and every export are exact decodes, and nothing of an old direction is shown.

No clock: the fake engine's grid_at can be held on a gate, and the checks are counts and identities."""

from __future__ import annotations

import threading

import numpy as np
import trimesh
from app_harness import (  # noqa: F401
    SIGNAL_TIMEOUT_MS,
    drag_slider,
    explorer,
    make_window,
    needs_display,
    settle,
    start_demo,
)
from fake_engine import fake_factory


def _tick(qtbot, w, index: int = 0) -> None:
    with qtbot.waitSignal(w.directionShown, timeout=SIGNAL_TIMEOUT_MS):
        w.modes.checkbox(w.modes.attribute_names()[index]).click()


def _decoded_ahead(qtbot, w):
    """Wait until every grid of the trajectory on screen is decoded; its grids."""
    qtbot.waitUntil(
        lambda: w.controller.scrub_grids() is not None and w.controller.scrub_grids().complete(), timeout=SIGNAL_TIMEOUT_MS
    )
    settle(qtbot, w)
    return w.controller.scrub_grids()


def _started_with_grid_gate(qtbot, make_window):
    """A window on a fake engine whose grid_at waits for the returned gate (open until cleared), a demo started."""
    gate = threading.Event()
    gate.set()
    w = make_window(factory=fake_factory(grid_gate=gate))
    start_demo(qtbot, w)
    return w, gate


@needs_display
def test_a_drag_over_decoded_grids_is_blended_and_the_release_is_exact(qtbot, make_window):
    w = make_window()
    w.controller.scrub.exact_ahead = False  # the lattice's grids only: the release decodes its shape
    start_demo(qtbot, w)
    _tick(qtbot, w)
    ex = explorer(w)
    grids = _decoded_ahead(qtbot, w)  # every lattice α decoded once, in the background
    direction = w.state.direction
    assert sorted(a for d, a in ex.grids_decoded if d is direction) == sorted(grids.alphas.tolist())
    before = ex.count("mesh_at")
    shown: list[tuple[str, bool]] = []
    alphas: list[float] = []
    w.meshShown.connect(lambda res, a: (shown.append((res, bool(w.state.mesh.metadata.get("blended")))), alphas.append(a)))
    with qtbot.waitSignal(w.meshShown, timeout=SIGNAL_TIMEOUT_MS, check_params_cb=lambda res, _a: res == "final"):
        drag_slider(qtbot, w.slider, [0.21, 0.36, 0.51, 0.66, 0.81])
    settle(qtbot, w)
    previews = [(b, a) for (res, b), a in zip(shown[:-2], alphas[:-2], strict=True) if res == "preview"]
    assert any(b for b, _a in previews)
    # every preview of the drag was a blend, but at a lattice point: there the blend is its exact grid
    assert all(b == (grids.bracket(a)[0] != grids.bracket(a)[1]) for b, a in previews)
    # the release: the exact preview at once, then the final resolution, shown last
    assert shown[-2:] == [("preview", False), ("final", False)]
    assert ex.count("mesh_at") - before == 2  # the only exact decodes of the drag
    assert w.state.alpha == w.slider.alpha()


@needs_display
def test_the_decode_ahead_stops_when_the_direction_changes(qtbot, make_window):
    w, gate = _started_with_grid_gate(qtbot, make_window)
    ex = explorer(w)
    gate.clear()  # the first grid of the first direction is held on the worker
    _tick(qtbot, w, 0)
    first = w.state.direction
    qtbot.waitUntil(lambda: w.controller.outstanding() == 1 and w.queue.is_busy(), timeout=SIGNAL_TIMEOUT_MS)
    old_grids = w.controller.scrub_grids()
    assert old_grids is not None
    with qtbot.waitSignal(w.directionShown, timeout=SIGNAL_TIMEOUT_MS):
        w.modes.checkbox(w.modes.attribute_names()[0]).click()  # unticked: no direction
        w.modes.checkbox(w.modes.attribute_names()[1]).click()  # another one
        gate.set()
    grids = _decoded_ahead(qtbot, w)
    second = w.state.direction
    assert second is not first and old_grids.closed
    of_first = [a for d, a in ex.grids_decoded if d is first]
    assert len(of_first) <= 1  # only the grid that was already running when the direction changed
    assert set(grids.alphas.tolist()) <= {a for d, a in ex.grids_decoded if d is second}


@needs_display
def test_a_frame_of_an_old_direction_is_never_shown(qtbot, make_window):
    w = make_window()
    w.controller.scrub.frame_steps = None  # every frame blended on demand: one waits on the frame worker
    start_demo(qtbot, w)
    _tick(qtbot, w, 0)
    _decoded_ahead(qtbot, w)
    first = w.state.direction
    frames = w.controller.frames
    held, running = threading.Event(), threading.Event()
    frames.submit("busy", lambda: (running.set(), held.wait(60))[-1])  # the frame worker is busy (until set)
    assert running.wait(30)
    w.slider.slider.setSliderDown(True)
    w.slider.slider.setValue(w.slider.slider.value() + 10)  # a blended frame of the first direction waits
    assert frames.pending("frame")
    results: list = []
    w.controller.meshReady.connect(results.append)
    with qtbot.waitSignal(w.directionShown, timeout=SIGNAL_TIMEOUT_MS):
        w.modes.checkbox(w.modes.attribute_names()[1]).click()
    held.set()
    w.slider.slider.setSliderDown(False)
    settle(qtbot, w)
    assert w.state.direction is not first
    assert results and all(r.direction is w.state.direction for r in results)
    assert not w.state.mesh.metadata.get("blended")


@needs_display
def test_a_release_while_its_blend_is_on_its_way_still_settles_on_the_exact_shape(qtbot, make_window):
    w = make_window()
    w.controller.scrub.frame_steps = None  # every frame blended on demand: one waits on the frame worker
    w.controller.scrub.exact_ahead = False
    start_demo(qtbot, w)
    _tick(qtbot, w, 0)
    grids = _decoded_ahead(qtbot, w)
    ex = explorer(w)
    frames = w.controller.frames
    held, running = threading.Event(), threading.Event()
    frames.submit("busy", lambda: (running.set(), held.wait(60))[-1])  # the frame worker is busy (until set)
    assert running.wait(30)
    slider = w.slider.slider
    value = next(v for v in range(slider.value() + 1, slider.maximum()) if len(set(grids.bracket(w.slider.alpha_at(v)))) == 2)
    shown: list[tuple[str, bool]] = []
    w.meshShown.connect(lambda res, _a: shown.append((res, bool(w.state.mesh.metadata.get("blended")))))
    before = ex.count("mesh_at")
    slider.setSliderDown(True)
    slider.setValue(value)  # its blend waits on the frame worker
    assert frames.pending("frame") and not w.state.mesh.metadata.get("blended")
    slider.setSliderDown(False)  # released before the blend is on screen
    held.set()
    settle(qtbot, w)
    # the blend may land first, but the release ends on the exact shape, then the final one
    assert shown[-2:] == [("preview", False), ("final", False)]
    assert ex.count("mesh_at") - before == 2
    assert w.state.alpha == w.slider.alpha()


def _meshed_ahead(qtbot, w):
    """Wait until every frame of the trajectory on screen is meshed ahead; its frame lattice."""
    _decoded_ahead(qtbot, w)
    qtbot.waitUntil(
        lambda: w.controller.frames_ahead() is not None and w.controller.frames_ahead().complete(), timeout=SIGNAL_TIMEOUT_MS
    )
    settle(qtbot, w)
    return w.controller.frames_ahead()


@needs_display
def test_a_drag_over_frames_meshed_ahead_shows_them_and_no_old_ones(qtbot, make_window, monkeypatch):
    import app.jobs

    blended: list[float] = []
    frame_job = app.jobs.frame_job
    monkeypatch.setattr(app.jobs, "frame_job", lambda g, d, a: (blended.append(a), frame_job(g, d, a))[1])
    w = make_window()
    w.controller.scrub.exact_ahead = False  # the blends meshed ahead stay (the exact ones: the test above)
    start_demo(qtbot, w)
    _tick(qtbot, w, 0)
    first = _meshed_ahead(qtbot, w)
    shown: list = []
    w.meshShown.connect(lambda res, a: shown.append((res, a, w.state.mesh)) if res == "preview" else None)
    w.slider.slider.setSliderDown(True)
    for t in (0.3, 0.45, 0.6):  # each frame a lookup, no job
        with qtbot.waitSignal(w.meshShown, timeout=SIGNAL_TIMEOUT_MS):
            w.slider.slider.setValue(round(t * w.slider.steps))
        assert not blended  # no frame blended on demand
        assert shown and shown[-1][1] == w.slider.alpha()
        alpha, mesh = first.nearest(w.slider.alpha())
        assert shown[-1][2] is mesh and abs(alpha - w.slider.alpha()) <= first.step / 2 + 1e-9
        assert mesh.metadata.get("blended") == (alpha not in set(first.grids.alphas.tolist()))
    w.slider.slider.setSliderDown(False)
    settle(qtbot, w)
    with qtbot.waitSignal(w.directionShown, timeout=SIGNAL_TIMEOUT_MS):
        w.modes.checkbox(w.modes.attribute_names()[1]).click()
    assert first.closed and w.controller.frames_ahead() is not first
    old = {id(m) for m in first._frames.values()}
    shown.clear()
    w.slider.slider.setSliderDown(True)
    w.slider.slider.setValue(w.slider.slider.value() + 8)
    w.slider.slider.setSliderDown(False)
    settle(qtbot, w)
    assert all(id(m) not in old for _r, _a, m in shown)
    assert all(w.state.direction is not None for _ in shown)


def _exact_ahead(qtbot, w):
    """Wait until every frame of the trajectory on screen is the exact decode at its α; its frame lattice."""
    _meshed_ahead(qtbot, w)
    qtbot.waitUntil(
        lambda: w.controller.frames_ahead() is not None and w.controller.frames_ahead().exact_complete(),
        timeout=SIGNAL_TIMEOUT_MS,
    )
    settle(qtbot, w)
    return w.controller.frames_ahead()


@needs_display
def test_the_exact_frames_decoded_ahead_are_what_the_hand_settles_on(qtbot, make_window):
    w = make_window()
    start_demo(qtbot, w)
    _tick(qtbot, w, 0)
    frames = _exact_ahead(qtbot, w)
    ex = explorer(w)
    direction = w.state.direction
    # every frame α between lattice points was decoded exactly, once, after the lattice's grids
    decoded = [a for d, a in ex.grids_decoded if d is direction]
    between = frames.alphas[~frames.on_point]
    assert sorted(decoded[len(frames.grids.alphas) :]) == sorted(between.tolist())
    assert len(set(decoded)) == len(decoded)
    before = ex.count("mesh_at")
    shown: list = []
    w.meshShown.connect(lambda res, a: shown.append((res, a, w.state.mesh)))
    with qtbot.waitSignal(w.meshShown, timeout=SIGNAL_TIMEOUT_MS, check_params_cb=lambda res, _a: res == "final"):
        drag_slider(qtbot, w.slider, [0.2, 0.35, 0.5, 0.65, 0.8])
    settle(qtbot, w)
    previews = [(a, m) for res, a, m in shown if res == "preview"]
    assert previews and all(not m.metadata.get("blended") for _a, m in previews)  # every one exact
    assert all(frames.exact_at(a) is m for a, m in previews)  # a lookup, each at the hand's own α
    assert shown[-1][0] == "final" and shown[-1][1] == w.slider.alpha() == w.state.alpha
    assert ex.count("mesh_at") - before == 1  # the final resolution: nothing else decoded on release


@needs_display
def test_a_hand_resting_on_a_blend_gets_the_exact_frame_when_it_is_decoded(qtbot, make_window):
    w = make_window()
    w.controller.scrub.exact_ahead = False  # blends first, as before the exact frames come
    start_demo(qtbot, w)
    _tick(qtbot, w, 0)
    frames = _meshed_ahead(qtbot, w)
    w.slider.slider.setSliderDown(True)  # the hand holds the handle, between two lattice points
    with qtbot.waitSignal(w.meshShown, timeout=SIGNAL_TIMEOUT_MS):
        w.slider.slider.setValue(w.slider.slider.value() - 2)
    alpha = w.slider.alpha()
    assert w.state.mesh.metadata.get("blended") and frames.exact_at(alpha) is None
    w.controller.scrub.exact_ahead = True
    w.controller.scrub_ahead(alpha)  # the exact frames, nearest the hand first
    qtbot.waitUntil(lambda: not w.state.mesh.metadata.get("blended"), timeout=SIGNAL_TIMEOUT_MS)
    assert w.state.mesh is frames.exact_at(alpha) and w.state.alpha == alpha and w.slider.is_dragging()
    w.slider.slider.setSliderDown(False)
    settle(qtbot, w)


@needs_display
def test_an_export_is_the_exact_decode_even_while_a_blend_is_shown(qtbot, make_window, tmp_path):
    w = make_window()
    w.controller.scrub.exact_ahead = False  # the frame on screen stays a blend
    start_demo(qtbot, w)
    _tick(qtbot, w, 0)
    _decoded_ahead(qtbot, w)
    w.slider.slider.setSliderDown(True)  # mid-drag: the preview on screen is a blend
    with qtbot.waitSignal(w.meshShown, timeout=SIGNAL_TIMEOUT_MS):
        w.slider.slider.setValue(w.slider.slider.value() + 14)
    settle(qtbot, w)
    assert w.state.mesh.metadata.get("blended")
    path = tmp_path / "drag.obj"
    with qtbot.waitSignal(w.fileWritten, timeout=SIGNAL_TIMEOUT_MS):
        w.export_shape(path)
    w.slider.slider.setSliderDown(False)
    settle(qtbot, w)
    exact = explorer(w)._mesh(w.state.started.start, w.state.direction, w.state.alpha, "final")
    back = trimesh.load(path, force="mesh")
    assert len(back.faces) == len(exact.faces)
    assert np.allclose(back.bounds, exact.bounds, atol=1e-4)


@needs_display
def test_the_decode_ahead_does_not_say_working(qtbot, make_window):
    w, gate = _started_with_grid_gate(qtbot, make_window)
    gate.clear()  # the decode ahead is held, nothing else runs
    _tick(qtbot, w, 0)
    qtbot.waitUntil(
        lambda: w.controller.in_flight("decode-ahead") and not w.controller.in_flight("mesh"), timeout=SIGNAL_TIMEOUT_MS
    )
    assert w.queue.is_busy() and not w.controller.busy()
    assert w.busy_label.text() == ""
    w.controller.request_mesh(w.slider.alpha(), "final", channel="settle")  # a shape the user waits for
    assert w.controller.busy() and w.busy_label.text() == "working…"
    gate.set()
    _decoded_ahead(qtbot, w)
    assert w.busy_label.text() == ""
