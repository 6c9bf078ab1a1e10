"""Sketch input under machine-made bad arrays: every one ends in a VLError (through the
vision-language backend) or an ExploreError (through Explorer.sketch_direction) with a
plain message, quickly; valid ones give unit vectors.

Shapes and dtypes at random (float16/32/64, bool, ints, complex, objects; 0-size, 1×1,
non-square, 3- and 4-channel, stacks), values at random (NaN, inf, outside [0, 1]), all
black, all white, inverted, a 10,000 × 10,000 image, and things that are not arrays.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from fuzz_support import (  # noqa: F401 (fuzz_case_summary is a fixture)
    bounded,
    check_refused,
    fuzz,
    fuzz_case_summary,
    record,
    warm_explorer,
)
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from core.errors import ExploreError, VLError
from core.explore import BUNDLES_DIR
from core.explore.explorer import ExploreConfig
from core.vl.base import MAX_INK_FRACTION, MAX_SKETCH_PX, MIN_INK_PIXELS

TIME_CAP_S = 5.0
MEMORY_CAP = 256 * 2**20
N = 50

pytestmark = pytest.mark.skipif(not (BUNDLES_DIR / "chair" / "manifest.json").exists(), reason="no shipped bundles")


@pytest.fixture(scope="module")
def explorer():
    return warm_explorer(ExploreConfig(co_opt_iterations=5))  # a real start, quickly


@pytest.fixture(scope="module")
def started(explorer):
    return explorer.start(explorer.demo_shapes(1)[0])


def _good_sketch(side: int = 64, dtype=np.uint8) -> np.ndarray:
    img = np.full((side, side), 255, np.uint8)
    img[side // 4 : side // 4 + 3, 4 : side - 4] = 0
    img[4 : side - 4, side // 2 : side // 2 + 3] = 0
    return img if dtype == np.uint8 else (img / 255).astype(dtype)


def _valid(img) -> bool:
    """What the checks accept: one square grey image 32..MAX px, uint8 or finite float in [0, 1],
    with some ink but not mostly ink."""
    if not isinstance(img, np.ndarray) or img.ndim != 2 or img.shape[0] != img.shape[1]:
        return False
    if not 32 <= img.shape[0] <= MAX_SKETCH_PX:
        return False
    if img.dtype == np.uint8:
        f = img / 255.0
    elif np.issubdtype(img.dtype, np.floating):
        with np.errstate(all="ignore"):
            if not np.isfinite(img).all() or img.min() < -1e-3 or img.max() > 1 + 1e-3:
                return False
        f = np.clip(img.astype(np.float32), 0, 1)
    else:
        return False
    ink = int((f < 128 / 255).sum())
    return MIN_INK_PIXELS <= ink <= MAX_INK_FRACTION * f.size


def _encode(explorer, img, target: str):
    def plain_message(error):
        assert str(error) and len(str(error)) < 300 and "Traceback" not in str(error), str(error)

    codes, error = check_refused(
        lambda: explorer.vl.encode_images(img), TIME_CAP_S, MEMORY_CAP, "encode_images", VLError, target, plain_message
    )
    if error is not None:
        return None
    assert codes.dtype == np.float32 and codes.shape[1] == explorer.vl.dim
    np.testing.assert_allclose(np.linalg.norm(codes, axis=1), 1, atol=1e-4)
    record(target, "encoded")
    return codes


DTYPES = st.sampled_from([np.uint8, np.float16, np.float32, np.float64, np.bool_, np.int8, np.int64, np.uint16, np.complex64])


@st.composite
def arrays_of_any_shape(draw):
    dtype = draw(DTYPES)
    shape = draw(
        st.one_of(
            st.tuples(st.integers(0, 80), st.integers(0, 80)),
            st.integers(28, 80).map(lambda s: (s, s)),
            st.tuples(st.integers(0, 3), st.integers(0, 64), st.integers(0, 64)),
            st.tuples(st.integers(30, 64), st.integers(30, 64), st.sampled_from([1, 3, 4])),
            hnp.array_shapes(min_dims=0, max_dims=5, max_side=6),
        )
    )
    if dtype in (np.float16, np.float32, np.float64):
        elements = st.floats(-2, 2, width=16) | st.sampled_from([0.0, 1.0, float("nan"), float("inf")])
    else:
        elements = None
    fill = draw(st.sampled_from(["random", "white", "black", "sketch"]))
    size = int(np.prod(shape))
    if fill == "random":
        return draw(hnp.arrays(dtype, shape, elements=elements))
    if fill == "sketch" and len(shape) == 2 and shape[0] == shape[1] and shape[0] >= 32:
        return _good_sketch(shape[0]).astype(dtype) if dtype == np.uint8 else (_good_sketch(shape[0]) / 255).astype(dtype)
    value = {"white": 255 if dtype in (np.uint8, np.int64, np.uint16) else 1, "black": 0}.get(fill, 0)
    return np.full(shape, value, dtype=dtype) if size < 10**6 else np.zeros(shape, dtype)


@fuzz(N * 2)
@given(img=arrays_of_any_shape())
def test_arrays_of_any_shape_and_dtype(explorer, img):
    codes = _encode(explorer, img, "sketch: arrays of any shape/dtype (encode_images)")
    stack = [img] if img.ndim == 2 else list(img) if img.ndim == 3 and img.shape[-1] not in (3, 4) else None
    good = stack is not None and len(stack) > 0 and all(_valid(x) for x in stack)
    assert (codes is not None) == good, (
        f"{'accepted a bad' if codes is not None else 'refused a good'} sketch {img.shape} {img.dtype}"
    )
    if codes is not None:
        assert len(codes) == len(stack)


NOT_ARRAYS = [
    None,
    5,
    3.5,
    "a chair",
    b"\x89PNG",
    {"a": 1},
    [],
    [[]],
    [[1, 2], [3]],
    [None],
    object(),
    [_good_sketch(), "x"],
    torch.zeros(64, 64, requires_grad=True),
    (_good_sketch(), _good_sketch(48)),
]


@pytest.mark.parametrize("thing", NOT_ARRAYS, ids=lambda t: type(t).__name__)
def test_things_that_are_not_sketches(explorer, thing):
    codes = _encode(explorer, thing, "sketch: not arrays")
    if isinstance(thing, tuple):  # two good sketches of different sizes: fine as a list
        assert codes is not None and len(codes) == 2
    else:
        assert codes is None


@pytest.mark.parametrize(
    "case",
    [
        "all white",
        "all black",
        "inverted",
        "10000 x 10000 float64",
        "1 x 1",
        "0 x 0",
        "NaN in one pixel",
        "bool mask",
        "int64",
        "3-channel",
        "4-channel",
    ],
)
def test_named_bad_sketches(explorer, started, case):
    good = _good_sketch(256)
    img = {
        "all white": np.full((256, 256), 255, np.uint8),
        "all black": np.zeros((256, 256), np.uint8),
        "inverted": 255 - good,
        "10000 x 10000 float64": None,
        "1 x 1": np.zeros((1, 1), np.uint8),
        "0 x 0": np.zeros((0, 0), np.uint8),
        "NaN in one pixel": np.where(np.arange(256 * 256).reshape(256, 256) == 7, np.nan, good / 255.0),
        "bool mask": good < 128,
        "int64": good.astype(np.int64),
        "3-channel": np.stack([good] * 3, -1),
        "4-channel": np.stack([good] * 4, -1),
    }[case]
    if img is None:  # 800 MB of float64 as a read-only view (no memory): refused before any copy
        img = np.broadcast_to(np.float64(1.0), (10_000, 10_000))
    words = {
        "all white": "empty",
        "all black": "all ink",
        "inverted": "inverted",
        "10000 x 10000 float64": "at most",
        "1 x 1": "at least 32",
        "0 x 0": "at least 32",
        "NaN in one pixel": "NaN",
        "bool mask": "boolean",
        "int64": "dtype",
        "3-channel": "colour",
        "4-channel": "colour",
    }[case]
    _, error, _ = bounded(lambda: explorer.vl.encode_images(img), 1.0, 16 * 2**20, case)
    assert isinstance(error, VLError) and words in str(error), f"{case}: {error!r}"
    _, error, _ = bounded(lambda: explorer.sketch_direction(started, img), 1.0, 16 * 2**20, case)
    assert isinstance(error, ExploreError) and words in str(error), f"{case}: {error!r}"
    record("sketch: named bad sketches (both paths)", "refused")


@fuzz(N)
@given(img=arrays_of_any_shape())
def test_sketch_direction_with_any_array(explorer, started, img):
    direction, error, _ = bounded(lambda: explorer.sketch_direction(started, img), TIME_CAP_S, MEMORY_CAP, "sketch_direction")
    target = "sketch: arrays of any shape/dtype (sketch_direction)"
    if error is not None:
        assert isinstance(error, ExploreError), f"{type(error).__name__}: {error}"
        assert "sketch" in str(error)
        record(target, "refused")
        return
    assert img.ndim == 2 and _valid(img)
    assert np.isfinite(direction.vector).all() and np.linalg.norm(direction.vector) > 0
    record(target, "direction")


def test_a_good_sketch_still_works_after_the_checks(explorer, started):
    for dtype in (np.uint8, np.float32, np.float64, np.float16):
        d = explorer.sketch_direction(started, _good_sketch(256, dtype))
        assert np.isfinite(d.vector).all() and np.linalg.norm(d.vector) > 0
    with pytest.raises(ExploreError, match="one edited sketch"):
        explorer.sketch_direction(started, np.stack([_good_sketch(256)] * 2))
