"""Milliseconds per 640x512 frame for every tone map of :mod:`tidy.tonemap` (16-bit raw -> uint8).

Tone maps: ``minmax``, ``percentile`` (1-99 %), ``fixed`` (the frame's 1-99 % range, computed once),
``fieldscale`` (the authors' defaults, CLAHE on), ``fieldscale`` with ``clahe=False``, and
``fieldscale_video`` (grid smoothing across calls, CLAHE off). Every tone map gets the same raw
frame (the 16-bit scene of ``tests/test_tonemap.py``: a smooth sin/cos field, sensor noise and a warm
object; ``--bits 14`` for 14-bit counts in uint16) and is timed as the median (and min) over
``--repeats`` calls after ``--warmup`` calls. OpenCV's threads (resize, CLAHE) are set to
``--threads``; the rest is single-threaded numpy.

This replaces the old ``test_fieldscale_speed_640x512`` test (it asserted a best-of-5 under 50 ms,
which only measured how busy the shared machine was).

    .venv/bin/python bench/tonemap_speed.py [--repeats 50] [--warmup 3] [--threads 2] [--bits 16|14]
        [--json out.json]

Numbers are disturbed when other jobs share the CPU; the machine's load average is printed.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from machine import machine_info as _machine_info  # bench/machine.py (bench/ is on sys.path when run as a script)

H, W = 512, 640


def machine_info(threads: int) -> dict:
    return _machine_info(threads, ("numpy", "cv2"))


def raw_frame(h: int = H, w: int = W, seed: int = 0, bits: int = 16) -> np.ndarray:
    """The raw scene of ``tests/test_tonemap.py`` (``raw_scene``) at ``h`` x ``w``: uint16 counts."""
    r = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w]
    x = 3000 + 300 * np.sin(xx / 13.0) * np.cos(yy / 17.0) + 20 * r.standard_normal((h, w))
    x[h // 3 : h // 2, w // 4 : w // 2] += 600  # a warm object
    if bits == 14:
        x = x * (2**14 - 1) / 65535 + 2000
    return np.round(x).astype(np.uint16)


def time_fn(fn, raw: np.ndarray, repeats: int, warmup: int) -> list[float]:
    """Call times in seconds, after ``warmup`` untimed calls."""
    for _ in range(warmup):
        fn(raw)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn(raw)
        times.append(time.perf_counter() - t)
    return times


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=50, help="timed calls per tone map (default 50)")
    ap.add_argument("--warmup", type=int, default=3, help="untimed calls first (default 3)")
    ap.add_argument("--threads", type=int, default=2, help="OpenCV threads (default 2, this machine's cores)")
    ap.add_argument("--bits", type=int, choices=[16, 14], default=16, help="raw counts: 16-bit or 14-bit")
    ap.add_argument("--json", default=None, help="also write the results to this JSON file")
    args = ap.parse_args()

    import cv2

    from tidy.tonemap import make_tonemap

    cv2.setNumThreads(args.threads)
    info = machine_info(args.threads)
    raw = raw_frame(bits=args.bits)
    lo, hi = (float(v) for v in np.percentile(raw, [1, 99]))
    cases = [
        ("minmax", make_tonemap("minmax")),
        ("percentile 1-99", make_tonemap("percentile")),
        ("fixed range", make_tonemap("fixed", lo=lo, hi=hi)),
        ("fieldscale", make_tonemap("fieldscale")),
        ("fieldscale no CLAHE", make_tonemap("fieldscale", clahe=False)),
        ("fieldscale_video", make_tonemap("fieldscale_video")),
    ]

    print(f"# Tone-map speed at {W}x{H} ({args.bits}-bit raw scene, uint16)\n")
    print("machine: " + ", ".join(f"{k}={v}" for k, v in info.items()) + "\n")
    rows = []
    for name, fn in cases:
        times = time_fn(fn, raw, args.repeats, args.warmup)
        med, best = float(np.median(times)), float(np.min(times))
        rows.append({"tonemap": name, "ms": 1e3 * med, "min_ms": 1e3 * best, "fps": 1.0 / med, "runs": len(times)})
        print(f"  {name:20s} {1e3 * med:8.2f} ms  ({len(times)} runs)", file=sys.stderr, flush=True)
    print("| tone map | ms/frame (median) | min ms | frames/s | runs |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for r in rows:
        print(f"| {r['tonemap']} | {r['ms']:.2f} | {r['min_ms']:.2f} | {r['fps']:.0f} | {r['runs']} |")
    info["loadavg_end"] = [round(x, 2) for x in os.getloadavg()]
    print(f"\nload average at the end: {info['loadavg_end']} (on {info['logical_cores']} cores)")
    if args.json:
        Path(args.json).write_text(json.dumps({"machine": info, "size": [H, W], "bits": args.bits, "results": rows},
                                              indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from result import recorded

    raise SystemExit(recorded('tonemap_speed', 'Milliseconds per 640x512 frame for every tone map of :mod:`tidy.tonemap` (16-bit raw -> uint8)')(main)())
