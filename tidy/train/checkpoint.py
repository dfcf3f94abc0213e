"""Checkpoints and shipped weights: the two file formats a training run writes, and their readers.

Checkpoint format ``tidy-checkpoint-v1`` (a dict saved with ``torch.save``): ``format``,
``preset``, ``model_kwargs``, ``model`` (state_dict), ``optimizer``, ``step``, ``elapsed_s``,
``config`` (plain dict), ``git``, ``data`` (description: folders, counts, split rule), ``val``
(latest metrics), ``val_history``, ``rng`` (torch CPU RNG state), ``world_size``, ``created``.
Weights format ``tidy-weights-v1``: ``format``, ``preset``, ``model_kwargs``, ``state_dict`` (fp16
or fp32), ``metadata`` (step, config name, git, data description, validation metrics, recipe).
:func:`load_model` reads either. Every file is written atomically (:func:`atomic_save`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from tidy.errors import TidyError
from tidy.fileio import atomic_write

CHECKPOINT_FORMAT = "tidy-checkpoint-v1"
WEIGHTS_FORMAT = "tidy-weights-v1"


def atomic_save(obj: Any, path: str | Path) -> None:
    """``torch.save`` to a temporary file in the same folder, then rename over ``path``."""
    atomic_write(path, lambda tmp: torch.save(obj, tmp))



def load_checkpoint(path: str | Path) -> dict:
    """A full training checkpoint (``tidy-checkpoint-v1``) as a dict; TidyError when it is not one."""
    p = Path(path)
    if not p.is_file():
        raise TidyError(f"{p}: checkpoint not found")
    try:
        ck = torch.load(p, map_location="cpu", weights_only=False)
    except Exception as exc:  # noqa: BLE001 - any unpickling failure is a bad file
        raise TidyError(f"{p}: cannot read checkpoint ({type(exc).__name__}: {exc})") from None
    if not isinstance(ck, dict) or ck.get("format") != CHECKPOINT_FORMAT:
        raise TidyError(f"{p}: not a {CHECKPOINT_FORMAT} training checkpoint")
    return ck


def export_weights(ckpt: dict | str | Path, path: str | Path, dtype: str = "float16") -> Path:
    """Write the weights-only file (``tidy-weights-v1``) for shipping from a checkpoint."""
    if not isinstance(ckpt, dict):
        ckpt = load_checkpoint(ckpt)
    dt = {"float16": torch.float16, "float32": torch.float32}[dtype]
    sd = {k: (v.to(dt) if v.is_floating_point() else v) for k, v in ckpt["model"].items()}
    cfg = ckpt.get("config", {})
    meta = {
        "name": cfg.get("name"), "step": ckpt["step"], "git": ckpt.get("git"), "created": ckpt.get("created"),
        "elapsed_s": ckpt.get("elapsed_s"), "world_size": ckpt.get("world_size"), "data": ckpt.get("data"),
        "val": ckpt.get("val"), "loss": cfg.get("loss"), "optim": cfg.get("optim"),
        "batch_size": cfg.get("data", {}).get("batch_size"), "crop": cfg.get("data", {}).get("crop"),
        "dtype": dtype,
    }  # fmt: skip
    out = {"format": WEIGHTS_FORMAT, "preset": ckpt["preset"], "model_kwargs": ckpt["model_kwargs"],
           "state_dict": sd, "metadata": meta}
    atomic_save(out, path)
    return Path(path)


def load_model(path: str | Path, device: str | torch.device = "cpu") -> tuple[torch.nn.Module, dict]:
    """``(model in eval mode, metadata)`` from a weights file or a full checkpoint.

    A thin wrapper of :func:`tidy.weights.load_weights` (the one reader of both formats); the
    metadata adds ``preset``, ``model_kwargs`` and the file's ``format``.
    """
    from tidy.weights import build_from_weights, load_weights

    w = load_weights(path)
    meta = dict(w.meta, preset=w.preset, model_kwargs=w.model_kwargs)
    return build_from_weights(w).to(device).eval(), meta
