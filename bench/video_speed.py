"""What temporal TIDY adds to single-frame TIDY: milliseconds per 640x512 frame and frames to converge.

* **Cost**: :meth:`tidy.video.FpnEstimator.step` (motion gate, update, correction) on uint8 640x512
  frames of the synthetic corridor (tone-mapped like the tio pipeline), median and max over
  ``--frames`` frames, threads as given. The target is at most 3 ms more than TIDY per frame.
* **Convergence**: frames until the high-pass column pattern left in the corrected frame (against the
  clean frame) is within 1.5x of its settled value (the mean over the last third), from a cold start
  and after the independent camera's NUC jump (``indep_v1_nuc`` at 4 s).

    .venv/bin/python bench/video_speed.py [--frames 150] [--threads 2] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from machine import machine_info  # bench/machine.py (bench/ is on sys.path when run as a script)  # noqa: E402


def frames8(noise: str, n: int, width: int = 640, height: int = 512, scene: str = "corridor"):
    """(noisy uint8, clean uint8, t_s) of a synthetic sequence, both with the noisy first frame's range."""
    from harness.datasets.synthetic.sequence import SyntheticSequence
    from tidy.tonemap import fixed_range

    seq = SyntheticSequence(scene, "circle", frames=n, noise=noise, width=width, height=height)
    out, rng = [], None
    for fr in seq.frames():
        if rng is None:
            lo, hi = np.percentile(fr.image, [0.5, 99.5])
            rng = (lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo))
            clo, chi = np.percentile(fr.clean, [0.5, 99.5])
            crng = (clo - 0.05 * (chi - clo), chi + 0.05 * (chi - clo))
        out.append((fixed_range(fr.image, *rng), fixed_range(fr.clean, *crng), fr.t_ns * 1e-9))
    return out


def column_residual(img, clean) -> float:
    """Std of the high-pass (9-column) part of the column means of (image - clean)."""
    import cv2

    e = np.asarray(img, np.float32) - clean.astype(np.float32)
    c = e.mean(axis=0).reshape(1, -1)
    return float(np.std(c - cv2.blur(c, (9, 1), borderType=cv2.BORDER_REFLECT)))


def converge_frames(res: list[float], start: int = 0, settled: float | None = None) -> int:
    """Frames from ``start`` until ``res`` is within 1.5x of ``settled`` (default: its last third's mean)."""
    settled = float(np.mean(res[-len(res) // 3:])) if settled is None else settled
    return next((k - start for k in range(start, len(res)) if res[k] < 1.5 * settled), len(res) - start)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    import cv2

    from tidy.video import FpnEstimator

    cv2.setNumThreads(args.threads)
    info = machine_info(args.threads, ("numpy", "cv2"))
    seq = frames8("indoor_severe", args.frames)
    est = FpnEstimator()
    ms, res = [], []
    for noisy, clean, _ in seq:
        t = time.perf_counter()
        y = est.step(noisy)
        ms.append((time.perf_counter() - t) * 1e3)
        res.append(column_residual(y, clean))
    raw = [column_residual(n, c) for n, c, _ in seq]
    cold = converge_frames(res)
    nuc = frames8("indep_v1_nuc", 200, scene="corridor")  # NUCs at 4 s (frame 90) and 8 s (frame 210, not reached)
    est2 = FpnEstimator()
    res2 = [column_residual(est2.step(n), c) for n, c, _ in nuc]
    jump_at = next(k for k, (_, _, t) in enumerate(nuc) if t >= 4.0)  # the camera clock starts at power-on, t = 0
    after = converge_frames(res2, jump_at, settled=float(np.mean(res2[jump_at - 30 : jump_at])))
    out = {
        "machine": info,
        "step_ms_median": float(np.median(ms[1:])), "step_ms_max": float(np.max(ms[1:])),
        "column_residual_raw": float(np.mean(raw)), "column_residual_settled": float(np.mean(res[-len(res) // 3:])),
        "converge_frames_cold": int(cold), "converge_frames_after_nuc": int(after), "jumps_detected": int(est2.jumps),
        "moving_frames": int(est.updates), "frames": len(seq),
    }
    print("# Temporal TIDY: cost and convergence (640x512)\n")
    print("machine: " + ", ".join(f"{k}={v}" for k, v in info.items()) + "\n")
    print(f"  FpnEstimator.step       {out['step_ms_median']:.2f} ms median, {out['step_ms_max']:.2f} ms max "
          f"({len(ms) - 1} frames, {args.threads} threads)")
    print(f"  column pattern left     {out['column_residual_raw']:.2f} -> {out['column_residual_settled']:.2f} grey levels "
          "(high-pass column means of the error, indoor_severe)")
    print(f"  converges in            {cold} frames from a cold start; {after} frames after a NUC jump back to "
          f"1.5x the residual before it (indep_v1_nuc, {est2.jumps} jump(s) detected)")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from result import recorded

    raise SystemExit(recorded('video_speed', 'What temporal TIDY adds to single-frame TIDY: milliseconds per 640x512 frame and frames to converge')(main)())
