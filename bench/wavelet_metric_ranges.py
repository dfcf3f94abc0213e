"""WE and WDSI ranges (min / median / max, and the 5th/95th percentiles) over the real image folders.

These ranges are what the noise model is calibrated against: clean folders show what a noise-free
frame scores, ``real_noisy/dls_nuc`` what real fixed-pattern noise scores. Also times the metrics
on one 640x512 frame (median of repeated runs; disturbed when other jobs share the CPU).

    .venv/bin/python bench/wavelet_metric_ranges.py [--root ../shared/data/thermal] [--levels 3] [--json]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tidy.commands.metrics import read_gray  # noqa: E402
from tidy.metrics import measure, wavelet_entropy, wdsi  # noqa: E402

FOLDERS = ("clean/roadscene", "clean/infrared100", "real_noisy/dls_nuc")
SUFFIXES = {".png", ".tif", ".tiff", ".jpg", ".bmp"}


def folder_values(folder: Path, levels: int) -> dict[str, list[float]]:
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in SUFFIXES)
    we, wd, sizes = [], [], set()
    for p in files:
        img = read_gray(p)
        sizes.add(f"{img.shape[1]}x{img.shape[0]} {img.dtype}")
        we.append(wavelet_entropy(img, levels=levels))
        wd.append(wdsi(img, levels=levels))
    return {"we": we, "wdsi": wd, "files": [p.name for p in files], "sizes": sorted(sizes)}


def summary(values: list[float]) -> dict[str, float]:
    v = np.asarray(values)
    return {"min": float(v.min()), "p05": float(np.percentile(v, 5)), "median": float(np.median(v)),
            "p95": float(np.percentile(v, 95)), "max": float(v.max())}


def time_ms(fn, repeats: int = 30) -> float:
    """Median wall time of ``fn()`` in ms after one warm-up call."""
    fn()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return 1e3 * float(np.median(times))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", type=Path, default=ROOT.parent / "shared" / "data" / "thermal")
    ap.add_argument("--levels", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    result = {"levels": args.levels, "folders": {}}
    for name in FOLDERS:
        folder = args.root / name
        if not folder.is_dir():
            print(f"skip {folder}: not found", file=sys.stderr)
            continue
        vals = folder_values(folder, args.levels)
        result["folders"][name] = {"n": len(vals["we"]), "sizes": vals["sizes"],
                                   "we": summary(vals["we"]), "wdsi": summary(vals["wdsi"])}
    frame = np.random.default_rng(0).integers(0, 256, (512, 640), dtype=np.uint8)
    result["ms_640x512"] = {
        "wavelet_entropy": time_ms(lambda: wavelet_entropy(frame)),
        "wdsi": time_ms(lambda: wdsi(frame)),
        "measure (one shared DWT)": time_ms(lambda: measure(frame)),
    }
    result["machine"] = f"{platform.machine()} {platform.processor() or ''} python {platform.python_version()}".strip()

    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"WE / WDSI over real folders, J={args.levels} (min / p05 / median / p95 / max)")
    print(f"{'folder':22s} {'n':>4s}  {'WE':^42s}  {'WDSI':^42s}")
    for name, r in result["folders"].items():
        fmt = lambda s: " / ".join(f"{s[k]:.4f}" for k in ("min", "p05", "median", "p95", "max"))  # noqa: E731
        print(f"{name:22s} {r['n']:4d}  {fmt(r['we'])}  {fmt(r['wdsi'])}")
    for name, r in result["folders"].items():
        print(f"  {name}: {', '.join(r['sizes'])}")
    timing = ", ".join(f"{k} {v:.2f} ms" for k, v in result["ms_640x512"].items())
    print(f"one 640x512 uint8 frame, median of 30: {timing} ({result['machine']}; shared CPU, indicative only)")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from result import recorded

    raise SystemExit(recorded('wavelet_metric_ranges', 'WE and WDSI ranges (min / median / max, and the 5th/95th percentiles) over the real image folders')(main)())
