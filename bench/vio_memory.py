"""Memory and window size of the VIO (harness.vo.vio) over a long run: the fixed-lag window keeps them flat.

A synthetic sequence (default 2000 frames at 320x256, 30 frames/s, noise-free frames, the simulated
IMU with its noise) goes through the KLT tracker and the VIO; every ``--every`` frames it prints the
process's resident memory, the keyframes and landmarks in the smoother's window, the IMU samples
held and the back-end's update time.

    .venv/bin/python bench/vio_memory.py
    .venv/bin/python bench/vio_memory.py --frames 600 --width 640 --height 512
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=2000)
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=256)
    ap.add_argument("--every", type=int, default=250)
    ap.add_argument("--trajectory", default="eight")
    args = ap.parse_args()

    from harness.datasets.synthetic.imu_sim import ImuNoiseConfig, stated_noise
    from harness.datasets.synthetic.sequence import SyntheticSequence
    from harness.vo.klt import KLTConfig, KLTTracker
    from harness.vo.odometry import OdometryConfig
    from harness.vo.vio import Vio, VioConfig
    from tidy.tonemap import fixed_range

    seq = SyntheticSequence(scene="corridor", trajectory=args.trajectory, frames=args.frames, noise="clean",
                            width=args.width, height=args.height, seed=0)
    s = args.width / 640
    tracker = KLTTracker(KLTConfig(max_features=150), seq.T_imu_cam)
    front = OdometryConfig(init_parallax_px=25.0 * s, init_static_px=1.0 * s, kf_parallax_px=12.0 * s)
    vio = Vio(VioConfig(kf_parallax_px=20.0 * s), seq.camera, seq.T_imu_cam, stated_noise(ImuNoiseConfig()), front)
    load = os.getloadavg()[0]
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, load average {load:.1f}")
    print(f"synthetic corridor/{args.trajectory} {args.width}x{args.height}, {args.frames} frames, clean frames, noisy IMU")
    print()
    print("| frame | RSS [MB] | keyframes in window | landmarks | IMU samples held | update ms (median since last row) | re-inits |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    lo = hi = None
    last = 0
    for i, fr in enumerate(seq.frames()):
        if lo is None:
            lo, hi = np.percentile(fr.image, [0.5, 99.5])
            lo, hi = lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo)
        vio.step(tracker.track(fixed_range(fr.image, lo, hi), seq.camera, fr.t_ns, fr.imu), fr.imu)
        if (i + 1) % args.every == 0 or i + 1 == args.frames:
            u = vio.stats.update_ms[last:]
            last = len(vio.stats.update_ms)
            med = f"{np.median(u):.1f}" if u else "-"
            kfs, lms = vio.window()
            print(f"| {i + 1} | {rss_mb():.0f} | {kfs} | {lms} | {len(vio.buf)} | {med} | "
                  f"{vio.result().reinitialisations} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from result import recorded

    raise SystemExit(recorded('vio_memory', 'Memory and window size of the VIO (harness.vo.vio) over a long run: the fixed-lag window keeps them flat')(main)())
