"""The training loop of TIDY: the schedule, validation, resume and DDP.

The recipe follows the paper (Sec. IV-A "Implementation Detail": AdamW, lr 1e-3, cosine annealing
over the first half of the iterations, batch 8, 80k iterations; loss Eq. L_net =
L_PSNR + lambda_WE * WE + lambda_WDSI * WDSI, Sec. III-B) and NAFNet's SIDD recipe where the paper
is silent (betas (0.9, 0.9), weight decay 0, cosine down to 1e-7, gradient-norm clipping at 0.01).

Schedule. ``lr(p) = eta_min + (lr - eta_min) * (1 + cos(pi * min(p, 1))) / 2`` where the progress
``p`` is ``step / cosine_steps`` (``schedule_clock: steps``; ``cosine_steps`` defaults to
``max_steps``; after it the rate stays at ``eta_min``: our reading of "applied over the first 40k
iterations") or ``elapsed / (60 * max_minutes)`` (``schedule_clock: time``: a CPU run with a wall
clock budget anneals fully by the end of its budget whatever the machine's speed).

Gradient clipping. NAFNet clips the global gradient norm at 0.01. With Adam that mostly rescales
each step's gradient (Adam is nearly invariant to a constant scale), which tames the rare batches
whose PSNR-loss gradient (proportional to 1/MSE) explodes on almost clean crops. ``grad_clip: null``
disables it.

Determinism and resume. The model is initialised from ``torch.manual_seed(seed)``; training sample
``(step, rank, b)`` has index ``(step * world_size + rank) * batch_size + b`` in the
index-addressed :class:`tidy.data.TrainingPairs` stream, so a run resumed from a checkpoint (model,
optimizer, step, elapsed time, RNG states) follows the same loss trajectory as an uninterrupted
one (a test checks equal weights after N+M steps).

Distributed. Under ``torchrun`` (``WORLD_SIZE`` > 1) the model is wrapped in
DistributedDataParallel (NCCL on CUDA, gloo on CPU); each rank draws its own sample indices; rank 0
alone validates, logs and saves; stop decisions (time budget) are broadcast from rank 0.

Files written to ``out_dir`` (rank 0): ``config.yaml`` (the resolved config), ``log.jsonl`` (one
JSON object per log/validation event), ``last.pt`` (full checkpoint, atomic write, refreshed every
``ckpt_every`` steps / ``ckpt_every_minutes`` and at the end), ``weights.pt`` (weights-only export
for shipping) and ``val.json`` (the last validation). Their formats: :mod:`tidy.train.checkpoint`.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml

from tidy.errors import TidyError
from tidy.fileio import atomic_write, git_revision
from tidy.train.checkpoint import CHECKPOINT_FORMAT, atomic_save, export_weights, load_checkpoint
from tidy.train.config import TrainConfig, resolve_path


def learning_rate(cfg: TrainConfig, step: int, elapsed_s: float) -> float:
    """Learning rate for the step about to run (see module doc for the schedule)."""
    o = cfg.optim
    if o.warmup_steps and step < o.warmup_steps:
        warm = (step + 1) / o.warmup_steps
    else:
        warm = 1.0
    if o.schedule == "constant":
        return o.lr * warm
    if o.schedule_clock == "time":
        p = elapsed_s / (60.0 * float(cfg.max_minutes))
    else:
        p = step / float(o.cosine_steps or cfg.max_steps)
    p = min(max(p, 0.0), 1.0)
    return (o.eta_min + (o.lr - o.eta_min) * 0.5 * (1.0 + math.cos(math.pi * p))) * warm



def _device(name: str, local_rank: int) -> torch.device:
    if name == "auto":
        return torch.device(f"cuda:{local_rank}" if torch.cuda.is_available() else "cpu")
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise TidyError(f"train config: device {name!r} requested but CUDA is not available")
    if name == "cuda":
        return torch.device(f"cuda:{local_rank}")
    return torch.device(name)



# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------


@torch.no_grad()
def evaluate(model: torch.nn.Module, valset, device: torch.device | str = "cpu", levels: int = 3,
             tracking: bool = True) -> dict:
    """PSNR, SSIM, WE, WDSI of the model's uint8 output per preset (and of the noisy input), and
    (``tracking``) the tracking-aware score of :mod:`tidy.tracking_metric`: ``static`` (the share of
    the output's corners that stay put when the scene moves and the noise does not) and
    ``track_err`` (their median error, px), with ``noisy_static`` for the input.

    Returns ``{preset: {psnr, ssim, we, wdsi, noisy_psnr, noisy_ssim, noisy_we, noisy_wdsi,
    clean_we, clean_wdsi, [static, track_err, noisy_static,] n}}`` plus ``"mean"`` over presets of
    the model's psnr/ssim.
    """
    from tidy.metrics import psnr, ssim, wavelet_entropy, wdsi
    from tidy.tracking_metric import static_pair, static_tracks

    was_training = model.training
    model.eval()

    def run(img: np.ndarray) -> np.ndarray:
        x = torch.from_numpy(img.astype(np.float32) / 255.0)[None, None].to(device)
        y = model(x).clamp(0.0, 1.0)[0, 0].float().cpu().numpy()
        return np.clip(np.round(y * 255.0), 0, 255).astype(np.uint8)

    acc: dict[str, dict[str, list[float]]] = {}
    for item in valset.items:
        out = run(item.noisy)
        a = acc.setdefault(item.preset, {})
        vals = {
            "psnr": psnr(out, item.clean), "ssim": ssim(out, item.clean),
            "we": wavelet_entropy(out, levels), "wdsi": wdsi(out, levels),
            "noisy_psnr": psnr(item.noisy, item.clean), "noisy_ssim": ssim(item.noisy, item.clean),
            "noisy_we": wavelet_entropy(item.noisy, levels), "noisy_wdsi": wdsi(item.noisy, levels),
            "clean_we": wavelet_entropy(item.clean, levels), "clean_wdsi": wdsi(item.clean, levels),
        }  # fmt: skip
        if tracking:
            f0, f1 = static_pair(item.clean, item.noisy)
            tr = static_tracks(out, run(f1))
            vals.update(static=tr["static_share"], track_err=tr["error_px"],
                        noisy_static=static_tracks(f0, f1)["static_share"])
        for k, v in vals.items():
            a.setdefault(k, []).append(float(v))
    model.train(was_training)
    res: dict[str, Any] = {}
    for preset, a in acc.items():
        # NaN: an image without a corner to track (the tracking score) says nothing
        res[preset] = {k: _nanmean([min(v, 100.0) for v in vs]) for k, vs in a.items()}
        res[preset]["n"] = len(a["psnr"])
    if acc:
        res["mean"] = {k: float(np.mean([res[p][k] for p in acc])) for k in ("psnr", "ssim", "noisy_psnr", "noisy_ssim")}
    return res


def _nanmean(values: list[float]) -> float:
    finite = [v for v in values if not math.isnan(v)]
    return float(np.mean(finite)) if finite else float("nan")


def _fmt_val(val: dict) -> str:
    parts = []
    for preset, m in val.items():
        if not isinstance(m, dict) or preset == "mean":
            continue
        static = f", static {m['static']:.3f} (noisy {m['noisy_static']:.3f})" if "static" in m else ""
        parts.append(f"{preset}: {m['psnr']:.2f} dB/{m['ssim']:.3f} (noisy {m['noisy_psnr']:.2f}/{m['noisy_ssim']:.3f}){static}")
    return "; ".join(parts)


# --------------------------------------------------------------------------------------------
# The loop
# --------------------------------------------------------------------------------------------


@dataclass
class TrainResult:
    """What :func:`train` returns (rank 0 has the validation metrics and paths)."""

    step: int
    elapsed_s: float
    losses: list[tuple[int, float]]
    """(step, total loss) of every step this call ran (step counted from 1)."""
    val: dict | None
    checkpoint: Path | None
    weights: Path | None
    stopped_by: str
    """max_steps, max_minutes or signal (SIGTERM: saved without the final validation)."""
    steps_per_s: float
    model: torch.nn.Module | None = None
    """The trained model (unwrapped from DDP), on its device."""


class _StepBatches:
    """Batch sampler: the sample indices of each step from ``start`` (this rank's share)."""

    def __init__(self, start: int, stop: int, batch: int, rank: int, world: int) -> None:
        self.start, self.stop, self.batch, self.rank, self.world = start, stop, batch, rank, world

    def __iter__(self):
        for s in range(self.start, self.stop):
            base = (s * self.world + self.rank) * self.batch
            yield list(range(base, base + self.batch))

    def __len__(self) -> int:
        return self.stop - self.start


def _worker_init(_: int) -> None:
    torch.set_num_threads(1)


def _dist_env() -> tuple[int, int, int]:
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    local = int(os.environ.get("LOCAL_RANK", str(rank)))
    return rank, world, local


def _init_weights(model: torch.nn.Module, preset: str, path: Path) -> None:
    """Load the network weights of ``path`` (shipped weights or a checkpoint) into ``model``."""
    from tidy.weights import load_weights

    w = load_weights(path)
    if w.preset != preset or dict(w.model_kwargs) != dict(model.config):
        raise TidyError(f"{path}: init_from weights are {w.preset} {w.model_kwargs}, "
                        f"the config builds {preset} {model.config}")
    model.load_state_dict(w.state_dict)


class _Trainer:
    """The state of one :func:`train` call and its phases, in the order :func:`train` runs them.

    Set-up (the constructor): process group and device, data, model, optimizer and loss (and the
    resume state), output files. Then :meth:`run_loop` (the steps until a stop condition, with
    periodic logs, validations and checkpoints) and :meth:`finish` (final validation, checkpoint
    and weights, process-group teardown). Rank 0 alone writes files.
    """

    def __init__(self, cfg: TrainConfig, out_dir: str | Path, resume: str | Path | None, progress: bool) -> None:
        self.cfg, self.progress = cfg, progress
        self._init_process()
        self.out = Path(out_dir)
        self._init_data()
        self._init_model(resume)
        self._init_outputs()

    # ---- set-up ----------------------------------------------------------------------------

    def _init_process(self) -> None:
        """Rank and world size, the process group (created here unless one exists), threads, device."""
        import torch.distributed as dist

        cfg = self.cfg
        self.rank, self.world, local_rank = _dist_env()
        self.own_group = False
        if self.world > 1 and not dist.is_initialized():
            backend = "nccl" if (torch.cuda.is_available() and cfg.device != "cpu") else "gloo"
            dist.init_process_group(backend=backend)
            self.own_group = True
        self.is_main = self.rank == 0
        if cfg.threads:
            torch.set_num_threads(cfg.threads)
        self.device = _device(cfg.device, local_rank)
        if self.device.type == "cuda":
            torch.cuda.set_device(self.device)

    def _init_data(self) -> None:
        """The training pairs and, on rank 0, the validation set.

        The held-out split is by file; build_training_pairs never loads a held-out image.
        """
        from tidy.data import ValidationSet, build_training_pairs, list_images, split_files

        cfg = self.cfg
        clean_dirs = [resolve_path(d) for d in cfg.data.clean_dirs]
        paired_dirs = [resolve_path(d) for d in cfg.data.paired_dirs]
        self.ds, self.data_desc = build_training_pairs(
            clean_dirs, paired_dirs, crop=cfg.data.crop, noise_mix=cfg.data.noise_mix, flips=cfg.data.flips,
            seed=cfg.seed, tone_source=cfg.data.tone_source, synthetic_frames=cfg.data.synthetic_frames,
            holdout_modulo=cfg.data.holdout_modulo, wide8=cfg.data.wide8,
        )
        self.held = split_files(list_images(clean_dirs), cfg.data.holdout_modulo)[1] if clean_dirs else []
        self.valset = None
        if self.is_main and self.held and cfg.data.val_presets:
            self.valset = ValidationSet(self.held, cfg.data.val_presets, crop=cfg.data.val_crop,
                                        max_files=cfg.data.val_max_files)
            self.data_desc["validation"] = self.valset.describe()

    def _init_model(self, resume: str | Path | None) -> None:
        """Model (initialised from ``torch.manual_seed(seed)``), optimizer, loss, the resume state, DDP."""
        from tidy.losses import TidyLoss
        from tidy.model import build_model

        cfg = self.cfg
        torch.manual_seed(cfg.seed)
        self.model = build_model(cfg.model.preset, **cfg.model.overrides).to(self.device)
        if cfg.model.init_from and resume is None:
            _init_weights(self.model, cfg.model.preset, resolve_path(cfg.model.init_from))
        self.opt = torch.optim.AdamW(self.model.parameters(), lr=cfg.optim.lr, betas=tuple(cfg.optim.betas),
                                     weight_decay=cfg.optim.weight_decay)
        self.criterion = TidyLoss(cfg.loss.lambda_we, cfg.loss.lambda_wdsi, cfg.loss.levels, cfg.loss.gamma,
                                  cfg.loss.mode)
        self.step, self.elapsed0, self.val, self.val_history = 0, 0.0, None, []
        if resume is not None:
            self._resume_from(resume)
        self.net: torch.nn.Module = self.model
        if self.world > 1:
            self.net = torch.nn.parallel.DistributedDataParallel(
                self.model, device_ids=[self.device.index] if self.device.type == "cuda" else None)

    def _resume_from(self, resume: str | Path) -> None:
        """Weights, optimizer, step, clock, validation history and the RNG state of a checkpoint,
        so that the run continues as if it had never stopped."""
        cfg = self.cfg
        ck = load_checkpoint(resume)
        if ck["preset"] != cfg.model.preset or ck["model_kwargs"] != self.model.config:
            raise TidyError(f"{resume}: checkpoint model ({ck['preset']}, {ck['model_kwargs']}) does not match the config")
        self.model.load_state_dict(ck["model"])
        self.opt.load_state_dict(ck["optimizer"])
        self.step, self.elapsed0 = int(ck["step"]), float(ck["elapsed_s"])
        self.val, self.val_history = ck.get("val"), list(ck.get("val_history", []))
        torch.set_rng_state(ck["rng"])

    def _init_outputs(self) -> None:
        """Rank 0: the output folder, ``config.yaml`` (the resolved config), ``log.jsonl`` (appended)."""
        if self.is_main:
            self.out.mkdir(parents=True, exist_ok=True)
            atomic_write(self.out / "config.yaml", yaml.safe_dump(self.cfg.to_dict(), sort_keys=False))
        self.git = (git_revision() or "unknown") if self.is_main else "unknown"
        self.log_f = open(self.out / "log.jsonl", "a") if self.is_main else None

    # ---- files and validation --------------------------------------------------------------

    def log(self, rec: dict) -> None:
        """One JSON record in ``log.jsonl`` (rank 0; a no-op elsewhere)."""
        if self.log_f is not None:
            self.log_f.write(json.dumps(rec) + "\n")
            self.log_f.flush()

    def checkpoint(self, elapsed: float) -> dict:
        """Write ``last.pt`` (atomic; the module docstring lists its keys); returns the checkpoint dict."""
        cfg = self.cfg
        ck = {
            "format": CHECKPOINT_FORMAT, "preset": cfg.model.preset, "model_kwargs": self.model.config,
            "model": self.model.state_dict(), "optimizer": self.opt.state_dict(), "step": self.step,
            "elapsed_s": elapsed, "config": cfg.to_dict(), "git": self.git, "data": self.data_desc,
            "val": self.val, "val_history": self.val_history, "rng": torch.get_rng_state(), "world_size": self.world,
            "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "torch": str(torch.__version__),
        }  # fmt: skip
        atomic_save(ck, self.out / "last.pt")
        return ck

    def validate(self, full: bool = False) -> dict:
        """:func:`evaluate` on the validation set (``full``: all held-out files at full size) at this step."""
        from tidy.data import ValidationSet

        cfg = self.cfg
        vs = self.valset
        if full:
            vs = ValidationSet(self.held, cfg.data.val_presets, crop=None, max_files=None)
        t = time.perf_counter()
        res = evaluate(self.model, vs, self.device, cfg.loss.levels)
        res["step"], res["full"], res["seconds"] = self.step, full, round(time.perf_counter() - t, 1)
        return res

    def _validate_and_record(self, full: bool = False) -> dict:
        """Validate, keep it as the latest and in the history, log it."""
        self.val = self.validate(full)
        self.val_history.append(self.val)
        self.log({"event": "val", **self.val})
        return self.val

    # ---- the loop --------------------------------------------------------------------------

    def run_loop(self) -> None:
        """Steps until ``max_steps``, the time budget or SIGTERM; sets ``stopped_by``."""
        self._start_loop()
        for noisy, clean in self.loader:
            stop, elapsed = self._stop_reason(self.elapsed0 + (time.perf_counter() - self.t0))
            if stop is not None:
                self.stopped_by = stop
                break
            lr, parts, gnorm = self._train_step(noisy, clean, elapsed)
            self.bar.update(1)
            if self.is_main:
                self._log_step(lr, parts, gnorm, elapsed)
                self._maybe_validate()
                self._maybe_checkpoint()

    def _start_loop(self) -> None:
        """Loader (this rank's sample indices from the current step on), progress bar, clocks, the
        DDP stop flag, autocast, and the SIGTERM handler."""
        import torch.distributed as dist
        from torch.utils.data import DataLoader
        from tqdm import tqdm

        cfg, step, world = self.cfg, self.step, self.world
        self.loader = DataLoader(
            self.ds, batch_sampler=_StepBatches(step, cfg.max_steps, cfg.data.batch_size, self.rank, world),
            num_workers=cfg.data.num_workers, worker_init_fn=_worker_init if cfg.data.num_workers else None,
            persistent_workers=False,
        )
        tty = sys.stderr.isatty()
        self.bar = tqdm(total=cfg.max_steps, initial=step, disable=not (self.progress and self.is_main),
                        dynamic_ncols=True, mininterval=1.0 if tty else 30.0, unit="it", desc=cfg.name,
                        file=sys.stderr)
        self.losses: list[tuple[int, float]] = []
        self.start_step, self.t0 = step, time.perf_counter()
        self.last_ckpt_t = self.t0
        self.stopped_by = "max_steps"
        self.flag = torch.zeros(2, dtype=torch.float64,
                                device=self.device if (world > 1 and dist.get_backend() == "nccl") else "cpu")
        self.autocast = (torch.autocast("cuda", dtype=torch.bfloat16)
                         if (cfg.amp and self.device.type == "cuda") else None)
        self.net.train()
        self.run_avg: float | None = None
        # SIGTERM (e.g. a job scheduler or `kill PID`) stops the run cleanly: it saves and exports.
        signalled: list[int] = []
        self.signalled = signalled
        self.old_handler = None
        if threading.current_thread() is threading.main_thread():
            self.old_handler = signal.signal(signal.SIGTERM, lambda signum, frame: signalled.append(signum))

    def _stop_reason(self, elapsed: float) -> tuple[str | None, float]:
        """``(why to stop before the next step, or None; the schedule's clock)``.

        The stop decision and the clock come from rank 0 so that ranks agree.
        """
        import torch.distributed as dist

        cfg = self.cfg
        over = cfg.max_minutes is not None and elapsed >= 60.0 * cfg.max_minutes
        if self.signalled:
            self.stopped_by, over = "signal", True
        if self.world > 1:  # any rank may stop (signal); the clock is rank 0's (others send 0)
            self.flag[0], self.flag[1] = float(over), (elapsed if self.is_main else 0.0)
            dist.all_reduce(self.flag, op=dist.ReduceOp.MAX)
            over, elapsed = bool(self.flag[0] > 0), float(self.flag[1])
        if not over:
            return None, elapsed
        return ("signal" if self.signalled or (self.world > 1 and self.stopped_by == "signal")
                else "max_minutes"), elapsed

    def _train_step(self, noisy: torch.Tensor, clean: torch.Tensor, elapsed: float) -> tuple[float, dict, float | None]:
        """One optimizer step at the scheduled rate; ``(lr, loss parts, gradient norm or None)``.

        TidyError when the loss is not finite (the run diverged).
        """
        cfg = self.cfg
        lr = learning_rate(cfg, self.step, elapsed)
        for g in self.opt.param_groups:
            g["lr"] = lr
        noisy, clean = noisy.to(self.device, non_blocking=True), clean.to(self.device, non_blocking=True)
        if self.autocast is not None:
            with self.autocast:
                pred = self.net(noisy)
            pred = pred.float()
        else:
            pred = self.net(noisy)
        loss, parts = self.criterion(pred, clean)
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        gnorm = None
        if cfg.optim.grad_clip is not None:
            gnorm = float(torch.nn.utils.clip_grad_norm_(self.model.parameters(), cfg.optim.grad_clip))
        self.opt.step()
        self.step += 1
        total = parts["total"]
        if not math.isfinite(total):
            raise TidyError(f"training diverged at step {self.step}: loss {total} (lower optim.lr or check the data)")
        self.losses.append((self.step, total))
        self.run_avg = total if self.run_avg is None else 0.98 * self.run_avg + 0.02 * total
        return lr, parts, gnorm

    def _log_step(self, lr: float, parts: dict, gnorm: float | None, elapsed: float) -> None:
        """Rank 0: the bar's postfix; a train record every ``log_every`` steps and after the first."""
        cfg, step = self.cfg, self.step
        self.bar.set_postfix(loss=f"{self.run_avg:.3f}", lr=f"{lr:.2e}", refresh=False)
        if step % cfg.log_every == 0 or step == 1:
            rate = (step - self.start_step) / max(time.perf_counter() - self.t0, 1e-9)
            self.log({"event": "train", "step": step, "lr": lr, "loss_avg": self.run_avg, **parts, "grad_norm": gnorm,
                      "elapsed_s": round(elapsed, 1), "it_s": round(rate, 3)})

    def _maybe_validate(self) -> None:
        """Rank 0: the periodic validation every ``val_every`` steps (the last step's is the final one)."""
        cfg, step = self.cfg, self.step
        if self.valset is not None and cfg.val_every and step % cfg.val_every == 0 and step < cfg.max_steps:
            val = self._validate_and_record()
            self.bar.write(f"[{cfg.name}] step {step} val: {_fmt_val(val)}")

    def _maybe_checkpoint(self) -> None:
        """Rank 0: ``last.pt`` every ``ckpt_every`` steps or ``ckpt_every_minutes`` (the end writes its own)."""
        cfg, step = self.cfg, self.step
        now = time.perf_counter()
        due_t = cfg.ckpt_every_minutes is not None and now - self.last_ckpt_t >= 60.0 * cfg.ckpt_every_minutes
        due_s = cfg.ckpt_every and step % cfg.ckpt_every == 0
        if (due_t or due_s) and step < cfg.max_steps:
            self.checkpoint(self.elapsed0 + (now - self.t0))
            self.last_ckpt_t = now
            self.log({"event": "checkpoint", "step": step, "path": str(self.out / "last.pt")})

    # ---- the end ---------------------------------------------------------------------------

    def finish(self) -> TrainResult:
        """Close the bar and restore the SIGTERM handler; rank 0 writes the final outputs; DDP teardown."""
        import torch.distributed as dist

        self.bar.close()
        if self.old_handler is not None:
            signal.signal(signal.SIGTERM, self.old_handler)
        elapsed = self.elapsed0 + (time.perf_counter() - self.t0)
        rate = (self.step - self.start_step) / max(time.perf_counter() - self.t0, 1e-9)
        ck_path = w_path = None
        if self.is_main:
            ck_path, w_path = self._final_outputs(elapsed, rate)
        if self.world > 1:
            dist.barrier()
            if self.own_group:
                dist.destroy_process_group()
        return TrainResult(self.step, elapsed, self.losses, self.val, ck_path, w_path, self.stopped_by, rate,
                           self.model)

    def _final_outputs(self, elapsed: float, rate: float) -> tuple[Path, Path]:
        """Rank 0: final validation and ``val.json``, ``last.pt``, ``weights.pt``, the end record."""
        cfg, out = self.cfg, self.out
        if self.valset is not None and self.stopped_by != "signal":  # after a signal: save first, fast
            val = self._validate_and_record(full=cfg.data.final_val_full)
            print(f"[{cfg.name}] final (step {self.step}) val: {_fmt_val(val)}", file=sys.stderr)
            atomic_write(out / "val.json", json.dumps(val, indent=1) + "\n")
        ck_path = out / "last.pt"
        w_path = export_weights(self.checkpoint(elapsed), out / "weights.pt", cfg.export_dtype)
        self.log({"event": "end", "step": self.step, "elapsed_s": round(elapsed, 1), "it_s": round(rate, 3),
                  "stopped_by": self.stopped_by})
        print(f"[{cfg.name}] stopped by {self.stopped_by} at step {self.step} after {elapsed / 60:.1f} min "
              f"({rate:.2f} it/s); checkpoint {ck_path}, weights {w_path}", file=sys.stderr)
        self.log_f.close()
        return ck_path, w_path


def train(cfg: TrainConfig, out_dir: str | Path, resume: str | Path | None = None,
          progress: bool = True) -> TrainResult:
    """Run (or resume) a training run; see the module docstring for what it writes.

    Distributed when ``WORLD_SIZE`` > 1 in the environment (torchrun); the process group is
    created here (and destroyed at the end) unless one already exists. The phases (set-up, loop,
    finish) are the methods of :class:`_Trainer`.
    """
    import torch.distributed as dist  # noqa: F401
    from torch.utils.data import DataLoader  # noqa: F401
    from tqdm import tqdm  # noqa: F401

    # Everything the run will need is imported now, so a long run does not pick up a module
    # that is being edited in the checkout when it first validates an hour later (the phases
    # import their names again, from these already loaded modules).
    import tidy.metrics  # noqa: F401
    import tidy.noise  # noqa: F401
    import tidy.tonemap  # noqa: F401
    from tidy.data import ValidationSet, build_training_pairs, list_images, split_files  # noqa: F401
    from tidy.losses import TidyLoss  # noqa: F401
    from tidy.model import build_model  # noqa: F401

    cfg.validate()
    trainer = _Trainer(cfg, out_dir, resume, progress)
    trainer.run_loop()
    return trainer.finish()
