"""Does a denoiser harm nearly clean frames? PSNR and corner count after it, at faint noise levels.

After the temporal fixed-pattern estimate (``tidy.video``) the network sees nearly clean frames,
so a denoiser that is good at heavy noise but has a low ceiling, or smooths texture away, hurts
tracking there. For held-out clean images (``tidy.data`` split, never trained on) plus Gaussian
noise of sigma 0, 1, 2, 4, 8 grey levels, this prints the input's and the output's PSNR against
the clean image, the mean Sobel gradient magnitude of the output over the clean image's, and the
Shi-Tomasi corner count (quality 0.01, min distance 7 px, as KLT picks them) over the clean
image's. A denoiser that does no harm has output PSNR >= input PSNR and ratios near 1.

    .venv/bin/python bench/faint_noise.py [--model lite] [--model v2=path.pt] [--max-images 8]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from machine import machine_line  # noqa: E402


def grad_mean(x: np.ndarray) -> float:
    import cv2

    x = x.astype(np.float32)
    return float(np.mean(np.abs(cv2.Sobel(x, cv2.CV_32F, 1, 0))) + np.mean(np.abs(cv2.Sobel(x, cv2.CV_32F, 0, 1))))


def corners(x: np.ndarray) -> int:
    import cv2

    p = cv2.goodFeaturesToTrack(x, 4000, 0.01, 7)
    return 0 if p is None else len(p)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=os.environ.get("TIDY_SHARED_THERMAL", str(ROOT.parent / "shared" / "data" / "thermal")))
    ap.add_argument("--model", action="append", default=None, help="lite, a weights PATH or LABEL=PATH (repeatable)")
    ap.add_argument("--max-images", type=int, default=8)
    ap.add_argument("--sigmas", default="0,1,2,4,8", help="Gaussian noise sigmas in grey levels")
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    from tidy.weights import DEFAULT_MODEL

    models = args.model or [DEFAULT_MODEL]

    from tidy.data import held_out_files, load_image
    from tidy.denoiser import Denoiser
    from tidy.metrics import psnr

    folders = [Path(args.data) / f for f in ("clean/roadscene", "clean/infrared100")]
    if not all(f.is_dir() for f in folders):
        print(f"error: {args.data}: clean/roadscene and clean/infrared100 not found", file=sys.stderr)
        return 2
    files = held_out_files(folders)
    if args.max_images:
        files = [files[i] for i in np.linspace(0, len(files) - 1, min(args.max_images, len(files))).astype(int)]
    cleans = [load_image(f) for f in files]
    print(machine_line(args.threads))
    print(f"{len(cleans)} held-out clean images; Gaussian noise seeded per image and sigma\n")
    print("| model | sigma | PSNR in | PSNR out | gradient ratio | corner ratio |")
    print("|---|---:|---:|---:|---:|---:|")
    for spec in models:
        label, path = spec.split("=", 1) if "=" in spec else (spec, spec)
        den = Denoiser.from_pretrained(path, threads=args.threads)
        for sig in [float(s) for s in args.sigmas.split(",")]:
            rows = []
            for i, c in enumerate(cleans):
                rng = np.random.default_rng([i, int(sig * 100)])
                n = np.clip(c.astype(np.float32) + rng.normal(0.0, sig, c.shape), 0, 255).round().astype(np.uint8)
                y = den(n)
                rows.append((min(psnr(n, c), 99.0), psnr(y, c), grad_mean(y) / grad_mean(c), corners(y) / max(corners(c), 1)))
            r = np.mean(rows, axis=0)
            pin = "inf" if sig == 0 else f"{r[0]:.2f}"
            print(f"| {label} | {sig:g} | {pin} | {r[1]:.2f} | {r[2]:.3f} | {r[3]:.3f} |")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from result import recorded

    raise SystemExit(recorded('faint_noise', 'Does a denoiser harm nearly clean frames? PSNR and corner count after it, at faint noise levels')(main)())
