"""Training of the embedded vision-language model (sketch tower + text projection).

Losses, per step, on ``batch_pairs`` anchors and their one-toggle partners (hard negatives):

- ``clip``: symmetric InfoNCE between sketches and captions with a learned temperature;
  captions of shapes with the same category and attributes count as positives too;
- ``attr``: for every attribute of the sketch's category, a two-way choice between a
  "with A" and a "without A" prompt (phrasings drawn from the generators' synonym
  tables each step): this is what zero-shot part presence asks of the space;
- ``cat``: a four-way choice between "a chair", "a table", "an airplane", "a car";
- ``dir``: the sketch difference of a toggled pair points the way of the text
  difference "with A" − "without A" (cosine), the coupling the text-guided mode uses.

The text tower (MiniLM) is frozen, so its sentence embeddings are computed once and
cached. Batches, augmentation and dropout are pure functions of (seed, step): resuming
from a checkpoint continues bit for bit.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from core.checkpoint import Curve
from core.shapes import CATEGORIES, attributes
from core.training import Entry, fit
from core.vl.data import MAX_ATTRS, SketchSet, VLDataConfig, data_root, training_set
from core.vl.embedded import EmbeddedConfig, EmbeddedVL
from core.vl.prompts import category_prompt, training_prompt_pairs
from core.vl.text_tower import TextTower


@dataclass(frozen=True)
class VLTrainConfig:
    data: VLDataConfig = field(default_factory=VLDataConfig)
    model: EmbeddedConfig = field(default_factory=EmbeddedConfig)
    steps: int = 1600
    batch_pairs: int = 64  # 2 × this many sketches per step
    lr: float = 1e-3
    final_lr: float = 2e-5
    warmup: int = 200
    weight_decay: float = 1e-4
    hand_prob: float = 0.5  # chance a sketch is its hand-drawn variant
    # chance that, in a toggled pair, the member with the part is drawn over the other's clean
    # sketch (their ink's union: the new part's strokes added, the lines it hides kept), as a user
    # draws an addition over the rendered sketch; 0 (the shipped model) draws nothing over
    over_prob: float = 0.0
    shift_px: float = 4.0  # random translation (pixels of the tower input)
    scale_jitter: float = 0.06
    w_clip: float = 1.0
    w_attr: float = 1.0
    w_cat: float = 0.5
    w_dir: float = 0.5
    max_scale: float = 100.0
    log_every: int = 50
    checkpoint_every: int = 250
    seed: int = 0

    def to_json(self) -> dict:
        d = asdict(self)
        d["model"] = self.model.to_json()
        d["data"] = asdict(self.data)
        return d


@dataclass
class TextBank:
    """Frozen MiniLM features of every caption and prompt the trainer uses."""

    texts: list[str]
    features: np.ndarray  # (T, 384) float32
    caption_ids: list[np.ndarray]  # per category: (N, captions) int64, -1 where missing
    pos_ids: list[list[int]]  # per global attribute: ids of "with A" prompts
    neg_ids: list[list[int]]  # per global attribute: ids of "without A" prompts
    category_ids: list[int]


def attribute_offsets() -> list[int]:
    """Global index of each category's first attribute (categories in CATEGORIES order)."""
    out, k = [], 0
    for c in CATEGORIES:
        out.append(k)
        k += len(attributes(c))
    return out


def build_text_bank(sets: dict[str, SketchSet], cache: Path | None, text: TextTower | None = None) -> TextBank:
    texts: list[str] = []
    index: dict[str, int] = {}

    def tid(t: str) -> int:
        if t not in index:
            index[t] = len(texts)
            texts.append(t)
        return index[t]

    caption_ids = []
    for c in CATEGORIES:
        ss = sets.get(c)
        if ss is None:
            caption_ids.append(np.zeros((0, 1), np.int64))
            continue
        width = max(len(x) for x in ss.captions)
        ids = np.full((len(ss), width), -1, np.int64)
        for i, caps in enumerate(ss.captions):
            for j, t in enumerate(caps):
                ids[i, j] = tid(t)
        caption_ids.append(ids)
    pos_ids, neg_ids = [], []
    for c in CATEGORIES:
        for a in attributes(c):
            pos, neg = training_prompt_pairs(c, a)
            pos_ids.append([tid(t) for t in pos])
            neg_ids.append([tid(t) for t in neg])
    category_ids = [tid(category_prompt(c)) for c in CATEGORIES]
    digest = hashlib.sha256("\n".join(texts).encode()).hexdigest()[:16]
    feats = None
    if cache is not None and (cache / f"text-{digest}.npy").exists():
        feats = np.load(cache / f"text-{digest}.npy", allow_pickle=False)
    if feats is None or feats.shape[0] != len(texts):
        text = text or TextTower()
        feats = text.encode(texts)
        if cache is not None:
            cache.mkdir(parents=True, exist_ok=True)
            np.save(cache / f"text-{digest}.npy", feats, allow_pickle=False)
    return TextBank(texts, feats.astype(np.float32), caption_ids, pos_ids, neg_ids, category_ids)


@dataclass
class Pool:
    """All categories' training sketches concatenated, with global labels."""

    clean: np.ndarray
    hand: np.ndarray
    category: np.ndarray
    attrs: np.ndarray
    attr_mask: np.ndarray
    partner: np.ndarray
    toggled: np.ndarray
    caption_ids: np.ndarray
    anchors: np.ndarray  # indices of anchors (each has its partner at `partner`)

    @classmethod
    def from_sets(cls, sets: dict[str, SketchSet], bank: TextBank) -> Pool:
        parts, offset = [], 0
        width = max(ids.shape[1] for ids in bank.caption_ids)
        for c in CATEGORIES:
            if c not in sets:
                continue
            ss = sets[c]
            ids = bank.caption_ids[CATEGORIES.index(c)]
            ids = np.pad(ids, ((0, 0), (0, width - ids.shape[1])), constant_values=-1)
            n = len(ss)
            anchors = np.arange(n // 2) + offset  # training sets hold anchors first, partners second
            parts.append((ss, ids, np.where(ss.partner >= 0, ss.partner + offset, -1), anchors))
            offset += n
        return cls(
            clean=np.concatenate([p[0].clean for p in parts]),
            hand=np.concatenate([p[0].hand for p in parts]),
            category=np.concatenate([p[0].category for p in parts]),
            attrs=np.concatenate([p[0].attrs for p in parts]),
            attr_mask=np.concatenate([p[0].attr_mask for p in parts]),
            partner=np.concatenate([p[2] for p in parts]),
            toggled=np.concatenate([p[0].toggled for p in parts]),
            caption_ids=np.concatenate([p[1] for p in parts]),
            anchors=np.concatenate([p[3] for p in parts]),
        )


def jitter(ink: torch.Tensor, gen: torch.Generator, shift_px: float, scale: float) -> torch.Tensor:
    """Random small translation and scale of a batch of ink images (paper stays 0)."""
    n, _, s, _ = ink.shape
    sc = 1 + (torch.rand(n, generator=gen) * 2 - 1) * scale
    sh = (torch.rand(n, 2, generator=gen) * 2 - 1) * (2 * shift_px / s)
    theta = torch.zeros(n, 2, 3)
    theta[:, 0, 0] = 1 / sc
    theta[:, 1, 1] = 1 / sc
    theta[:, :, 2] = sh
    grid = F.affine_grid(theta, list(ink.shape), align_corners=False)
    return F.grid_sample(ink, grid, mode="bilinear", padding_mode="zeros", align_corners=False)


def batch_at(cfg: VLTrainConfig, pool: Pool, step: int):
    """The batch of ``step`` (a pure function of seed and step)."""
    rng = np.random.default_rng([cfg.seed, step, 5])
    a = rng.choice(pool.anchors, size=cfg.batch_pairs, replace=len(pool.anchors) < cfg.batch_pairs)
    idx = np.concatenate([a, pool.partner[a]])
    use_hand = rng.random(len(idx)) < cfg.hand_prob
    imgs = np.where(use_hand[:, None, None], pool.hand[idx], pool.clean[idx])
    caps = pool.caption_ids[idx]
    n_caps = (caps >= 0).sum(1)
    pick = (rng.random(len(idx)) * n_caps).astype(np.int64)
    caption = caps[np.arange(len(idx)), pick]
    if cfg.over_prob > 0:  # drawn last, so that without it the batches stay as they were
        imgs = drawn_over(pool, idx, imgs, rng.random(len(a)) < cfg.over_prob)
    ink = 1.0 - torch.from_numpy(imgs.astype(np.float32) / 255.0)[:, None]
    return idx, ink, torch.from_numpy(caption)


def drawn_over(pool: Pool, idx: np.ndarray, imgs: np.ndarray, chosen: np.ndarray) -> np.ndarray:
    """``imgs`` (anchors, then their partners, as :func:`batch_at` builds them) where, in each
    ``chosen`` pair, the sketch of the member with the toggled part is drawn over the other
    member's clean sketch (uint8 ink is dark: the union of their ink is the minimum)."""
    half = len(chosen)
    out = imgs.copy()
    for k in np.flatnonzero(chosen):
        partner = idx[half + k]
        slot = pool.toggled[partner]
        if slot < 0:
            continue
        partner_has = pool.attrs[partner, slot] > 0.5
        with_row, without = (half + k, idx[k]) if partner_has else (k, partner)
        out[with_row] = np.minimum(pool.clean[without], imgs[with_row])
    return out


def losses(cfg: VLTrainConfig, model: EmbeddedVL, pool: Pool, bank: TextBank, feats: torch.Tensor, step: int):
    idx, ink, caption = batch_at(cfg, pool, step)
    gen = torch.Generator().manual_seed(cfg.seed * 1_000_003 + step)
    torch.manual_seed(cfg.seed * 7_000_003 + step)  # dropout
    ink = jitter(ink, gen, cfg.shift_px, cfg.scale_jitter)
    e = model.image_codes(ink)
    t = model.text_codes(feats[caption])
    scale = model.log_scale.exp().clamp(max=cfg.max_scale)
    n = len(idx)
    cat = torch.from_numpy(pool.category[idx])
    attrs = torch.from_numpy(pool.attrs[idx])
    same = (cat[:, None] == cat[None, :]) & (attrs[:, None, :] == attrs[None, :, :]).all(-1)
    target = same.float() / same.float().sum(1, keepdim=True)
    logits = scale * e @ t.T
    clip = 0.5 * (F.cross_entropy(logits, target) + F.cross_entropy(logits.T, target.T / target.T.sum(1, keepdim=True)))

    # attribute prompts: one "with" and one "without" phrasing per attribute this step
    rng = np.random.default_rng([cfg.seed, step, 9])
    pos = [ids[int(rng.integers(len(ids)))] for ids in bank.pos_ids]
    neg = [ids[int(rng.integers(len(ids)))] for ids in bank.neg_ids]
    p_pos = model.text_codes(feats[torch.tensor(pos)])
    p_neg = model.text_codes(feats[torch.tensor(neg)])
    offsets = torch.tensor(attribute_offsets())
    mask = torch.from_numpy(pool.attr_mask[idx])
    slot = torch.arange(MAX_ATTRS)[None, :].expand(n, -1)
    gidx = (offsets[cat][:, None] + slot).clamp(max=len(pos) - 1)
    s_pos = (e[:, None, :] * p_pos[gidx]).sum(-1)
    s_neg = (e[:, None, :] * p_neg[gidx]).sum(-1)
    margin = scale * (s_pos - s_neg)
    attr = F.binary_cross_entropy_with_logits(margin[mask], attrs[mask])

    c_codes = model.text_codes(feats[torch.tensor(bank.category_ids)])
    cat_loss = F.cross_entropy(scale * e @ c_codes.T, cat)

    # direction: anchors are the first half of the batch, partners the second
    half = n // 2
    k = torch.from_numpy(pool.toggled[idx[:half]])
    g = offsets[cat[:half]] + k
    partner_has = attrs[half:][torch.arange(half), k]
    sign = partner_has * 2 - 1
    d_img = sign[:, None] * (e[half:] - e[:half])
    d_txt = p_pos[g] - p_neg[g]
    direction = (1 - F.cosine_similarity(d_img, d_txt, dim=-1)).mean()

    total = cfg.w_clip * clip + cfg.w_attr * attr + cfg.w_cat * cat_loss + cfg.w_dir * direction
    with torch.no_grad():
        attr_acc = ((margin[mask] > 0).float() == attrs[mask]).float().mean()
    parts = {
        k: float(v.detach())
        for k, v in {"clip": clip, "attr": attr, "cat": cat_loss, "dir": direction, "attr_acc": attr_acc, "scale": scale}.items()
    }
    return total, parts


def load_training_data(cfg: VLTrainConfig, workers: int = 2, categories: tuple[str, ...] | None = None):
    cats = categories or cfg.data.categories
    sets = {c: training_set(cfg.data, c, workers=workers) for c in cats}
    bank = build_text_bank(sets, data_root(cfg.data))
    return Pool.from_sets(sets, bank), bank


def train(
    cfg: VLTrainConfig,
    workdir: Path,
    data: tuple[Pool, TextBank] | None = None,
    progress: bool = True,
    on_log: Callable[[Entry], None] | None = None,
    until: int | None = None,
) -> tuple[EmbeddedVL, Curve, float]:
    """Train (or resume) in ``workdir``; returns the model, the curve and seconds spent."""
    pool, bank = data if data is not None else load_training_data(cfg)
    feats = torch.from_numpy(bank.features)

    def adamw(model: EmbeddedVL) -> torch.optim.Optimizer:
        decay = [p for p in model.parameters() if p.ndim > 1]
        rest = [p for p in model.parameters() if p.ndim <= 1]
        groups = [{"params": decay, "weight_decay": cfg.weight_decay}, {"params": rest, "weight_decay": 0.0}]
        return torch.optim.AdamW(groups, lr=cfg.lr)

    def step_loss(model: EmbeddedVL, step: int) -> tuple[torch.Tensor, dict[str, float]]:
        return losses(cfg, model, pool, bank, feats, step)

    def postfix(entry: Entry) -> dict[str, str]:
        return {"loss": f"{entry['loss']:.3f}", "attr": f"{entry['attr_acc']:.2f}"}

    return fit(
        cfg,
        lambda: EmbeddedVL(cfg.model),
        step_loss,
        workdir,
        optimizer=adamw,
        config=cfg.to_json(),
        postfix=postfix,
        desc="vision-language",
        progress=progress,
        on_log=on_log,
        until=until,
    )
