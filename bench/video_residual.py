"""What temporal TIDY's pattern estimate leaves on the real-content pans, and what that costs the network.

The pans of ``bench/video_real.py`` (a window sliding over a real frame, its static pattern and
temporal noise from :mod:`tidy.noise.video_pattern`). Per case and trial, over the frames from ``--start``
(20) on, PSNR minus single-frame TIDY's for:

* ``tidy_video``: the estimate, then TIDY;
* ``oracle``: the true offset pattern (columns, rows, pixels, hot pixels) subtracted, then TIDY:
  what a perfect estimate would give;
* ``oracle_col``: only the true pattern's column means subtracted, then TIDY.

Then, at the last frame, the column-mean error (against the clean frame) by scale, for TIDY on the
raw frame, for ``tidy_video`` and for the corrected frame before the network: over 41 px, 9-41 px
(what the high-pass estimate cannot see and :class:`tidy.video.SmoothProfile` fits) and under
9 px; ``rest`` is the error left after the column means.

    .venv/bin/python bench/video_residual.py [--cases infrared100:1:0.3:8,roadscene:0:1.0:4] [--trials 2]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))
from machine import machine_line  # noqa: E402
from video_real import DATA  # noqa: E402

from tidy.noise.video_pattern import add_noise, video_pattern  # noqa: E402
from tidy.video_real import pan_frames, psnr  # noqa: E402


def column_scales(err: np.ndarray) -> tuple[float, float, float, float]:
    """Std of the column-mean error over 41 px, at 9-41 px and under 9 px, and of the rest."""
    from scipy.ndimage import uniform_filter1d as box

    c = err.mean(axis=0)
    c = c - c.mean()
    wide, mid = box(c, 41), box(c, 9)
    return float(wide.std()), float((mid - wide).std()), float((c - mid).std()), float((err - err.mean(axis=0)).std())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DATA)
    ap.add_argument("--cases", default="infrared100:0:0.3:8,infrared100:1:0.3:8,infrared100:1:1.0:4,roadscene:0:0.3:8",
                    help="SET:INDEX:CONTRAST:SIGMA, comma-separated (INDEX: the set's sorted files)")
    ap.add_argument("--trials", type=int, default=2)
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--start", type=int, default=20)
    args = ap.parse_args()
    if not (args.data / "clean").is_dir():
        print(f"{args.data}: no real thermal data here (clean/); pass --data", file=sys.stderr)
        return 2
    import cv2

    from tidy.denoiser import Denoiser
    from tidy.video import VideoDenoiser

    den = Denoiser.from_pretrained("lite2")
    print(machine_line(1) + "\n")
    print("| case | trial | tidy | tidy_video - tidy | oracle - tidy | oracle_col - tidy | column error >41 / 9-41 / <9 px, "
          "rest: tidy | tidy_video | corrected frame |")
    print("|---|---|---|---|---|---|---|---|---|")
    for case in filter(None, args.cases.split(",")):
        set_name, index, contrast, sigma = case.split(":")
        f = sorted((args.data / "clean" / set_name).glob("*.png"))[int(index)]
        clean = pan_frames(cv2.imread(str(f), cv2.IMREAD_GRAYSCALE), n=args.frames, contrast=float(contrast))
        h, w = clean[0].shape
        for t in range(args.trials):
            seed = 100 + t  # bench/video_real.py's trial seeds
            noisy = add_noise(clean, seed=seed, sigma=float(sigma))
            offset, _ = video_pattern(h, w, seed)
            vd = VideoDenoiser(den)
            g: dict[str, list[float]] = {"tidy": [], "video": [], "oracle": [], "oracle_col": []}
            for k, (x, c) in enumerate(zip(noisy, clean)):
                y = vd(x)
                if k < args.start:
                    continue
                z = den(x)
                base = psnr(z, c)
                g["tidy"].append(base)
                g["video"].append(psnr(y, c) - base)
                for name, p in (("oracle", offset), ("oracle_col", offset.mean(axis=0)[None, :])):
                    g[name].append(psnr(den(np.clip(np.rint(x - p), 0, 255).astype(np.uint8)), c) - base)
            err = [column_scales(a.astype(np.float64) - c) for a in (z, y, vd.fpn.correct(x))]
            cells = " | ".join("%.2f / %.2f / %.2f, %.2f" % e for e in err)
            print(f"| pan {set_name}/{f.stem} c{contrast} s{sigma} | {t} | {np.mean(g['tidy']):.2f} | "
                  f"{np.mean(g['video']):+.2f} | {np.mean(g['oracle']):+.2f} | {np.mean(g['oracle_col']):+.2f} | {cells} |",
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from result import recorded

    raise SystemExit(recorded('video_residual', "What temporal TIDY's pattern estimate leaves on the real-content pans, and what that costs the network")(main)())
