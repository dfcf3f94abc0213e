"""Shipped TIDY weights and the weights-file loader.

Folder layout (``tidy/weights/``)::

    __init__.py   this registry and loader
    lite.pt       the shipped ``lite`` weights (format below; committed by the training stream)
    lite2.pt      the shipped ``lite2`` weights, :data:`DEFAULT_MODEL`
    README.md     the model card: data, noise presets, steps, the exact command, held-out metrics

:data:`PRETRAINED` maps a name to its file and SHA-256. The digest is checked before the file is
unpickled, so a truncated or altered download gives a one-line :class:`~tidy.errors.TidyError`
naming the file and both digests instead of a torch traceback.

Weights format ``tidy-weights-v1`` (a ``torch.save`` dict holding only tensors and plain data, so
``torch.load(..., weights_only=True)`` reads it; the same format :func:`tidy.train.export_weights`
writes)::

    {"format": "tidy-weights-v1",
     "preset": "lite",                       # a key of tidy.model.PRESETS
     "model_kwargs": {...},                  # the full TIDY(**kwargs), i.e. model.config
     "state_dict": {name: tensor},           # float16 or float32 (loaded as float32)
     "metadata": {...}}                      # plain data: step, git revision, data, metrics, ...

:func:`load_weights` also reads training checkpoints (``tidy-checkpoint-v1`` of :mod:`tidy.train.checkpoint`:
weights under ``"model"``) and, more loosely, any dict with the weights under ``"state_dict"``,
``"model"``, ``"model_state"`` or ``"ema"`` and the preset under ``"preset"`` or the config's
``model.preset``. Files are read with ``weights_only=True`` first; a file that only a full unpickle
can read (a checkpoint holding other Python objects) is read with ``weights_only=False``, so pass
only files you trust (your own checkpoints). ``module.`` (DDP) and ``_orig_mod.``
(``torch.compile``) prefixes are stripped.
"""

from __future__ import annotations

import hashlib
import os
import pickle
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tidy.errors import TidyError
from tidy.fileio import atomic_write

__all__ = [
    "FORMAT",
    "WEIGHTS_DIR",
    "PRETRAINED",
    "DEFAULT_MODEL",
    "TRAIN_HINT",
    "Weights",
    "sha256_file",
    "pretrained_path",
    "load_weights",
    "load_pretrained",
    "save_weights",
    "build_from_weights",
]

FORMAT = "tidy-weights-v1"
WEIGHTS_DIR = Path(__file__).resolve().parent

# name -> {"file": file name in WEIGHTS_DIR, "sha256": hex digest (None until the file is committed),
#          "train": the command that makes the file}
PRETRAINED: dict[str, dict[str, Any]] = {
    "lite": {
        "file": "lite.pt",
        "sha256": "38a0714c6cc40774d4aa2de03346e63866761e95d40614b4889edca0f3a15445",
        "train": "tidy train --config configs/train_lite.yaml --out runs/train/lite, then tidy train --config configs/train_lite_ft.yaml --out runs/train/lite_ft",
    },
    # TIDY-lite v2: preset lite2 on the wide v2 noise mix, training stage 3 (a fine-tune of stage 1;
    # the model card in this folder has its data and recipe).
    "lite2": {
        "file": "lite2.pt",
        "sha256": "4ac763824bb34429b0478db8fe2b85f93c3a1002d8d224c0019385604d5f96a1",
        "train": "tidy train --config configs/train_lite2.yaml --out runs/train/lite2, then tidy train --config configs/train_lite2_s3.yaml --out runs/train/lite2_s3",
    },
}
DEFAULT_MODEL = "lite2"
"""The shipped weights that every default uses (``Denoiser.from_pretrained()``, ``tidy denoise``,
the harness's ``tidy`` / ``tidy_video`` variants, ``harness denoise-bag``): TIDY-lite v2, chosen
over ``lite`` for its held-out quality at a real-time CPU cost (``bench/denoise_quality.py``,
``bench/model_speed.py``)."""
TRAIN_HINT = "tidy train --config configs/train_{name}.yaml"


@dataclass
class Weights:
    """A loaded weights file (plain data; no model built yet)."""

    preset: str
    model_kwargs: dict[str, Any]
    state_dict: dict[str, Any]
    meta: dict[str, Any] = field(default_factory=dict)
    sha256: str = ""
    """SHA-256 of the file's bytes (hex)."""
    path: Path | None = None


def sha256_file(path: str | os.PathLike, chunk: int = 1 << 20) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(chunk), b""):
            h.update(block)
    return h.hexdigest()


def pretrained_path(name: str) -> Path:
    """The file of shipped weights ``name`` (may not exist)."""
    if name not in PRETRAINED:
        raise TidyError(f"no shipped weights called {name!r}; shipped: {sorted(PRETRAINED)} (or pass a checkpoint path)")
    return WEIGHTS_DIR / PRETRAINED[name]["file"]


def load_pretrained(name: str) -> Weights:
    """Load shipped weights ``name`` after checking the file exists and its SHA-256 matches."""
    path = pretrained_path(name)
    entry = PRETRAINED[name]
    if not path.is_file():
        hint = entry.get("train") or TRAIN_HINT.format(name=name)
        raise TidyError(
            f"{path}: shipped '{name}' weights not found in this checkout; train them with `{hint}` "
            f"(see tidy/weights/README.md) or pass a checkpoint path instead of '{name}'"
        )
    digest = sha256_file(path)
    want = entry.get("sha256")
    if not want:
        raise TidyError(
            f"{path}: no SHA-256 recorded for shipped weights '{name}' in tidy/weights/__init__.py PRETRAINED "
            f"(the file's SHA-256 is {digest})"
        )
    if digest != want:
        raise TidyError(
            f"{path}: SHA-256 mismatch (file {digest[:16]}..., expected {want[:16]}...): the weights file is "
            "corrupt or was replaced; restore it from git (`git checkout -- tidy/weights/`) or retrain"
        )
    return load_weights(path, _digest=digest)


def _strip_prefixes(sd: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for k, v in sd.items():
        for p in ("module.", "_orig_mod."):
            while k.startswith(p):
                k = k[len(p):]
        out[k] = v
    return out


def _find_preset(obj: dict[str, Any]) -> str | None:
    if isinstance(obj.get("preset"), str):
        return obj["preset"]
    for key in ("config", "cfg"):
        cfg = obj.get(key)
        if isinstance(cfg, dict):
            model = cfg.get("model")
            if isinstance(model, dict) and isinstance(model.get("preset"), str):
                return model["preset"]
            if isinstance(model, str):
                return model
            if isinstance(cfg.get("preset"), str):
                return cfg["preset"]
    return None


def _find_kwargs(obj: dict[str, Any]) -> dict[str, Any]:
    for key in ("model_kwargs", "model_config"):
        if isinstance(obj.get(key), dict):
            return dict(obj[key])
    for key in ("config", "cfg"):
        cfg = obj.get(key)
        if isinstance(cfg, dict) and isinstance(cfg.get("model"), dict):
            m = cfg["model"]
            for sub in ("kwargs", "overrides", "model_kwargs"):
                if isinstance(m.get(sub), dict):
                    return dict(m[sub])
    return {}


def load_weights(path: str | os.PathLike, *, _digest: str | None = None) -> Weights:
    """Read a ``tidy-weights-v1`` file or a training checkpoint (see the module docstring).

    Unreadable, corrupt or foreign files raise :class:`TidyError` naming the file.
    """
    import torch

    path = Path(path).expanduser()
    if not path.is_file():
        raise TidyError(f"{path}: weights file not found")
    digest = _digest or sha256_file(path)
    try:
        try:
            obj = torch.load(path, map_location="cpu", weights_only=True)
        except pickle.UnpicklingError as exc:
            if "weights_only" not in str(exc) and "Weights only" not in str(exc):
                raise
            obj = torch.load(path, map_location="cpu", weights_only=False)  # a trusted checkpoint with extra objects
    except Exception as exc:  # corrupt zip, truncated pickle, foreign objects in the pickle
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise TidyError(
            f"{path}: cannot read as TIDY weights (corrupt, truncated or not a torch file; SHA-256 {digest[:16]}...): "
            f"{first[:200]}"
        ) from None
    if not isinstance(obj, dict):
        raise TidyError(f"{path}: not a TIDY weights file (top level is {type(obj).__name__}, not a dict)")
    sd = None
    for key in ("state_dict", "model", "model_state", "ema"):
        cand = obj.get(key)
        if isinstance(cand, dict) and cand and all(hasattr(v, "shape") for v in cand.values()):
            sd = cand
            break
    if sd is None:
        raise TidyError(f"{path}: no model weights inside (looked for 'state_dict', 'model', 'model_state'); "
                        f"keys: {sorted(map(str, obj))[:12]}")
    preset = _find_preset(obj)
    if preset is None:
        raise TidyError(f"{path}: the file does not say which model preset it holds (no 'preset' key)")
    meta = next((obj[k] for k in ("metadata", "meta") if isinstance(obj.get(k), dict)), None)
    if meta is None:  # a training checkpoint: keep its plain descriptive fields
        meta = {k: obj[k] for k in ("step", "git", "val", "data", "created", "elapsed_s") if k in obj}
    meta = dict(meta, format=obj.get("format"))
    sd = {k: (v.float() if v.is_floating_point() else v) for k, v in _strip_prefixes(sd).items()}
    return Weights(preset=preset, model_kwargs=_find_kwargs(obj), state_dict=sd,
                   meta=meta, sha256=digest, path=path)


def build_from_weights(w: Weights):
    """The :class:`tidy.model.TIDY` described by ``w`` with its weights loaded, in eval mode."""
    from tidy.model import build_model

    src = w.path or "weights"
    model = build_model(w.preset, **w.model_kwargs)
    try:
        model.load_state_dict(w.state_dict, strict=True)
    except RuntimeError as exc:
        lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
        detail = "; ".join(lines[1:3]) if len(lines) > 1 else lines[0] if lines else ""
        raise TidyError(f"{src}: weights do not fit model preset {w.preset!r} with {w.model_kwargs}: {detail[:300]}") from None
    return model.eval()


def save_weights(model, path: str | os.PathLike, preset: str, meta: dict[str, Any] | None = None) -> Path:
    """Write ``model`` as a ``tidy-weights-v1`` file (temporary name + rename); returns the path.

    ``model_kwargs`` is the model's full ``config``, so the file still builds the same network if
    the preset's defaults change later.
    """
    import torch

    path = Path(path)
    sd = {k: v.detach().cpu().clone() for k, v in _strip_prefixes(model.state_dict()).items()}
    doc = {"format": FORMAT, "preset": preset, "model_kwargs": dict(getattr(model, "config", {})),
           "state_dict": sd, "metadata": dict(meta or {})}
    return atomic_write(path, lambda tmp: torch.save(doc, tmp))
