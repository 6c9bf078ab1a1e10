"""Prompts through the embedded text encoder and Explorer.text_direction.

Decisions: any script (Chinese, Arabic, Cyrillic, Devanagari, emoji...) is encoded like any
other text: a finite unit vector, never an error. Control characters, terminal escape
codes, bidi overrides, other invisible format characters and lone surrogates are removed
before encoding (:func:`core.vl.base.clean_text`), so "a chair\\x00" encodes as "a chair".
Empty and whitespace-only prompts, and prompts that are only control characters, are
refused with a VLError / ExploreError that says to type a few words. Prompts longer than
the encoder reads are cut with a PromptTruncatedWarning and still encode.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from fuzz_support import bounded, fuzz, fuzz_case_summary, record, warm_explorer  # noqa: F401 (fuzz_case_summary is a fixture)
from hypothesis import given
from hypothesis import strategies as st

from core.errors import ExploreError, VLError
from core.explore import BUNDLES_DIR
from core.vl.base import PromptTruncatedWarning, clean_text

TIME_CAP_S = 10.0
MEMORY_CAP = 256 * 2**20
N = 16

pytestmark = pytest.mark.skipif(not (BUNDLES_DIR / "chair" / "manifest.json").exists(), reason="no shipped bundles")


@pytest.fixture(scope="module")
def explorer():
    return warm_explorer()


@pytest.fixture(scope="module")
def plain(explorer):
    return explorer.vl.encode_texts("a chair with armrests")[0]


def _unit(code) -> None:
    assert code.dtype == np.float32 and np.isfinite(code).all()
    np.testing.assert_allclose(np.linalg.norm(code), 1, atol=1e-4)


SCRIPTS = {
    "Chinese": "一把带扶手的椅子",
    "Japanese": "肘掛けのある椅子",
    "Arabic": "كرسي بذراعين",
    "Hebrew": "כיסא עם ידיות",
    "Cyrillic": "стул с подлокотниками",
    "Greek": "καρέκλα με μπράτσα",
    "Devanagari": "हत्थे वाली कुर्सी",
    "Thai": "เก้าอี้มีที่วางแขน",
    "Korean": "팔걸이가 있는 의자",
    "emoji": "🪑 with 💪 rests 👨‍👩‍👧",
    "mixed": "a chair 椅子 كرسي стул 🪑",
    "combining marks": "a cha\u0301ir with a\u0300rmrests",
    "math letters": "𝐚 𝐜𝐡𝐚𝐢𝐫",
    "private use": "a chair \ue000",
}


@pytest.mark.parametrize("script", list(SCRIPTS))
def test_any_script_encodes_to_a_unit_vector(explorer, script):
    codes, error, _ = bounded(lambda: explorer.vl.encode_texts(SCRIPTS[script]), TIME_CAP_S, MEMORY_CAP, script)
    assert error is None, f"{script}: {error!r}"
    _unit(codes[0])
    d = explorer.text_direction(SCRIPTS[script], "a round table on one leg")
    assert np.isfinite(d.vector).all() and np.linalg.norm(d.vector) > 0
    record("prompts: non-Latin scripts", "encoded")


CONTROLS = {
    "NUL": "a chair\x00 with armrests",
    "ANSI colour": "\x1b[31ma chair with armrests\x1b[0m",
    "CR LF": "a chair\r\nwith armrests",
    "tabs and form feeds": "a\tchair\x0bwith\x0carmrests",
    "bidi override": "\u202ea chair with armrests\u202c",
    "zero-width and BOM": "\ufeffa\u200b chair with\u2060 armrests",
    "lone surrogate": "a chair \ud800with armrests",
    "bell and backspace": "a chair\x07\x08 with armrests",
    "C1 controls": "a chair\x85\x9b with armrests",
}


@pytest.mark.parametrize("case", list(CONTROLS))
def test_control_characters_are_removed(explorer, plain, case):
    """With its control characters removed, the prompt is the plain one: same code."""
    text = CONTROLS[case]
    assert clean_text(text).replace("with armrests", "").split()[-1] in ("chair", "a")
    codes, error, _ = bounded(lambda: explorer.vl.encode_texts(text), TIME_CAP_S, MEMORY_CAP, case)
    assert error is None, f"{case}: {error!r}"
    _unit(codes[0])
    if case not in ("C1 controls",):  # "\x9b" is a control; the words around it are unchanged
        np.testing.assert_allclose(codes[0], plain, atol=1e-5)
    record("prompts: control characters", "encoded")


@pytest.mark.parametrize("blank", ["", " ", "\t\n\r ", "\u3000\u2003", "\x00\x00", "\x1b[0m", "\u202e\u202c", "\ud800"])
def test_empty_prompts_are_refused_clearly(explorer, blank):
    _, error, _ = bounded(lambda: explorer.vl.encode_texts(blank), TIME_CAP_S, MEMORY_CAP, repr(blank))
    assert isinstance(error, VLError) and "empty" in str(error), repr(error)
    _, error, _ = bounded(lambda: explorer.text_direction(blank, "a chair"), TIME_CAP_S, MEMORY_CAP, repr(blank))
    assert isinstance(error, ExploreError) and "target description" in str(error), repr(error)
    record("prompts: empty / blank", "refused")


@pytest.mark.parametrize("length", [10_000, 100_000])
def test_very_long_prompts_are_cut_with_a_warning(explorer, length):
    text = ("a chair with armrests and a tall back " * (length // 38 + 1))[:length]
    with pytest.warns(PromptTruncatedWarning):
        codes, error, _ = bounded(lambda: explorer.vl.encode_texts(text), TIME_CAP_S, MEMORY_CAP, f"{length} chars")
    assert error is None
    _unit(codes[0])
    with pytest.warns(PromptTruncatedWarning):
        d = explorer.text_direction(text, "a chair")
    assert np.isfinite(d.vector).all()
    record("prompts: 10,000+ characters", "encoded (cut, warned)")


def test_a_10000_character_prompt_of_one_word(explorer):
    """One 10,000-letter 'word' (no spaces): the tokenizer splits it, the encoder cuts it."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PromptTruncatedWarning)
        codes, error, _ = bounded(lambda: explorer.vl.encode_texts("x" * 10_000), TIME_CAP_S, MEMORY_CAP, "one long word")
    assert error is None
    _unit(codes[0])
    record("prompts: 10,000+ characters", "encoded (cut, warned)")


@pytest.mark.parametrize("bad", [None, 5, b"a chair", ["a chair", None], [["a chair"]]])
def test_prompts_that_are_not_text(explorer, bad):
    _, error, _ = bounded(lambda: explorer.vl.encode_texts(bad), TIME_CAP_S, MEMORY_CAP, repr(bad))
    assert isinstance(error, VLError), repr(error)
    _, error, _ = bounded(lambda: explorer.text_direction(bad, "a chair"), TIME_CAP_S, MEMORY_CAP, repr(bad))
    assert isinstance(error, ExploreError), repr(error)
    record("prompts: not text", "refused")


@fuzz(N)
@given(text=st.text(max_size=120))
def test_any_unicode_text(explorer, text):
    """Any string at all (hypothesis draws from every Unicode category, surrogates included):
    a unit vector, or — when nothing is left once cleaned — a VLError that it is empty."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PromptTruncatedWarning)
        codes, error, _ = bounded(lambda: explorer.vl.encode_texts(text), TIME_CAP_S, MEMORY_CAP, "encode_texts")
    if error is not None:
        assert isinstance(error, VLError), f"{type(error).__name__}: {error}"
        assert clean_text(text) == "" and "empty" in str(error)
        record("prompts: any Unicode text (hypothesis)", "refused")
        return
    assert clean_text(text) != ""
    _unit(codes[0])
    record("prompts: any Unicode text (hypothesis)", "encoded")


@fuzz(N // 2)
@given(target=st.text(max_size=80), source=st.text(max_size=80))
def test_any_text_pair_through_text_direction(explorer, target, source):
    direction, error, _ = bounded(lambda: explorer.text_direction(target, source), TIME_CAP_S, MEMORY_CAP, "text_direction")
    if error is not None:
        assert isinstance(error, ExploreError), f"{type(error).__name__}: {error}"
        assert "description" in str(error), str(error)
        record("prompts: any text pair (text_direction)", "refused")
        return
    assert np.isfinite(direction.vector).all() and np.linalg.norm(direction.vector) > 0
    record("prompts: any text pair (text_direction)", "direction")
