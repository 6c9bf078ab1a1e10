"""The embedded vision-language backend: shipped weights, bad input, training, prompts."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import torch

import core.vl
from core.errors import VLError
from core.shapes import CATEGORIES, attributes, captions, generate
from core.sketch import render_sketch
from core.vl import PromptTruncatedWarning
from core.vl.embedded import EMBEDDED_DIR
from core.vl.prompts import attribute_prompt_pair, category_prompt, training_prompt_pairs


@pytest.fixture(scope="module")
def vl():
    return core.vl.load("embedded")


def _sketch(category: str, seed: int) -> np.ndarray:
    return render_sketch(generate(category, seed))


def test_loads_offline_and_encodes_unit_vectors(vl, monkeypatch):
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    fresh = core.vl.load("embedded", cache=False)
    img = fresh.encode_images(_sketch("chair", 1))
    txt = fresh.encode_texts(["a chair", "a car with a roof rack"])
    assert img.shape == (1, fresh.dim) and txt.shape == (2, fresh.dim)
    assert img.dtype == np.float32 and txt.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(np.r_[img, txt], axis=1), 1.0, atol=1e-5)
    assert fresh.content_hash == vl.content_hash and len(vl.content_hash) == 64
    np.testing.assert_array_equal(img, vl.encode_images(_sketch("chair", 1)))


def test_batch_equals_one_by_one(vl):
    imgs = np.stack([_sketch(c, 3) for c in CATEGORIES])
    batch = vl.encode_images(imgs)
    one = np.concatenate([vl.encode_images(i) for i in imgs])
    np.testing.assert_allclose(batch, one, atol=1e-5)


def test_zero_shot_category_on_held_out_seeds(vl):
    prompts = vl.encode_texts([category_prompt(c) for c in CATEGORIES])
    seeds = range(900_000, 900_008)  # far from every dataset seed
    imgs = np.stack([_sketch(c, s) for c in CATEGORIES for s in seeds])
    truth = np.repeat(np.arange(len(CATEGORIES)), len(seeds))
    pred = np.argmax(vl.encode_images(imgs) @ prompts.T, 1)
    assert (pred == truth).mean() >= 0.95


def test_text_direction_agrees_with_sketch_edit(vl):
    from core.shapes import toggle

    shape = generate("chair", 900_123)
    shape = toggle(shape, "armrests") if shape.attributes["armrests"] else shape
    with_arms = toggle(shape, "armrests")
    d_img = np.diff(vl.encode_images(np.stack([render_sketch(shape), render_sketch(with_arms)])), axis=0)[0]
    pos, neg = attribute_prompt_pair("chair", "armrests")
    d_txt = np.subtract(*vl.encode_texts([pos, neg]))
    cos = d_img @ d_txt / np.linalg.norm(d_img) / np.linalg.norm(d_txt)
    assert cos > 0.2


def test_shipped_metrics_meet_the_bars():
    manifest = json.loads((EMBEDDED_DIR / "manifest.json").read_text())
    m = manifest["metrics"]
    assert m["category_accuracy"]["all"] >= 0.98
    assert m["part_presence_clean"] >= 0.85
    assert m["part_presence_hand_drawn"] >= 0.80
    assert m["part_presence_paraphrased"] >= 0.75
    assert m["coupling_mean"] >= 0.3
    assert sum(m["test_shapes"].values()) >= 1000


@pytest.mark.parametrize(
    "bad, message",
    [
        (np.full((256, 256), 255, np.uint8), "empty"),
        (np.zeros((0, 256, 256), np.uint8), "no sketch"),
        (np.zeros((64, 48), np.uint8), "square"),
        (np.zeros((16, 16), np.uint8), "at least 32"),
        (np.zeros((128, 128, 3), np.uint8), "colour"),
        (np.full((128, 128), np.nan, np.float32), "NaN"),
        (np.full((128, 128), 3.0, np.float32), "[0, 1]"),
        (np.zeros((2, 2, 64, 64), np.uint8), "shape"),
        (np.zeros((64, 64), np.int64), "dtype"),
    ],
)
def test_bad_sketches_are_refused_clearly(vl, bad, message):
    with pytest.raises(VLError, match=message.replace("[", r"\[").replace("]", r"\]")):
        vl.encode_images(bad)


def test_float_sketches_equal_uint8(vl):
    img = _sketch("table", 5)
    np.testing.assert_allclose(vl.encode_images(img), vl.encode_images(img.astype(np.float32) / 255), atol=1e-5)


@pytest.mark.parametrize("bad", ["", "   ", ["a chair", ""], [None]])
def test_bad_texts_are_refused_clearly(vl, bad):
    with pytest.raises(VLError):
        vl.encode_texts(bad)


def test_very_long_prompt_is_cut_with_a_warning(vl):
    prompt = "a chair with armrests " * 500  # 11,000 characters
    with pytest.warns(PromptTruncatedWarning):
        code = vl.encode_texts(prompt)
    assert code.shape == (1, vl.dim) and np.isfinite(code).all()


def test_tampered_weights_are_refused(tmp_path):
    folder = tmp_path / "embedded"
    shutil.copytree(EMBEDDED_DIR, folder)
    weights = next(folder.glob("*.safetensors"))
    data = bytearray(weights.read_bytes())
    data[len(data) // 2] ^= 0xFF
    weights.write_bytes(bytes(data))
    with pytest.raises(VLError, match=r"SHA-256|sha256|changed|damaged"):
        core.vl.load(f"embedded:{folder}", cache=False)


def test_missing_bundle_and_unknown_spec(tmp_path):
    with pytest.raises(VLError, match="manifest"):
        core.vl.load(f"embedded:{tmp_path}", cache=False)
    with pytest.raises(VLError, match="unknown vision-language"):
        core.vl.load("dall-e", cache=False)
    with pytest.raises(VLError):
        core.vl.load("", cache=False)


def test_text_encoder_weights_are_pinned(monkeypatch):
    from core.vl import text_tower

    monkeypatch.setattr(text_tower, "PINNED_SHA256", "0" * 64)
    with pytest.raises(VLError, match="pinned"):
        text_tower.TextTower()


def test_paraphrases_are_never_produced_by_training_text():
    from core.vl.evaluate import PARAPHRASES, load_paraphrases

    data = load_paraphrases()
    assert set(json.loads(PARAPHRASES.read_text())) == {"_about", *CATEGORIES}
    paraphrases = {p.lower() for c in CATEGORIES for pairs in data[c].values() for pair in pairs for p in pair}
    assert len(paraphrases) >= 4 * 2 * sum(1 for _ in CATEGORIES)
    produced = set()
    for c in CATEGORIES:
        for a in attributes(c):
            pos, neg = training_prompt_pairs(c, a)
            produced |= {t.lower() for t in pos + neg}
        for seed in range(400):
            produced |= {t.lower() for t in captions(generate(c, seed), 12)}
    assert not paraphrases & produced
    for c in CATEGORIES:
        assert set(data[c]) == set(attributes(c)), f"paraphrases must cover every {c} attribute"


@pytest.mark.slow
def test_tiny_configuration_trains_and_resumes_bit_for_bit(tmp_path, monkeypatch):
    from core.vl.data import VLDataConfig
    from core.vl.embedded import EmbeddedConfig
    from core.vl.sketch_tower import SketchTowerConfig
    from core.vl.train import VLTrainConfig, load_training_data, train

    monkeypatch.setenv("CLIPXPLORE_CACHE", str(tmp_path / "cache"))
    torch.set_num_threads(1)
    cfg = VLTrainConfig(
        data=VLDataConfig(dataset_n=40, train_per_category=8, test_per_category=2, pairs_per_attribute=1),
        model=EmbeddedConfig(
            sketch=SketchTowerConfig(widths=(8, 16, 16, 32, 32), extra_convs=(0, 0, 0, 0, 0), hidden=64, dim=32), text_hidden=64
        ),
        steps=40,
        batch_pairs=8,
        warmup=4,
        lr=3e-3,
        log_every=10,
        checkpoint_every=10,
    )
    data = load_training_data(cfg, workers=1)
    resumed, curve, _ = train(cfg, tmp_path / "a", data, progress=False, until=20)
    resumed, curve, _ = train(cfg, tmp_path / "a", data, progress=False)
    straight, curve_b, _ = train(cfg, tmp_path / "b", data, progress=False)
    assert curve[-1]["loss"] < curve[0]["loss"]
    assert [e["loss"] for e in curve] == [e["loss"] for e in curve_b]
    for a, b in zip(resumed.state_dict().values(), straight.state_dict().values(), strict=True):
        assert torch.equal(a, b)


def test_the_mappers_extension_set_takes_the_training_anchors_after_the_training_sets(tmp_path, monkeypatch):
    from core.shapes.dataset import build_dataset
    from core.vl.data import VLDataConfig, concatenate, extension_set, training_set

    monkeypatch.setenv("CLIPXPLORE_CACHE", str(tmp_path / "cache"))
    cfg = VLDataConfig(dataset_n=40, train_per_category=8, test_per_category=2, pairs_per_attribute=1)
    base, extra = training_set(cfg, "table", workers=1), extension_set(cfg, "table", 5, workers=1)
    train = build_dataset("table", 40, seed=0).shapes("train")
    assert [s.seed for s in extra.shapes[:5]] == [s.seed for s in train[8:13]]  # after the training set's anchors
    assert not {s.seed for s in extra.shapes[:5]} & {s.seed for s in base.shapes[:8]}
    names = attributes("table")
    for i in range(5):  # each anchor's partner differs from it by the one toggled attribute
        j, k = extra.partner[i], extra.toggled[i]
        assert extra.partner[j] == i and extra.toggled[j] == k
        assert extra.shapes[j].attributes[names[k]] != extra.shapes[i].attributes[names[k]]
    both = concatenate(base, extra)
    assert len(both) == len(base) + len(extra) and both.partner[len(base)] == len(base) + extra.partner[0]
    assert both.partner[both.partner[: len(base)]].tolist() == list(range(len(base)))
    np.testing.assert_array_equal(both.clean[len(base) :], extra.clean)
    with pytest.raises(ValueError, match="no 40 beyond"):
        extension_set(cfg, "table", 40, workers=1)
