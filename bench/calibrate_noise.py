"""Calibrate the noise presets against real NUC-less images with the no-reference metrics.

For every preset in ``tidy.noise.NOISE_PRESETS`` this simulates noisy raw frames from clean
radiometric inputs, tone-maps them (Fieldscale and 1-99 % percentile), and prints Wavelet Entropy
(WE) and WDSI (min / median / max over the images) next to the same figures for the real noisy
images in ``real_noisy/dls_nuc`` (real uncooled-detector images with heavy column FPN, already
8-bit) and for the clean inputs themselves.

Clean radiometric inputs:
* ``clean/roadscene`` and ``clean/infrared100`` 8-bit frames mapped linearly from 0..255 to a
  low-contrast indoor range (default 20..28 C) and converted with :func:`celsius_to_raw`;
* the four ``raw16/ms2_sample`` FLIR frames (real raw counts, outdoor).

Each image gets its own simulated camera (seed = image index), observed once at t = 0 s, i.e.
``initial_time_since_nuc_s`` after its last NUC.

Usage:
    .venv/bin/python bench/calibrate_noise.py [--images 40] [--presets indoor_severe ...]
        [--lo-c 20 --hi-c 28] [--contrast stretch|fixed] [--data ../shared/data/thermal]

"in-range" counts the simulated images whose WE *and* WDSI both lie inside the real images'
[min, max]. With only 12 real images, a 13th image drawn from the same distribution would fall
outside their range with probability about 2/13 per metric, so 100 % is not the bar; the medians
and the bulk are.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tidy.metrics import wavelet_entropy, wdsi  # noqa: E402
from tidy.noise import NOISE_PRESETS, SimulatedCamera  # noqa: E402
from tidy.radiometry import celsius_to_raw  # noqa: E402
from tidy.tonemap import fieldscale, percentile  # noqa: E402

DEFAULT_DATA = Path(os.environ.get("TIDY_SHARED_THERMAL", ROOT.parent / "shared" / "data" / "thermal"))
TONEMAPS = {"fieldscale": fieldscale, "percentile": percentile}


def read_gray(path: Path) -> np.ndarray:
    import cv2

    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise SystemExit(f"calibrate_noise: cannot read {path}")
    return img[..., 0] if img.ndim == 3 else img


def clean_inputs(
    data: Path, n_images: int, lo_c: float, hi_c: float, contrast: str = "stretch"
) -> list[tuple[str, np.ndarray]]:
    """(name, clean raw counts uint16 [H, W]) for the calibration inputs.

    ``contrast="fixed"`` maps 8-bit 0..255 to ``lo_c..hi_c``; ``"stretch"`` maps each image's own
    1st..99th percentile to ``lo_c..hi_c`` (linear, extrapolated beyond), so every scene spans the
    same indoor temperature range whatever the 8-bit frame's own contrast was.
    """
    out = []
    for sub in ("clean/roadscene", "clean/infrared100"):
        files = sorted((data / sub).glob("*.png"))
        # Spread the picks over each folder rather than taking its first files.
        idx = np.linspace(0, len(files) - 1, min(n_images, len(files))).round().astype(int)
        for i in np.unique(idx):
            u8 = read_gray(files[i]).astype(np.float64)
            a, b = (0.0, 255.0) if contrast == "fixed" else tuple(np.percentile(u8, [1, 99]))
            celsius = lo_c + (hi_c - lo_c) * (u8 - a) / max(b - a, 1.0)
            out.append((f"{sub}/{files[i].name}", np.round(celsius_to_raw(celsius)).astype(np.uint16)))
    for f in sorted((data / "raw16/ms2_sample").glob("*.png")):
        out.append((f"raw16/ms2_sample/{f.name}", read_gray(f).astype(np.uint16)))
    return out


def metrics(img: np.ndarray) -> tuple[float, float]:
    return wavelet_entropy(img), wdsi(img)


def summary(values: list[tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
    v = np.asarray(values)
    return np.percentile(v[:, 0], [0, 50, 100]), np.percentile(v[:, 1], [0, 50, 100])


def fmt(we: np.ndarray, wd: np.ndarray) -> str:
    return f"{we[0]:.3f} {we[1]:.3f} {we[2]:.3f}   {wd[0]:.3f} {wd[1]:.3f} {wd[2]:.3f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA, help="the shared thermal data folder")
    ap.add_argument("--images", type=int, default=40, help="clean images per 8-bit folder")
    ap.add_argument("--presets", nargs="*", default=list(NOISE_PRESETS), help="presets to simulate")
    ap.add_argument("--lo-c", type=float, default=20.0, help="Celsius of 8-bit value 0")
    ap.add_argument("--hi-c", type=float, default=28.0, help="Celsius of 8-bit value 255")
    ap.add_argument("--contrast", choices=("stretch", "fixed"), default="stretch",
                    help="8-bit -> Celsius: each image's 1..99 %% percentiles (stretch) or 0..255 (fixed) to lo..hi")
    ap.add_argument("--save", type=Path, default=None, help="write a PNG mosaic of simulated frames here")
    args = ap.parse_args(argv)

    if not (args.data / "real_noisy/dls_nuc").is_dir():
        print(f"calibrate_noise: no real_noisy/dls_nuc under {args.data}", file=sys.stderr)
        return 1
    real = [read_gray(f) for f in sorted((args.data / "real_noisy/dls_nuc").glob("*.png"))]
    inputs = clean_inputs(args.data, args.images, args.lo_c, args.hi_c, args.contrast)
    print(f"{len(real)} real noisy images; {len(inputs)} clean inputs "
          f"(8-bit mapped to {args.lo_c:g}..{args.hi_c:g} C [{args.contrast}], plus MS2 raw16)")  # fmt: skip
    print(f"{'source':<28} {'tonemap':<11} {'WE min  med   max':<20}   {'WDSI min med   max':<20}  in-range")
    rwe, rwd = summary([metrics(im) for im in real])
    print(f"{'real_noisy/dls_nuc (8-bit)':<28} {'as stored':<11} {fmt(rwe, rwd)}")

    def in_range(vals: list[tuple[float, float]]) -> str:
        v = np.asarray(vals)
        ok = (v[:, 0] >= rwe[0]) & (v[:, 0] <= rwe[2]) & (v[:, 1] >= rwd[0]) & (v[:, 1] <= rwd[2])
        return f"{int(ok.sum())}/{len(v)}"

    for tm_name, tm in TONEMAPS.items():
        vals = [metrics(tm(raw)) for _, raw in inputs]
        we, wd = summary(vals)
        print(f"{'clean inputs':<28} {tm_name:<11} {fmt(we, wd)}  {in_range(vals)}")
    mosaic = []
    for preset in args.presets:
        for tm_name, tm in TONEMAPS.items():
            vals = []
            for i, (_, raw) in enumerate(inputs):
                cam = SimulatedCamera(preset, raw.shape[0], raw.shape[1], seed=i)
                out = tm(cam.apply(raw, 0.0))
                vals.append(metrics(out))
                if args.save is not None and tm_name == "fieldscale" and preset == args.presets[-1] and i % 4 == 0:
                    mosaic.append(out)
            we, wd = summary(vals)
            print(f"{preset:<28} {tm_name:<11} {fmt(we, wd)}  {in_range(vals)}")
    if args.save is not None and mosaic:
        import cv2

        tiles = [cv2.resize(m, (320, 256)) for m in mosaic[:12]]
        while len(tiles) % 4:
            tiles.append(np.zeros_like(tiles[0]))
        cv2.imwrite(str(args.save), np.vstack([np.hstack(tiles[i : i + 4]) for i in range(0, len(tiles), 4)]))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from result import recorded

    raise SystemExit(recorded('calibrate_noise', 'Calibrate the noise presets against real NUC-less images with the no-reference metrics')(main)())
