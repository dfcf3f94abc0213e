"""``harness denoise-bag IN OUT --topic T [--out-topic T2] [--replace] [--model lite2|lite|PATH] [--temporal] [--backend onnx|torch]``.

A thin layer over :func:`harness.bagtools.denoise_bag` (see there for what is copied, how 16-bit
frames are tone-mapped and why OUT never exists half-written).
"""

from __future__ import annotations

import argparse
import sys


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("input", metavar="IN", help="ROS1 .bag file or ROS2 bag folder (sqlite3 or mcap); only read")
    p.add_argument("output", metavar="OUT", help="output bag (.bag file for ROS1, a folder for ROS2)")
    p.add_argument("--topic", default="/flir_boson/image_raw", help="sensor_msgs/Image topic to denoise "
                   "(default: /flir_boson/image_raw)")
    p.add_argument("--out-topic", default=None, help="topic of the denoised images (default: <topic>_denoised)")
    p.add_argument("--replace", action="store_true", help="write the denoised images in place of --topic")
    p.add_argument("--model", default=None, help="TIDY weights: shipped name (lite2, lite) or a checkpoint path (default: tidy.weights.DEFAULT_MODEL, lite2)")
    p.add_argument("--temporal", action="store_true",
                   help="temporal TIDY: remove the fixed pattern learnt over the bag's frames before the network")
    p.add_argument("--backend", default="onnx", choices=("onnx", "torch"), help="inference backend (default: onnx)")
    p.add_argument("--pipeline", default="tio",
                   help="pipeline whose tonemap section maps 16-bit frames to 8 bits (default: tio)")
    p.add_argument("--force", action="store_true", help="overwrite OUT when it exists")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from harness.bagtools import denoise_bag

    res = denoise_bag(
        args.input, args.output, args.topic, out_topic=args.out_topic, replace=args.replace, model=args.model,
        backend=args.backend, temporal=args.temporal, pipeline=args.pipeline, force=args.force,
        progress=not args.no_progress and sys.stderr.isatty(),
    )
    print(res.summary())
    return 0
