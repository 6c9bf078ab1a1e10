"""The OpenAI CLIP backend (E_I and E_T from transformers' CLIPModel), all offline.

A tiny random CLIP with a real BPE tokenizer (see ``clip_fixtures``) is saved the way a
downloaded model folder looks and loaded through ``core.vl.load("openai-clip:FOLDER")``,
the path users take.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import torch
from clip_fixtures import PROJECTION_DIM, make_tiny_clip, sketch

import core.vl
from core.errors import VLError
from core.vl import PromptTruncatedWarning
from core.vl.openai_clip import OpenAIClipBackend

REPO = Path(__file__).resolve().parents[2]
MODEL_ID = "openai/clip-vit-base-patch32"


@pytest.fixture(scope="module", autouse=True)
def _one_thread():
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


@pytest.fixture(scope="module")
def clip_dir(tmp_path_factory) -> Path:
    """A saved tiny CLIP folder (seed 0); tests that change files copy it first."""
    return make_tiny_clip(tmp_path_factory.mktemp("clip") / "tiny-clip", seed=0)


@pytest.fixture(scope="module")
def backend(clip_dir) -> OpenAIClipBackend:
    return core.vl.load("openai-clip:" + str(clip_dir), cache=False)


@pytest.fixture
def copy_dir(clip_dir, tmp_path) -> Path:
    return Path(shutil.copytree(clip_dir, tmp_path / "copy"))


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _unit(x: np.ndarray) -> bool:
    return bool(np.allclose(np.linalg.norm(x, axis=1), 1.0, atol=1e-5))


# -- loading -------------------------------------------------------------------------------


def test_load_through_core_vl(backend, clip_dir):
    assert isinstance(backend, OpenAIClipBackend)
    assert backend.name == "openai-clip"
    assert backend.dim == PROJECTION_DIM
    assert backend.spec == "openai-clip:" + str(clip_dir)
    assert backend.model_id == "tiny-clip"
    assert backend.max_tokens == 77
    assert backend.content_hash == _sha256(clip_dir / "model.safetensors")
    d = backend.describe()
    assert d["dim"] == PROJECTION_DIM and d["content_hash"] == backend.content_hash and d["model_id"] == "tiny-clip"
    assert not backend.model.training
    assert "openai-clip" in repr(backend)


def test_import_is_light():
    code = (
        "import sys, core.vl, core.vl.openai_clip;"
        "bad = [m for m in ('torch', 'transformers', 'PySide6') if m in sys.modules];"
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], cwd=REPO, check=True, timeout=60)


# -- E_I -----------------------------------------------------------------------------------


def test_encode_images(backend):
    sketches = [sketch(0), sketch(1), sketch(2)]
    codes = backend.encode_images(sketches)
    assert codes.shape == (3, PROJECTION_DIM) and codes.dtype == np.float32
    assert _unit(codes)
    np.testing.assert_array_equal(codes, backend.encode_images(sketches))  # deterministic
    single = backend.encode_images(sketches[1])
    np.testing.assert_allclose(single[0], codes[1], atol=1e-5)  # batching changes nothing
    assert not np.allclose(codes[0], codes[1], atol=1e-4)


def test_encode_images_sizes_and_dtypes(backend):
    small = sketch(0, size=128)
    stack = np.stack([small, sketch(2, size=128)])
    codes = backend.encode_images(stack)
    assert codes.shape == (2, PROJECTION_DIM) and _unit(codes)
    as_float = backend.encode_images(small.astype(np.float32) / 255.0)
    np.testing.assert_allclose(as_float[0], codes[0], atol=1e-5)
    big = backend.encode_images(sketch(0, size=256))
    assert float(big[0] @ codes[0]) > 0.9  # the same drawing at another size lands close by


def test_bad_sketches_raise(backend):
    with pytest.raises(VLError, match="empty"):
        backend.encode_images(np.full((256, 256), 255, np.uint8))
    with pytest.raises(VLError, match="square"):
        backend.encode_images(np.zeros((64, 32), np.uint8))
    with pytest.raises(VLError, match="colour"):
        backend.encode_images([np.zeros((64, 64, 3), np.uint8)])  # a bare (64, 64, 3) array reads as 64 images


# -- E_T -----------------------------------------------------------------------------------


def test_encode_texts(backend):
    texts = ["a chair with armrests", "a round table with four legs", "a tall lamp"]
    codes = backend.encode_texts(texts)
    assert codes.shape == (3, PROJECTION_DIM) and codes.dtype == np.float32
    assert _unit(codes)
    np.testing.assert_array_equal(codes, backend.encode_texts(texts))
    assert not np.allclose(codes[0], codes[1], atol=1e-4)
    one = backend.encode_texts("a tall lamp")  # shortest text, no padding: same code as padded in a batch
    assert one.shape == (1, PROJECTION_DIM)
    np.testing.assert_allclose(one[0], codes[2], atol=1e-5)
    # words CLIP's vocabulary spells out byte by byte still encode
    assert backend.encode_texts("zyzzyva").shape == (1, PROJECTION_DIM)


def test_long_prompt_is_truncated_with_warning(backend):
    long_text = ("a chair with armrests " * 500)[:10_000]
    with pytest.warns(PromptTruncatedWarning) as record:
        codes = backend.encode_texts(long_text)
    assert codes.shape == (1, PROJECTION_DIM) and _unit(codes)
    messages = [str(w.message) for w in record if issubclass(w.category, PromptTruncatedWarning)]
    token_msgs = [m for m in messages if "token" in m]
    assert len(token_msgs) == 1 and "77" in token_msgs[0], messages
    # what is encoded is the first 75 words' tokens (77 with start and end of text)
    first = ("a chair with armrests " * 18 + "a chair with").strip()
    np.testing.assert_allclose(codes[0], backend.encode_texts(first)[0], atol=1e-5)


def test_prompt_at_the_limit_is_not_cut(backend):
    words = ("a chair with armrests " * 19).split()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        backend.encode_texts(" ".join(words[:75]))  # 75 + 2 = 77 tokens: fits
    with pytest.warns(PromptTruncatedWarning, match="1 token cut"):
        backend.encode_texts(" ".join(words[:76]))
    with pytest.warns(PromptTruncatedWarning, match="2 prompts"):
        backend.encode_texts([" ".join(words[:76]), "a chair", " ".join(words)])


def test_bad_texts_raise(backend):
    for bad in ("", "   ", ["a chair", ""], [3]):
        with pytest.raises(VLError):
            backend.encode_texts(bad)


# -- what the backend refuses --------------------------------------------------------------


def test_missing_vocab_files_refused(copy_dir):
    for name in ("vocab.json", "merges.txt", "tokenizer.json"):
        (copy_dir / name).unlink()
    with pytest.raises(VLError, match=r"tokenizer.*vocab"):
        core.vl.load("openai-clip:" + str(copy_dir), cache=False)


def test_empty_tokenizer_refused(copy_dir):
    """transformers 5 builds a 3-token vocabulary from an empty tokenizer.json without complaint."""
    from transformers import CLIPTokenizer

    for name in ("vocab.json", "merges.txt", "tokenizer.json"):
        (copy_dir / name).unlink()
    CLIPTokenizer().save_pretrained(str(copy_dir / "empty"))
    shutil.copy(copy_dir / "empty" / "tokenizer.json", copy_dir / "tokenizer.json")
    with pytest.raises(VLError, match="vocab"):
        core.vl.load("openai-clip:" + str(copy_dir), cache=False)


def test_pickle_only_weights_refused(copy_dir):
    (copy_dir / "model.safetensors").unlink()
    (copy_dir / "pytorch_model.bin").write_bytes(b"\x80\x04not really a pickle, and never read")
    with pytest.raises(VLError, match=r"pickle.*safetensors"):
        core.vl.load("openai-clip:" + str(copy_dir), cache=False)


@pytest.mark.parametrize(
    "damage, match",
    [
        ("no-config", "config.json"),
        ("not-clip", "not CLIP"),
        ("no-weights", "model.safetensors"),
        ("no-preprocessor", "preprocessor_config.json"),
        ("broken-weights", "cannot be loaded"),
        ("wrong-eos", "tokenizer"),
    ],
)
def test_broken_folders_refused(copy_dir, damage, match):
    config = copy_dir / "config.json"
    if damage == "no-config":
        config.unlink()
    elif damage == "not-clip":
        config.write_text(json.dumps({"model_type": "bert", "hidden_size": 32}))
    elif damage == "no-weights":
        (copy_dir / "model.safetensors").unlink()
    elif damage == "no-preprocessor":
        (copy_dir / "preprocessor_config.json").unlink()
    elif damage == "broken-weights":
        (copy_dir / "model.safetensors").write_bytes(b"\x00" * 64)
    elif damage == "wrong-eos":
        cfg = json.loads(config.read_text())
        cfg["text_config"]["eos_token_id"] = 5
        config.write_text(json.dumps(cfg))
    with pytest.raises(VLError, match=match):
        core.vl.load("openai-clip:" + str(copy_dir), cache=False)


def test_legacy_eos_config_loads(copy_dir, backend):
    """Configs older than transformers PR #24773 (OpenAI's own) say eos_token_id 2: pool at the highest id."""
    config = copy_dir / "config.json"
    cfg = json.loads(config.read_text())
    cfg["text_config"]["eos_token_id"] = 2
    config.write_text(json.dumps(cfg))
    legacy = core.vl.load("openai-clip:" + str(copy_dir), cache=False)
    texts = ["a chair with armrests", "a tall lamp"]
    np.testing.assert_allclose(legacy.encode_texts(texts), backend.encode_texts(texts), atol=1e-6)


def test_missing_folder_refused(tmp_path):
    with pytest.raises(VLError, match="does not exist"):
        core.vl.load("openai-clip:" + str(tmp_path / "nowhere"), cache=False)
    with pytest.raises(VLError, match="needs a path"):
        core.vl.load("openai-clip:", cache=False)


def _point_hf_cache_at(monkeypatch, home: Path) -> None:
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setenv("HF_HOME", str(home))
    monkeypatch.delenv("HF_HUB_CACHE", raising=False)
    monkeypatch.delenv("HUGGINGFACE_HUB_CACHE", raising=False)


def test_uncached_model_id_refused(monkeypatch, tmp_path):
    _point_hf_cache_at(monkeypatch, tmp_path / "hf")
    with pytest.raises(VLError, match="not on this machine") as e:
        core.vl.load("openai-clip:" + MODEL_ID, cache=False)
    assert f"huggingface-cli download {MODEL_ID}" in str(e.value)


def test_cached_model_id_loads(monkeypatch, tmp_path, clip_dir, backend):
    """A model id resolves to its snapshot in the Hugging Face cache layout."""
    _point_hf_cache_at(monkeypatch, tmp_path / "hf")
    repo = tmp_path / "hf" / "hub" / ("models--" + MODEL_ID.replace("/", "--"))
    commit = "0123456789abcdef0123456789abcdef01234567"
    shutil.copytree(clip_dir, repo / "snapshots" / commit)
    (repo / "refs").mkdir()
    (repo / "refs" / "main").write_text(commit)
    cached = core.vl.load("openai-clip:" + MODEL_ID, cache=False)
    assert cached.model_id == MODEL_ID and cached.content_hash == backend.content_hash
    np.testing.assert_allclose(cached.encode_texts("a chair"), backend.encode_texts("a chair"), atol=1e-6)
    by_path = core.vl.load("openai-clip:" + str(repo / "snapshots" / commit), cache=False)
    assert by_path.model_id == MODEL_ID


# -- the space's identity ------------------------------------------------------------------


def test_content_hash_follows_weights(tmp_path, backend, clip_dir):
    same = core.vl.load("openai-clip:" + str(make_tiny_clip(tmp_path / "same", seed=0)), cache=False)
    other = core.vl.load("openai-clip:" + str(make_tiny_clip(tmp_path / "other", seed=1)), cache=False)
    assert same.content_hash == backend.content_hash
    assert other.content_hash != backend.content_hash
    assert not np.allclose(other.encode_texts("a chair"), backend.encode_texts("a chair"), atol=1e-4)


def test_sharded_weights(tmp_path, backend):
    folder = make_tiny_clip(tmp_path / "sharded", seed=0, max_shard_size="40KB")
    shards = sorted(folder.glob("model-*.safetensors"))
    assert len(shards) > 1 and (folder / "model.safetensors.index.json").is_file()
    sharded = core.vl.load("openai-clip:" + str(folder), cache=False)
    expected = hashlib.sha256("".join(sorted(_sha256(s) for s in shards)).encode("ascii")).hexdigest()
    assert sharded.content_hash == expected
    np.testing.assert_allclose(sharded.encode_images(sketch(1)), backend.encode_images(sketch(1)), atol=1e-6)
    (shards[-1]).unlink()
    with pytest.raises(VLError, match="shard"):
        core.vl.load("openai-clip:" + str(folder), cache=False)


def test_sets_hf_offline(backend):
    assert os.environ.get("HF_HUB_OFFLINE")
