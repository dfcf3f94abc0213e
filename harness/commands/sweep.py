"""``harness sweep --pipeline tio --seqs A,B | --dataset obv [--split test] --variants ... --out DIR [--workers K] [--ray [ADDRESS]]``."""

from __future__ import annotations

import argparse
import sys

from harness.commands._args import comma_list


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--pipeline", required=True, help="pipeline preset (tio, depth, ...) or a pipeline YAML")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--seqs", help="comma-separated sequence names, aliases or paths")
    g.add_argument("--dataset", help="every registered sequence of this dataset")
    p.add_argument("--split", help="with --dataset: only the sequences of this split (e.g. test)")
    p.add_argument("--root", help="dataset root folder (overrides datasets.yaml)")
    p.add_argument("--variants", help="comma-separated variants (default: the pipeline's)")
    p.add_argument("--trials", type=int, help="odometry trials per sequence (default: the pipeline's)")
    p.add_argument("--seed", type=int, help="base seed")
    p.add_argument("--max-frames", type=int, help="stop each sequence after this many frames")
    p.add_argument("--out", required=True, help="sweep folder: units/, sweep.md, sweep.csv, sweep.json, sweep.png")
    p.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    p.add_argument("--ray", nargs="?", const="", default=None, metavar="ADDRESS",
                   help="run on Ray: alone, a local Ray; with an address, join that cluster")
    p.add_argument("--sinks", action="store_true", help="also write each sequence's Rerun/MCAP recordings")


def run(args: argparse.Namespace) -> int:
    from harness.errors import HarnessUsageError
    from harness.sweep import SweepConfig, check_request, dataset_sequences, run_sweep

    if args.split and not args.dataset:
        raise HarnessUsageError("--split needs --dataset")
    seqs = comma_list(args.seqs) if args.seqs else dataset_sequences(args.dataset, args.split)
    variants = comma_list(args.variants) if args.variants else None
    cfg = SweepConfig(pipeline=args.pipeline, sequences=seqs, out=args.out, dataset=args.dataset, root=args.root,
                      variants=variants, trials=args.trials, seed=args.seed, max_frames=args.max_frames,
                      sinks=bool(args.sinks), workers=args.workers, ray=args.ray)  # fmt: skip
    check_request(cfg)  # a bad pipeline, variant or sequence: one line, exit 1, before anything starts
    where = "Ray" + (f" at {args.ray}" if args.ray else " (local)") if args.ray is not None else \
        f"{args.workers or 'one per core'} worker(s)"

    def progress(done: int, total: int, key: str, state: str) -> None:
        print(f"[{done}/{total}] {key}: {state}", file=sys.stderr, flush=True)

    print(f"sweep: {args.pipeline} on {len(seqs)} sequence(s), {where}", file=sys.stderr)
    res = run_sweep(cfg, progress=progress)
    from pathlib import Path

    print(Path(args.out, "sweep.md").read_text())
    if res.skipped:
        print(f"reused {len(res.skipped)} finished unit(s): {', '.join(res.skipped)}")
    print(f"tables: {args.out}/sweep.md, sweep.csv, sweep.json, sweep.png")
    return 1 if res.failed() else 0
