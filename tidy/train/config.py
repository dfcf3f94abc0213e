"""The training config: typed dataclasses, validated once from YAML.

:func:`load_config` reads a YAML file into a :class:`TrainConfig`; unknown keys, wrong types and
bad values fail with one line naming the key (:func:`tidy.configdict.from_dict`, then
:meth:`TrainConfig.validate`). Relative paths in a config (``clean_dirs``, ``paired_dirs``,
``init_from``) resolve against the working directory (:func:`resolve_path`).
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from tidy.configdict import from_dict
from tidy.errors import TidyError

# --------------------------------------------------------------------------------------------
# Config
# --------------------------------------------------------------------------------------------


@dataclass
class ModelConfig:
    preset: str = "lite"
    """Name in :data:`tidy.model.PRESETS` (paper, base, lite, tiny)."""
    overrides: dict[str, Any] = field(default_factory=dict)
    """Keyword overrides of the preset, e.g. ``{dwt_levels: 0}`` or ``{film: false}`` (ablations)."""
    init_from: str | None = None
    """Weights or checkpoint file to start from (fine-tuning): only the network weights are taken;
    the optimizer, schedule and step count start fresh. Relative paths resolve like ``clean_dirs``."""


@dataclass
class DataConfig:
    clean_dirs: list[str] = field(
        default_factory=lambda: ["../shared/data/thermal/clean/roadscene", "../shared/data/thermal/clean/infrared100"]
    )
    """Folders of clean 8-bit or 16-bit images (relative paths: to the working directory)."""
    paired_dirs: list[str] = field(default_factory=list)
    """Real pair folders in the SCaN-TIR layout (left_clean/, right_noisy/); need noise_mix.paired > 0."""
    synthetic_frames: int = 0
    """Clean raw frames rendered from the synthetic world (tidy.sim) and added to the clean images."""
    crop: int = 128
    """Side of the square training crops (pixels)."""
    batch_size: int = 8
    """Crops per step and per process (the global batch is batch_size * world_size)."""
    noise_mix: dict[str, float] = field(
        default_factory=lambda: {"raw16": 0.5, "stripe8": 0.3, "gaussian": 0.15, "clean": 0.05}
    )
    """Relative weights of the noise kinds (raw16, stripe8, wide8, gaussian, clean, paired); see tidy/data/training.py."""
    wide8: dict[str, Any] = field(default_factory=dict)
    """Overrides of the ``wide8`` family's ranges (fields of tidy.noise.wide.WideNoiseConfig,
    e.g. ``strength: [0.01, 4.0]``); empty: the defaults."""
    flips: bool = True
    """Random horizontal and vertical flips (no rotations: stripes stay column-oriented)."""
    tone_source: str = "noisy"
    """Which raw image sets the shared linear tone mapping of a raw16 pair: noisy or clean."""
    holdout_modulo: int = 10
    """Held-out rule: sha1(file name) % holdout_modulo == 0."""
    num_workers: int = 0
    """DataLoader worker processes (0: generate in the training process)."""
    val_presets: list[str] = field(default_factory=lambda: ["gaussian15", "stripes", "indoor_severe"])
    """Noise presets for validation (tidy.data.VALIDATION_PRESETS)."""
    val_crop: int | None = 256
    """Centre crop of the held-out images for periodic validation (null: full images)."""
    val_max_files: int | None = 12
    """Evenly spaced subset of held-out files for periodic validation (null: all)."""
    final_val_full: bool = True
    """At the end, validate on all held-out files at full size (the numbers for the model card)."""


@dataclass
class OptimConfig:
    lr: float = 1e-3
    """AdamW initial learning rate (paper)."""
    betas: list[float] = field(default_factory=lambda: [0.9, 0.9])
    """AdamW betas (NAFNet)."""
    weight_decay: float = 0.0
    """AdamW weight decay (NAFNet: 0)."""
    eta_min: float = 1e-7
    """Final learning rate of the cosine schedule (NAFNet)."""
    schedule: str = "cosine"
    """cosine or constant."""
    cosine_steps: int | None = None
    """Steps over which the cosine anneals (paper: half the iterations); null: max_steps."""
    schedule_clock: str = "steps"
    """steps (progress = step / cosine_steps) or time (progress = elapsed / max_minutes)."""
    warmup_steps: int = 0
    """Linear warm-up steps from 0 (0: none, as the paper)."""
    grad_clip: float | None = 0.01
    """Global gradient-norm clip (NAFNet: 0.01); null disables it."""


@dataclass
class LossConfig:
    lambda_we: float = 0.2
    """Weight of the Wavelet Entropy term (paper: 0.2)."""
    lambda_wdsi: float = 0.4
    """Weight of the WDSI term (paper: 0.4)."""
    levels: int = 3
    """Haar levels J of WE/WDSI (paper: 3)."""
    gamma: float = 1.0
    """WE power transform (not given in the paper)."""
    mode: str = "prediction"
    """prediction (paper's literal form) or target_distance (see tidy.losses.TidyLoss)."""


@dataclass
class TrainConfig:
    name: str = "tidy"
    """Run name (goes into checkpoints and the weights' metadata)."""
    seed: int = 0
    """Seeds the model initialisation and the sample stream."""
    max_steps: int = 1000
    """Optimizer steps to run (the stop condition together with max_minutes)."""
    max_minutes: float | None = None
    """Wall-clock budget of the training loop (null: none); the run then validates and saves."""
    threads: int | None = 2
    """torch.set_num_threads (null: leave torch's default)."""
    device: str = "auto"
    """auto (CUDA when available), cpu, cuda or cuda:N."""
    amp: bool = False
    """bfloat16 autocast on CUDA."""
    log_every: int = 50
    """Steps between log.jsonl records."""
    val_every: int = 1000
    """Steps between validations (0: only at the end)."""
    ckpt_every: int = 0
    """Steps between checkpoints (0: only by time and at the end)."""
    ckpt_every_minutes: float | None = 10.0
    """Minutes between checkpoints (null: only by steps and at the end)."""
    export_dtype: str = "float16"
    """dtype of weights.pt: float16 or float32."""
    model: ModelConfig = field(default_factory=ModelConfig)
    data: DataConfig = field(default_factory=DataConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)
    loss: LossConfig = field(default_factory=LossConfig)

    def validate(self) -> "TrainConfig":
        """Check values once (raises TidyError naming the key)."""
        from tidy.data import NOISE_KINDS, VALIDATION_PRESETS
        from tidy.losses import MODES
        from tidy.model import PRESETS
        from tidy.noise.wide import wide_noise_config

        def need(ok: bool, msg: str) -> None:
            if not ok:
                raise TidyError(f"train config: {msg}")

        need(self.model.preset in PRESETS, f"model.preset {self.model.preset!r}; choose one of {sorted(PRESETS)}")
        need(self.max_steps >= 1, f"max_steps must be >= 1, got {self.max_steps}")
        need(self.max_minutes is None or self.max_minutes > 0, "max_minutes must be > 0 or null")
        need(self.threads is None or self.threads >= 1, "threads must be >= 1 or null")
        need(self.log_every >= 1, "log_every must be >= 1")
        need(self.val_every >= 0 and self.ckpt_every >= 0, "val_every and ckpt_every must be >= 0")
        need(self.export_dtype in ("float16", "float32"), f"export_dtype {self.export_dtype!r}; choose float16 or float32")
        d = self.data
        need(d.crop >= 16 and d.batch_size >= 1, "data.crop must be >= 16 and data.batch_size >= 1")
        need(d.num_workers >= 0, "data.num_workers must be >= 0")
        bad = sorted(set(d.noise_mix) - set(NOISE_KINDS))
        need(not bad, f"data.noise_mix has unknown kind(s) {bad}; valid: {list(NOISE_KINDS)}")
        try:
            wide_noise_config(d.wide8)
        except TidyError as e:
            need(False, f"data.wide8: {e}")
        bad = sorted(set(d.val_presets) - set(VALIDATION_PRESETS))
        need(not bad, f"data.val_presets has unknown preset(s) {bad}; valid: {list(VALIDATION_PRESETS)}")
        need(d.tone_source in ("noisy", "clean"), f"data.tone_source {d.tone_source!r}; choose noisy or clean")
        o = self.optim
        need(o.lr > 0 and 0 <= o.eta_min <= o.lr, "optim.lr must be > 0 and 0 <= eta_min <= lr")
        need(len(o.betas) == 2 and all(0 <= b < 1 for b in o.betas), "optim.betas must be two numbers in [0, 1)")
        need(o.schedule in ("cosine", "constant"), f"optim.schedule {o.schedule!r}; choose cosine or constant")
        need(o.schedule_clock in ("steps", "time"), f"optim.schedule_clock {o.schedule_clock!r}; choose steps or time")
        need(o.schedule_clock != "time" or self.max_minutes is not None, "optim.schedule_clock time needs max_minutes")
        need(o.cosine_steps is None or o.cosine_steps >= 1, "optim.cosine_steps must be >= 1 or null")
        need(o.grad_clip is None or o.grad_clip > 0, "optim.grad_clip must be > 0 or null")
        need(self.loss.mode in MODES, f"loss.mode {self.loss.mode!r}; choose one of {list(MODES)}")
        return self

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)



def config_from_dict(data: dict, where: str = "train config") -> TrainConfig:
    """A validated :class:`TrainConfig` from a plain dict (unknown keys fail, listing valid ones)."""
    return from_dict(TrainConfig, data or {}, where).validate()


def load_config(path: str | Path) -> TrainConfig:
    """Read a training YAML file into a validated :class:`TrainConfig`."""
    p = Path(path)
    if not p.is_file():
        raise TidyError(f"{p}: training config not found")
    try:
        data = yaml.safe_load(p.read_text()) or {}
    except yaml.YAMLError as exc:
        raise TidyError(f"{p}: invalid YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise TidyError(f"{p}: a training config must be a mapping at top level")
    return from_dict(TrainConfig, data, str(p)).validate()


def resolve_path(p: str | Path) -> Path:
    """Expand ``~`` and ``$VARS``; a relative path is relative to the working directory."""
    return Path(os.path.expandvars(os.path.expanduser(str(p))))
