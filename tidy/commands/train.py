"""``tidy train --config FILE [--resume CKPT] [--out DIR] [--max-steps N] [--max-minutes M]``.

Thin layer over :func:`tidy.train.train`: loads and overrides the YAML config, runs, prints a
summary. Under ``torchrun`` every rank runs this same command (rank 0 writes the files).
"""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", required=True, help="training YAML (see configs/train_*.yaml)")
    p.add_argument("--resume", default=None, metavar="CKPT", help="continue from a checkpoint (last.pt)")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder (default: runs/train/<name>)")
    p.add_argument("--max-steps", type=int, default=None, metavar="N", help="override max_steps")
    p.add_argument("--max-minutes", type=float, default=None, metavar="M", help="override max_minutes")
    p.add_argument("--threads", type=int, default=None, metavar="T", help="override threads (torch.set_num_threads)")
    p.add_argument("--device", default=None, help="override device (auto, cpu, cuda, cuda:N)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from tidy.train import load_config, train

    cfg = load_config(args.config)
    if args.max_steps is not None:
        cfg.max_steps = args.max_steps
    if args.max_minutes is not None:
        cfg.max_minutes = args.max_minutes
    if args.threads is not None:
        cfg.threads = args.threads
    if args.device is not None:
        cfg.device = args.device
    cfg.validate()
    out = args.out or f"runs/train/{cfg.name}"
    res = train(cfg, out, resume=args.resume, progress=not args.no_progress)
    if res.val and "mean" in res.val:
        m = res.val["mean"]
        print(f"step {res.step}: mean held-out PSNR {m['psnr']:.2f} dB (noisy {m['noisy_psnr']:.2f}), "
              f"SSIM {m['ssim']:.4f} (noisy {m['noisy_ssim']:.4f}); {res.steps_per_s:.2f} it/s; "
              f"weights {res.weights}")
    return 0
