"""Training checkpoints: safetensors for tensors, JSON for the rest; no pickles.

Shared by every trainer through their one loop, :func:`core.training.fit`. Batches are
pure functions of (seed, step), so a model, its optimiser state and the step are all a
resumed run needs to continue bit for bit.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import load_file, save_file

from core.errors import ClipXploreError

Curve = list[dict[str, float]]  # a loss curve: one point (step, loss, parts, seconds) every log_every steps


class CheckpointMismatch(ClipXploreError):
    """A checkpoint folder holds a run with another configuration."""


def cosine_lr(step: int, steps: int, lr: float, final_lr: float, warmup: int) -> float:
    """Linear warm-up then cosine decay from ``lr`` to ``final_lr`` at ``steps``."""
    if step < warmup:
        return lr * (step + 1) / warmup
    t = (step - warmup) / max(steps - warmup, 1)
    return final_lr + 0.5 * (lr - final_lr) * (1 + math.cos(math.pi * min(t, 1.0)))


def planned_lr(
    step: int, steps: int, lr: float, final_lr: float, warmup: int, replans: tuple[tuple[int, int], ...] = ()
) -> float:
    """:func:`cosine_lr`, for a run whose horizon was changed on the way: each of ``replans`` is
    ``(at_step, steps_before)``, the step at which the horizon, ``steps_before`` until then, became
    the next one's (the last: ``steps``). From each such step the learning rate anneals on a cosine
    from where it was to ``final_lr`` at the new horizon: continuous, and a fresh run with the same
    replans follows it exactly."""
    if not replans:
        return cosine_lr(step, steps, lr, final_lr, warmup)
    *earlier, (at, before) = replans
    if step < at:
        return planned_lr(step, before, lr, final_lr, warmup, tuple(earlier))
    start = planned_lr(at, before, lr, final_lr, warmup, tuple(earlier))
    t = (step - at) / max(steps - at, 1)
    return final_lr + 0.5 * (start - final_lr) * (1 + math.cos(math.pi * min(t, 1.0)))


def bind_config(path: Path, config: dict[str, Any]) -> None:
    """Record the run's configuration in ``path``; refuse to resume a checkpoint made with another.

    A checkpoint continued under a changed schedule (other steps, other data) would give a
    model no fresh run reproduces, so that is an error, not a silent restart.
    """
    path.mkdir(parents=True, exist_ok=True)
    file = path / "config.json"
    if (path / "checkpoint.json").exists() and file.exists():
        old = json.loads(file.read_text())
        if old != json.loads(json.dumps(config)):
            raise CheckpointMismatch(
                f"the checkpoint in {path} was made with another configuration: delete that folder "
                "to start afresh, or pass another --workdir"
            )
    file.write_text(json.dumps(config, indent=2, sort_keys=True))


def save_checkpoint(
    path: Path, model: torch.nn.Module, opt: torch.optim.Optimizer, step: int, curve: Curve, elapsed: float
) -> None:
    """Atomically write model and optimiser state, the step, the curve and the seconds spent."""
    path.mkdir(parents=True, exist_ok=True)
    tensors = {f"model.{k}": v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
    state = opt.state_dict()
    for pid, st in state["state"].items():
        for k, v in st.items():
            if torch.is_tensor(v):
                tensors[f"opt.{pid}.{k}"] = (
                    v.detach().cpu().contiguous().reshape(v.shape) if v.dim() else v.detach().cpu().reshape(1)
                )
    tmp = path / "checkpoint.tmp.safetensors"
    save_file(tensors, str(tmp))
    tmp.replace(path / "checkpoint.safetensors")
    tmp_json = path / "checkpoint.tmp.json"
    tmp_json.write_text(json.dumps({"step": step, "curve": curve, "elapsed": elapsed}))
    tmp_json.replace(path / "checkpoint.json")


def load_checkpoint(path: Path, model: torch.nn.Module, opt: torch.optim.Optimizer) -> tuple[int, Curve, float]:
    """Restore a checkpoint into ``model`` and ``opt``: (step, curve, seconds); (0, [], 0) if none."""
    if not (path / "checkpoint.safetensors").exists() or not (path / "checkpoint.json").exists():
        return 0, [], 0.0
    meta = json.loads((path / "checkpoint.json").read_text())
    tensors = load_file(str(path / "checkpoint.safetensors"))
    model.load_state_dict({k[6:]: v for k, v in tensors.items() if k.startswith("model.")})
    state = opt.state_dict()
    params = [p for group in opt.param_groups for p in group["params"]]
    for name, v in tensors.items():
        if name.startswith("opt."):
            _, pid, key = name.split(".", 2)
            st = state["state"].setdefault(int(pid), {})
            # scalars were stored with shape (1,): give them back their own shape
            st[key] = (
                v.reshape(())
                if key == "step"
                else v.reshape(params[int(pid)].shape)
                if v.numel() == params[int(pid)].numel()
                else v
            )
    opt.load_state_dict(state)
    return int(meta["step"]), list(meta["curve"]), float(meta["elapsed"])
