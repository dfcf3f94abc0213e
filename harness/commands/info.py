"""``harness info --seq NAME``: frames, resolution, bit depth, duration, GT length, IMU rate."""

from __future__ import annotations

import argparse
import json


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seq", required=True, help="sequence name, alias, dataset/sequence, or a bag/folder path")
    p.add_argument("--dataset", help="dataset holding the sequence (when the name is ambiguous)")
    p.add_argument("--root", help="read the data under DIR instead of the configured roots")
    p.add_argument("--topic", help="image topic of a generic bag given by path")
    p.add_argument("--json", action="store_true", help="print JSON")


def run(args: argparse.Namespace) -> int:
    from harness.core.sequence import NO_GT_REASON
    from harness.datasets import open_sequence

    opts = {"image_topic": args.topic} if args.topic else {}
    bar = _progress()
    if bar is not None:
        opts["progress"] = bar
    seq = open_sequence(args.seq, dataset=args.dataset, root=args.root, **opts)
    info = seq.info()
    d = info.as_dict()
    cam = seq.camera
    d["gt_frame"] = getattr(seq, "gt_frame", "camera" if info.gt_poses else None)
    d["intrinsics"] = {"fx": cam.fx, "fy": cam.fy, "cx": cam.cx, "cy": cam.cy, "dist": cam.dist.tolist()}
    if args.json:
        print(json.dumps(d, indent=1))
        return 0

    def f(v, fmt="{:.3f}", none="-"):
        return none if v is None else fmt.format(v)

    print(f"{info.dataset}/{info.name}  ({info.source})")
    print(f"  frames      {f(info.frames, '{}')}")
    print(f"  resolution  {info.width}x{info.height}, {info.bit_depth}-bit")
    print(f"  duration    {f(info.duration_s)} s")
    print(f"  intrinsics  fx {cam.fx:.2f} fy {cam.fy:.2f} cx {cam.cx:.2f} cy {cam.cy:.2f} dist {list(map(float, cam.dist))}")
    if info.gt_poses:
        src = getattr(seq, "gt_source", None)
        print(f"  GT          {info.gt_poses} poses, {f(info.gt_length_m)} m (poses of: {d['gt_frame']})"
              + (f" from {src}" if src and src != str(info.source) else ""))
    else:
        print(f"  GT          no GT: {info.gt_missing or NO_GT_REASON}")
    print(f"  IMU         {f(info.imu_rate_hz, '{:.1f}')} Hz")
    print(f"  depth GT    {'yes' if info.has_depth else 'no'}; stereo {'yes' if info.has_stereo else 'no'}")
    return 0


def _progress():
    """A tqdm progress callback for first-use generation, or None when tqdm is missing."""
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    state = {}

    def cb(done: int, total: int) -> None:
        if "bar" not in state:
            state["bar"] = tqdm(total=total, desc="generating", unit="frame", leave=False)
        state["bar"].n = done
        state["bar"].refresh()
        if done >= total:
            state["bar"].close()

    return cb
