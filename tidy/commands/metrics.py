"""``tidy metrics IMAGE... [--ref CLEAN...] [--levels J] [--json]``: WE, WDSI (and PSNR, SSIM).

Reads 8-bit and 16-bit (and float) PNG/TIFF as stored (``cv2.IMREAD_UNCHANGED``); colour images are
converted to gray. References pair with images by order. Prints one row per image and a mean row,
or a JSON document with ``--json`` (an infinite PSNR, for identical images, is written as null).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from tidy.errors import TidyError, TidyUsageError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("images", nargs="+", metavar="IMAGE", help="images to measure (PNG/TIFF, 8/16-bit)")
    parser.add_argument("--ref", nargs="+", metavar="CLEAN", default=None,
                        help="clean references, one per IMAGE in the same order; adds PSNR and SSIM")
    parser.add_argument("--levels", type=int, default=3, metavar="J", help="Haar levels J for WE and WDSI (default 3)")
    parser.add_argument("--gamma", type=float, default=1.0, help="WE power transform (default 1; not given in the paper)")
    parser.add_argument("--data-range", type=float, default=None,
                        help="PSNR/SSIM peak value (default by the reference's dtype: 255, 65535, or 1.0 for float)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")


def read_gray(path: str | Path) -> np.ndarray:
    """Read an image file as a 2-D array in its stored dtype (uint8, uint16 or float)."""
    import cv2

    p = Path(path)
    if not p.is_file():
        raise TidyError(f"{p}: no such file")
    img = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
    if img is None or img.size == 0:
        raise TidyError(f"{p}: cannot read as an image (corrupt or unsupported format)")
    if img.ndim == 3:
        if img.shape[2] == 1:
            img = img[..., 0]
        elif img.shape[2] in (3, 4):
            code = cv2.COLOR_BGR2GRAY if img.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
            img = cv2.cvtColor(img, code)
        else:
            raise TidyError(f"{p}: unsupported channel count {img.shape[2]}")
    if img.ndim != 2:
        raise TidyError(f"{p}: unsupported image shape {img.shape}")
    return img


def _fmt(v: float | None, digits: int) -> str:
    if v is None:
        return "-"
    if math.isinf(v):
        return "inf"
    return f"{v:.{digits}f}"


def _json_value(v: float | None) -> float | None:
    return None if v is None or not math.isfinite(v) else v


def run(args: argparse.Namespace) -> int:
    from tidy.metrics import check_levels, measure

    if args.levels < 1:
        raise TidyUsageError(f"--levels must be >= 1, got {args.levels}")
    refs = args.ref
    if refs is not None and len(refs) != len(args.images):
        raise TidyUsageError(f"got {len(args.images)} images but {len(refs)} references; they pair by order")

    rows = []
    for i, path in enumerate(args.images):
        img = read_gray(path)
        ref = None
        if refs is not None:
            ref = read_gray(refs[i])
            if ref.shape != img.shape:
                raise TidyError(f"{path}: size {img.shape[1]}x{img.shape[0]} differs from reference "
                                f"{refs[i]} ({ref.shape[1]}x{ref.shape[0]})")
            if args.data_range is None and ref.dtype != img.dtype:
                raise TidyError(f"{path}: dtype {img.dtype} differs from reference {refs[i]} ({ref.dtype}); "
                                "pass --data-range")
        check_levels(img.shape[0], img.shape[1], args.levels, str(path))
        m = measure(img, ref, levels=args.levels, gamma=args.gamma, data_range=args.data_range)
        rows.append({"file": str(path), "we": m.we, "wdsi": m.wdsi, "psnr": m.psnr, "ssim": m.ssim})

    keys = ["we", "wdsi"] + (["psnr", "ssim"] if refs is not None else [])
    mean = {k: float(np.mean([r[k] for r in rows])) for k in keys}

    if args.json:
        doc = {
            "levels": args.levels,
            "gamma": args.gamma,
            "images": [{"file": r["file"], **{k: _json_value(r[k]) for k in keys}} for r in rows],
            "mean": {k: _json_value(v) for k, v in mean.items()},
        }
        json.dump(doc, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0

    digits = {"we": 4, "wdsi": 4, "psnr": 2, "ssim": 4}
    header = ["file", "WE", "WDSI"] + (["PSNR", "SSIM"] if refs is not None else [])
    table = [[r["file"]] + [_fmt(r[k], digits[k]) for k in keys] for r in rows]
    table.append(["mean"] + [_fmt(mean[k], digits[k]) for k in keys])
    widths = [max(len(str(row[c])) for row in [header] + table) for c in range(len(header))]
    def line(cells: list[str]) -> str:
        return "  ".join(c.ljust(widths[0]) if j == 0 else c.rjust(widths[j]) for j, c in enumerate(cells))
    print(line(header))
    for row in table[:-1]:
        print(line(row))
    print(line(table[-1]))
    return 0
