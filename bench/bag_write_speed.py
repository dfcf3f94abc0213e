"""Write speed of the OdomBeyondVision-style ROS1 bag writer, separated from rendering.

Renders ``--frames`` synthetic frames once into memory (noisy + clean mono16, depth 32FC1, IMU,
ground truth), then times :func:`harness.datasets.obv.writer.write_obv_bag` on them, uncompressed and with
LZ4 chunks; also prints the render time per frame for the same frames.

    .venv/bin/python bench/bag_write_speed.py --frames 60
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=512)
    args = ap.parse_args()

    from harness.core.sequence import Sequence
    from harness.datasets.obv.writer import write_obv_bag
    from harness.datasets.synthetic.sequence import SyntheticSequence

    syn = SyntheticSequence(scene="corridor", trajectory="circle", frames=args.frames, noise="indoor_severe",
                            seed=0, width=args.width, height=args.height)
    t0 = time.perf_counter()
    frames = list(syn.frames())
    render_s = time.perf_counter() - t0

    class InMemory(Sequence):
        def __init__(self):
            for k in ("name", "dataset", "camera", "stereo", "T_imu_cam", "bit_depth", "has_imu", "has_depth", "source",
                      "n_frames"):
                setattr(self, k, getattr(syn, k))

        def frames(self, max_frames=None):
            yield from frames[:max_frames]

        def ground_truth(self):
            return syn.ground_truth()

    seq = InMemory()
    load = os.getloadavg()[0]
    print(f"{args.frames} frames {args.width}x{args.height} (noisy + clean mono16, depth 32FC1, IMU 200 Hz, GT); "
          f"load average {load:.1f} on {os.cpu_count()} CPUs")
    print(f"render: {1e3 * render_s / len(frames):.1f} ms/frame ({len(frames) / render_s:.1f} frames/s)")
    print()
    print("| bag writer | s | frames/s | MB | MB/s |")
    print("|---|---:|---:|---:|---:|")
    tmp = Path(tempfile.mkdtemp(prefix="bagspeed-"))
    try:
        for comp in ("none", "lz4"):
            out = tmp / f"seq_{comp}.bag"
            t0 = time.perf_counter()
            write_obv_bag(seq, out, compression=comp)
            dt = time.perf_counter() - t0
            mb = out.stat().st_size / 1e6
            print(f"| write_obv_bag compression={comp} | {dt:.2f} | {len(frames) / dt:.1f} | {mb:.0f} | {mb / dt:.0f} |")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from result import recorded

    raise SystemExit(recorded('bag_write_speed', 'Write speed of the OdomBeyondVision-style ROS1 bag writer, separated from rendering')(main)())
