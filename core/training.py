"""The training loop the three trainers share: shape space, vision-language model, mapper.

A trainer brings its model, its optimiser and the loss of one step; :func:`fit` does the
rest, the same way for all three: it seeds torch before the model is built, sets the
learning rate of every step (linear warm-up, then cosine decay: :func:`core.checkpoint.cosine_lr`;
a run whose horizon was changed on the way, :func:`core.checkpoint.planned_lr`), steps the
optimiser, logs a point of the loss curve every ``log_every`` steps, writes a resumable
checkpoint every ``checkpoint_every`` steps (:mod:`core.checkpoint`) and shows a progress bar.
Each trainer's batches are pure functions of (seed, step), so a run stopped at any step
(``until``, as an interruption would) and resumed continues bit for bit.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Protocol, TypeVar

import numpy as np
import torch

from core.checkpoint import Curve, bind_config, load_checkpoint, planned_lr, save_checkpoint

Record = dict[str, float]  # one step's "loss" and the trainer's parts of it
Entry = dict[str, float]  # one point of the curve: "step", the summary, "lr" (optionally), "seconds"
M = TypeVar("M", bound=torch.nn.Module)


class Schedule(Protocol):
    """What the loop reads off a trainer's configuration (each trainer's frozen dataclass has these)."""

    @property
    def steps(self) -> int: ...
    @property
    def lr(self) -> float: ...
    @property
    def final_lr(self) -> float: ...
    @property
    def warmup(self) -> int: ...
    @property
    def log_every(self) -> int: ...
    @property
    def checkpoint_every(self) -> int: ...
    @property
    def seed(self) -> int: ...


def mean_of(records: list[Record]) -> dict[str, float]:
    """Each key's mean over the steps since the last point of the curve, to five decimals."""
    return {k: round(float(np.mean([r[k] for r in records])), 5) for k in records[0]}


def show_loss(entry: Entry) -> dict[str, str]:
    """The progress bar's postfix: the curve's last loss."""
    return {"loss": f"{entry['loss']:.4f}"}


def fit(
    schedule: Schedule,
    make_model: Callable[[], M],
    step_loss: Callable[[M, int], tuple[torch.Tensor, Mapping[str, float]]],
    workdir: Path,
    *,
    optimizer: Callable[[M], torch.optim.Optimizer] | None = None,
    config: dict[str, Any] | None = None,
    summary: Callable[[list[Record]], dict[str, float]] = mean_of,
    log_lr: bool = True,
    postfix: Callable[[Entry], dict[str, str]] = show_loss,
    desc: str = "training",
    progress: bool = True,
    on_log: Callable[[Entry], None] | None = None,
    until: int | None = None,
    budget_s: float | None = None,
) -> tuple[M, Curve, float]:
    """Train (or resume) in ``workdir``; returns the model in eval mode, the curve and the seconds spent.

    ``make_model`` builds the model once torch is seeded with ``schedule.seed``;
    ``optimizer`` makes its optimiser (Adam at ``schedule.lr`` by default); ``step_loss``
    gives the loss of a step and its parts (floats), which ``summary`` turns into a point of
    the curve. ``config``, when given, is bound to ``workdir`` (:func:`core.checkpoint.bind_config`):
    a checkpoint made under another is refused. ``until`` stops early at that step, with a
    checkpoint; a later call resumes the same schedule from there. ``budget_s`` does the same
    once this call has trained that many seconds (a long run spread over several sittings).
    """
    from tqdm import tqdm

    torch.manual_seed(schedule.seed)
    workdir.mkdir(parents=True, exist_ok=True)
    model = make_model()
    opt = optimizer(model) if optimizer is not None else torch.optim.Adam(model.parameters(), lr=schedule.lr)
    if config is not None:
        bind_config(workdir, config)
    step, curve, elapsed = load_checkpoint(workdir, model, opt)
    model.train()

    replans = tuple((int(a), int(b)) for a, b in getattr(schedule, "replans", ()))

    def lr_at(step: int) -> float:
        return planned_lr(step, schedule.steps, schedule.lr, schedule.final_lr, schedule.warmup, replans)

    bar = tqdm(total=schedule.steps, initial=step, desc=desc, unit="step", disable=not progress)
    start = time.perf_counter() - elapsed
    running: list[Record] = []
    stop = schedule.steps if until is None else min(until, schedule.steps)
    call_start = time.perf_counter()
    while step < stop:
        if budget_s is not None and time.perf_counter() - call_start >= budget_s:
            save_checkpoint(workdir, model, opt, step, curve, time.perf_counter() - start)
            break
        for group in opt.param_groups:
            group["lr"] = lr_at(step)
        loss, parts = step_loss(model, step)
        opt.zero_grad(set_to_none=True)
        torch.autograd.backward(loss)  # loss.backward(), which torch leaves unannotated
        opt.step()
        running.append({"loss": float(loss.detach()), **parts})
        step += 1
        bar.update(1)
        if step % schedule.log_every == 0 or step == schedule.steps:
            entry: Entry = {"step": step, **summary(running)}
            if log_lr:
                entry["lr"] = lr_at(step - 1)
            entry["seconds"] = round(time.perf_counter() - start, 1)
            curve.append(entry)
            running = []
            bar.set_postfix(**postfix(entry))
            if on_log:
                on_log(entry)
        if step % schedule.checkpoint_every == 0 or step == stop:
            save_checkpoint(workdir, model, opt, step, curve, time.perf_counter() - start)
    bar.close()
    return model.eval(), curve, time.perf_counter() - start
