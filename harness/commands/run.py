"""``harness run PIPELINE [--seq NAME] ...``: a thin layer over :func:`harness.run`."""

from __future__ import annotations

import argparse
import sys

from harness.commands._args import comma_list


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("pipeline", help="pipeline preset (tio, depth, ...) or a path to a pipeline YAML")
    p.add_argument("--seq", default=None,
                   help="sequence name or alias from datasets.yaml (default: the embedded synthetic corridor "
                        "with indoor_severe noise, synthetic/corridor_circle)")
    p.add_argument("--dataset", default=None, help="dataset name, when the sequence name is ambiguous")
    p.add_argument("--root", default=None, help="dataset root folder (overrides datasets.yaml)")
    p.add_argument("--topic", default=None, help="image topic of a generic bag given by path")
    p.add_argument("--require-gt", action="store_true",
                   help="fail at once (saying why) when the sequence has no ground truth")
    p.add_argument("--variants", default=None,
                   help="comma-separated variants to compare (default: the pipeline's, e.g. none,tidy)")
    p.add_argument("--max-frames", type=int, default=None, help="stop after this many frames")
    p.add_argument("--trials", type=int, default=None, help="perturbation trials: seeds and an input dither through the front-end (median and min-max reported)")
    p.add_argument("--compare", default=None, metavar="REFS",
                   help="the reference variants each variant is compared with (comma-separated), or 'all' for "
                        "every pair (default: the pipeline's compare.references, none and tidy)")
    p.add_argument("--out", default="runs", help="folder for run outputs (default: ./runs)")
    p.add_argument("--seed", type=int, default=None, help="base seed for RANSAC trials")
    p.add_argument("--no-rerun", action="store_true", help="do not write recording.rrd")
    p.add_argument("--no-mcap", action="store_true", help="do not write recording.mcap")
    p.add_argument("--spawn", action="store_true", help="open the Rerun viewer live")
    p.add_argument("--lossless", action="store_true", help="log images losslessly (default: JPEG)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-prefetch", action="store_true",
                   help="read and denoise each frame only after the previous one is tracked (no background thread)")


def run(args: argparse.Namespace) -> int:
    from harness.pipeline import load_pipeline
    from harness.runner import run as run_pipeline

    cfg = load_pipeline(args.pipeline)
    variants = comma_list(args.variants, "--variants") if args.variants else None
    compare = None
    if args.compare is not None:
        compare = "all" if args.compare.strip() == "all" else comma_list(args.compare, "--compare")
    sinks = [s.name for s in cfg.sinks]
    if args.no_rerun and "rerun" in sinks:
        sinks.remove("rerun")
    if args.no_mcap and "mcap" in sinks:
        sinks.remove("mcap")
    sink_params = {k: v for k, v in {"rerun": {"spawn": bool(args.spawn), "lossless": bool(args.lossless)},
                                     "mcap": {"lossless": bool(args.lossless)}}.items() if k in sinks}
    result = run_pipeline(
        cfg, args.seq, dataset=args.dataset, root=args.root, variants=variants, max_frames=args.max_frames,
        trials=args.trials, out=args.out, sinks=sinks, sink_params=sink_params,
        progress=not args.no_progress and sys.stderr.isatty(), seed=args.seed, prefetch=not args.no_prefetch,
        sequence_options={"image_topic": args.topic} if args.topic else None, require_gt=args.require_gt,
        compare=compare,
    )
    print(result.table())
    if result.warnings:
        print("warnings: " + ", ".join(f"{k}={v}" for k, v in result.warnings.items()))
    print(f"run folder: {result.out_dir}")
    return 0
