"""The session reader under machine-made bad files: every one ends in a SessionError with
a plain message (or a valid state when the change left one), quickly and within memory.

Random JSON documents, a valid session with one field replaced, removed or added,
random and damaged bytes, numbers past float range and digit limits, nesting past the
recursion limit, huge strings, invalid base64 and PNG (including a PNG whose header
declares a 100,000-px image), and shape records changed after saving.
"""

from __future__ import annotations

import base64
import copy
import json
import math
import struct
import zlib

import cv2
import numpy as np
import pytest
from fuzz_support import check_refused, fuzz, fuzz_case_summary, record  # noqa: F401 (fuzz_case_summary is a fixture)
from hypothesis import given
from hypothesis import strategies as st

from app.session import MAX_CANDIDATES, SessionError, SessionState, load_session, save_session
from core.shapes import generate

TIME_CAP_S = 5.0
MEMORY_CAP = 96 * 2**20
N = 80


def _valid_state() -> SessionState:
    sketch = np.full((64, 64), 255, np.uint8)
    sketch[20:24, 5:60] = 0
    source = {"kind": "shape", "shape": generate("chair", 7).to_json()}
    return SessionState("chair", source, "text", {"armrests": 0.5}, "a chair with armrests", "a chair", 0.75, 2, 6, sketch)


VALID = _valid_state().to_json()
VALID_MESH = {**VALID, "source": {"kind": "mesh", "path": "/somewhere/chair.obj", "up": "z"}}


def _load(tmp_path, data: bytes, target: str) -> SessionState | None:
    path = tmp_path / "fuzz.clipx"
    path.write_bytes(data)

    def plain_message(error):
        text = str(error)
        assert "fuzz.clipx" in text and len(text) < 400 and "Traceback" not in text, text

    state, error = check_refused(
        lambda: load_session(path), TIME_CAP_S, MEMORY_CAP, "load_session", SessionError, target, plain_message
    )
    if error is not None:
        return None
    _check_state(state, tmp_path)
    record(target, "accepted")
    return state


def _check_state(state: SessionState, tmp_path) -> None:
    """An accepted state holds only sane values, and saves and reads back to itself."""
    assert isinstance(state.category, str) and isinstance(state.text_target, str) and isinstance(state.text_source, str)
    assert math.isfinite(state.alpha) and all(math.isfinite(v) for v in state.attributes.values())
    assert 1 <= state.n_candidates <= MAX_CANDIDATES
    assert state.picked_candidate is None or 0 <= state.picked_candidate < MAX_CANDIDATES
    assert state.sketch is None or (state.sketch.ndim == 2 and state.sketch.dtype == np.uint8)
    again = load_session(save_session(tmp_path / "again.clipx", state))
    assert again.to_json() == state.to_json()


JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20),
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=12), inner, max_size=5),
    max_leaves=30,
)
FIELD_VALUES = st.one_of(
    JSON,
    st.sampled_from([float("nan"), float("inf"), -float("inf"), 10**400, -1, 0, 2**63, True, "", "\x00", "x" * 5000]),
)


def _paths(obj, prefix=()):
    """Every key path into a JSON document."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield (*prefix, k)
            yield from _paths(v, (*prefix, k))


VALID_PATHS = sorted(set(_paths(VALID)) | set(_paths(VALID_MESH)), key=str)


def _dumps(doc) -> bytes:
    return json.dumps(doc, allow_nan=True).encode()


@fuzz(N)
@given(doc=JSON)
def test_random_json_documents(tmp_path, doc):
    _load(tmp_path, _dumps(doc), "session: random JSON")


@fuzz(N * 3)
@given(
    base=st.sampled_from([VALID, VALID_MESH]),
    where=st.sampled_from(VALID_PATHS),
    action=st.sampled_from(["replace", "delete", "add"]),
    value=FIELD_VALUES,
)
def test_one_field_replaced_removed_or_added(tmp_path, base, where, action, value):
    doc = copy.deepcopy(base)
    node = doc
    for key in where[:-1]:
        if not isinstance(node, dict) or key not in node:
            return  # a path of the other base
        node = node[key]
    if not isinstance(node, dict) or where[-1] not in node:
        return
    if action == "replace":
        node[where[-1]] = value
    elif action == "delete":
        del node[where[-1]]
    else:
        node[where[-1] + "_extra"] = value
    state = _load(tmp_path, _dumps(doc), "session: one field changed")
    if state is not None and action == "replace" and where[:2] == ("source", "shape"):
        # a changed shape record is accepted only when its seed still rebuilds it
        assert (
            generate(state.category, state.source["shape"]["seed"], state.source["shape"]["attributes"]).to_json()
            == state.source["shape"]
        )


@fuzz(N)
@given(data=st.binary(max_size=2048))
def test_random_bytes(tmp_path, data):
    _load(tmp_path, data, "session: random bytes")


@fuzz(N)
@given(cut=st.floats(0, 1), flips=st.lists(st.tuples(st.floats(0, 1), st.integers(1, 255)), max_size=3))
def test_truncated_and_flipped_copies(tmp_path, cut, flips):
    text = bytearray(_dumps(VALID))
    text = text[: int(len(text) * cut)] if cut < 1 else text
    for where, mask in flips:
        if text:
            text[min(int(where * len(text)), len(text) - 1)] ^= mask
    _load(tmp_path, bytes(text), "session: truncated/flipped")


def _png_chunk(kind: bytes, body: bytes) -> bytes:
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))


def _png(width: int, height: int, rows: bytes | None = None, depth: int = 8, colour: int = 0) -> bytes:
    ihdr = struct.pack(">IIBBBBB", width, height, depth, colour, 0, 0, 0)
    data = zlib.compress(rows if rows is not None else b"\0" * (height * (width + 1)), 9)
    return b"\x89PNG\r\n\x1a\n" + _png_chunk(b"IHDR", ihdr) + _png_chunk(b"IDAT", data) + _png_chunk(b"IEND", b"")


def _bomb(side: int) -> bytes:
    """A small PNG whose header declares ``side`` × ``side`` px. Fully compressed, 30,000 px
    a side is a 0.95 MB file; before the header check the reader took 8 s and 1.7 GB to
    decode it. Only the first rows are written here: the header is what must be refused."""
    rows = (b"\0" + b"\xff" * side) * 16
    ihdr = struct.pack(">IIBBBBB", side, side, 8, 0, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n" + _png_chunk(b"IHDR", ihdr) + _png_chunk(b"IDAT", zlib.compress(rows, 9)) + _png_chunk(b"IEND", b"")
    )


def _b64(raw: bytes) -> str:
    return base64.b64encode(raw).decode()


SKETCHES = {
    "not base64": "@@@not base64@@@",
    "base64 of text": _b64(b"hello, not an image"),
    "base64 of a JPEG": _b64(cv2.imencode(".jpg", np.zeros((64, 64), np.uint8))[1].tobytes()),
    "PNG signature only": _b64(b"\x89PNG\r\n\x1a\n"),
    "truncated PNG": _b64(_png(64, 64)[:60]),
    "PNG with a bad checksum": _b64(_png(64, 64)[:-5] + b"\0\0\0\0\0"),
    "PNG of 0 x 0 px": _b64(_png(0, 0, b"")),
    "PNG declaring 30,000 px a side": _b64(_bomb(30_000)),
    "PNG declaring 100,000 px a side": _b64(_bomb(100_000)),
    "PNG declaring 2^31 px a side": _b64(_png(2**31 - 1, 2**31 - 1, b"")),
    "empty string": "",
    "a number": 12,
    "a list": [1, 2, 3],
}
GOOD_SKETCHES = {
    "16-bit grey PNG": _b64(cv2.imencode(".png", np.full((64, 64), 40000, np.uint16))[1].tobytes()),
    "colour PNG": _b64(cv2.imencode(".png", np.full((64, 64, 3), 200, np.uint8))[1].tobytes()),
    "1 x 1 PNG": _b64(cv2.imencode(".png", np.zeros((1, 1), np.uint8))[1].tobytes()),
}


@pytest.mark.parametrize("case", list(SKETCHES))
def test_bad_sketch_images(tmp_path, case):
    doc = {**VALID, "sketch_png": SKETCHES[case]}
    state = _load(tmp_path, _dumps(doc), "session: sketch images")
    if case == "empty string":
        assert state is not None and state.sketch is None  # no sketch saved
    else:
        assert state is None, case
    if "declaring" in case:  # refused from the header, before decoding
        with pytest.raises(SessionError, match="px"):
            load_session(tmp_path / "fuzz.clipx")


@pytest.mark.parametrize("case", list(GOOD_SKETCHES))
def test_other_png_kinds_are_read_as_grey(tmp_path, case):
    state = _load(tmp_path, _dumps({**VALID, "sketch_png": GOOD_SKETCHES[case]}), "session: sketch images")
    assert state is not None and state.sketch.dtype == np.uint8 and state.sketch.ndim == 2


EXTREMES = {
    "nested 100,000 deep": b'{"format": "clipxplore-session", "version": 1, "x": ' + b"[" * 100_000 + b"]" * 100_000 + b"}",
    "alpha 1e400": _dumps(VALID).replace(b'"alpha": 0.75', b'"alpha": 1e400'),
    "alpha NaN": _dumps(VALID).replace(b'"alpha": 0.75', b'"alpha": NaN'),
    "alpha of 5,000 digits": _dumps(VALID).replace(b'"alpha": 0.75', b'"alpha": ' + b"9" * 5000),
    "n_candidates 10^30": _dumps(VALID).replace(b'"n_candidates": 6', b'"n_candidates": 1' + b"0" * 30),
    "a 20 MB prompt": _dumps({**VALID, "text_target": "a" * 20_000_000}),
    "a 40,000-character prompt": _dumps({**VALID, "text_source": "a chair " * 5000}),
    "a 40 MB file": b" " * (40 * 2**20),
    "UTF-16 text": json.dumps(VALID).encode("utf-16"),
    "lone surrogate escape": _dumps(VALID).replace(b'"a chair"', b'"\\ud800"'),
    "empty file": b"",
    "mesh path with a NUL": _dumps({**VALID_MESH, "source": {"kind": "mesh", "path": "a\x00b.obj"}}),
    "seed changed": _dumps({**VALID, "source": {"kind": "shape", "shape": {**VALID["source"]["shape"], "seed": 8}}}),
    "negative seed": _dumps({**VALID, "source": {"kind": "shape", "shape": {**VALID["source"]["shape"], "seed": -1}}}),
    "a parameter changed": _dumps(
        {
            **VALID,
            "source": {
                "kind": "shape",
                "shape": {**VALID["source"]["shape"], "params": {**VALID["source"]["shape"]["params"], "seat_w": float("nan")}},
            },
        }
    ),
    "conflicting attributes": _dumps(
        {
            **VALID,
            "source": {
                "kind": "shape",
                "shape": {**VALID["source"]["shape"], "attributes": {a: True for a in VALID["source"]["shape"]["attributes"]}},
            },
        }
    ),
    "category of another shape": _dumps({**VALID, "category": "table"}),
}


@pytest.mark.parametrize("case", list(EXTREMES))
def test_extreme_documents(tmp_path, case):
    memory = MEMORY_CAP if "MB" not in case else 200 * 2**20  # the 20 MB prompt itself is read
    path = tmp_path / "fuzz.clipx"
    path.write_bytes(EXTREMES[case])

    def names_the_file(error):
        assert case != "lone surrogate escape", f"{case}: {error!r}"
        assert "fuzz.clipx" in str(error)

    state, error = check_refused(
        lambda: load_session(path), TIME_CAP_S, memory, case, SessionError, "session: extreme documents", names_the_file
    )
    if case == "lone surrogate escape":  # valid JSON; the text is kept and saves back
        assert error is None
        _check_state(state, tmp_path)
        record("session: extreme documents", "accepted")
        return
    assert error is not None, f"{case}: accepted"
