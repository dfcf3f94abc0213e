"""``tidy denoise -i INPUT -o OUTPUT [--model lite|PATH] [--backend torch|onnx] [--recursive]``.

INPUT is an image file or a folder of images (``.png .tif .tiff .jpg .jpeg .bmp .pgm``; with
``--recursive`` also every subfolder, whose relative paths are kept under OUTPUT). OUTPUT is a
folder for a folder INPUT; for a file INPUT it is the output file, or a folder when it is an
existing folder or ends with ``/``. Output files keep the input's name with a ``.png`` suffix
(``a.png`` -> ``a.png``, ``b.tif`` -> ``b.png``).

8-bit input gives an 8-bit PNG. 16-bit input is tone-mapped (``--tonemap``, Fieldscale by
default) and written as the denoised 8-bit PNG, or with ``--keep-16bit`` mapped back to raw counts
and written as a 16-bit PNG. Colour files are converted to grey.

Each file is written under a temporary name in the output folder and renamed, so an interrupted
run never leaves half files. A file that cannot be read or written gets one error line on stderr
and the others are still processed; the exit code is then 1.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from tidy.errors import TidyError, TidyUsageError
from tidy.fileio import atomic_write

IMAGE_SUFFIXES = (".png", ".tif", ".tiff", ".jpg", ".jpeg", ".bmp", ".pgm")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = (
        "8-bit input -> 8-bit PNG. 16-bit input (raw counts) is tone-mapped with --tonemap\n"
        "(Fieldscale by default) before the network and written as the denoised 8-bit PNG;\n"
        "with --keep-16bit it is mapped back to raw counts (exact inverse for minmax/percentile/\n"
        "fixed, a local linear approximation for Fieldscale) and written as a 16-bit PNG.\n"
        "Output names keep the input's name with a .png suffix."
    )
    parser.add_argument("-i", "--input", required=True, help="an image file or a folder of images")
    parser.add_argument("-o", "--output", required=True,
                        help="output folder (or output file when INPUT is a file)")
    parser.add_argument("--model", default=None, help="shipped weights name (lite2, lite) or a checkpoint path (default lite2)")
    parser.add_argument("--backend", choices=["torch", "onnx"], default="onnx",
                        help="inference backend (default onnx: onnxruntime, fastest on the CPU)")
    parser.add_argument("--device", default="cpu", help="cpu or cuda[:N] (default cpu)")
    parser.add_argument("--recursive", action="store_true", help="also denoise images in subfolders, keeping relative paths")
    parser.add_argument("--tonemap", default="fieldscale",
                        help="tone map for 16-bit input: fieldscale, percentile, minmax (default fieldscale)")
    parser.add_argument("--keep-16bit", action="store_true", help="write 16-bit input back as 16-bit PNG (raw counts)")
    parser.add_argument("--threads", type=int, default=2, help="CPU threads (default 2)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def collect_inputs(inp: Path, recursive: bool) -> list[Path]:
    """Image files under a folder (sorted), directly inside or, with ``recursive``, at any depth."""
    it = inp.rglob("*") if recursive else inp.iterdir()
    files = sorted(p for p in it if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES)
    return files


def read_image(path: Path):
    """A file as a 2-D uint8/uint16 array; colour -> grey. Raises TidyError on unreadable files."""
    import cv2
    import numpy as np

    try:
        data = np.fromfile(str(path), dtype=np.uint8)
    except OSError as exc:
        raise TidyError(f"{path}: cannot read file ({exc.strerror})") from None
    img = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data.size else None
    if img is None or img.size == 0:
        raise TidyError(f"{path}: cannot decode as an image (corrupt or unsupported format)")
    if img.ndim == 3:
        if img.shape[2] == 1:
            img = img[..., 0]
        elif img.shape[2] in (3, 4):
            img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY if img.shape[2] == 3 else cv2.COLOR_BGRA2GRAY)
        else:
            raise TidyError(f"{path}: unsupported channel count {img.shape[2]}")
    if img.dtype not in (np.uint8, np.uint16):
        raise TidyError(f"{path}: unsupported pixel type {img.dtype} (need 8- or 16-bit)")
    return np.ascontiguousarray(img)


def write_png_atomic(path: Path, img) -> None:
    """Encode ``img`` as PNG and write it under a temporary name in the same folder, then rename."""
    import cv2

    ok, buf = cv2.imencode(".png", img)
    if not ok:
        raise TidyError(f"{path}: PNG encoding failed")
    try:
        atomic_write(path, buf.tobytes())
    except OSError as exc:
        raise TidyError(f"{path}: cannot write ({exc.strerror})") from None


def plan(inp: Path, out: Path, recursive: bool, out_arg: str) -> list[tuple[Path, Path]]:
    """(input file, output file) pairs."""
    if not inp.exists():
        raise TidyError(f"{inp}: input not found")
    if inp.is_file():
        if out.is_dir() or out_arg.endswith(("/", os.sep)):
            return [(inp, out / (inp.stem + ".png"))]
        return [(inp, out)]
    if out.exists() and not out.is_dir():
        raise TidyUsageError(f"{out}: INPUT is a folder, so OUTPUT must be a folder, not a file")
    if out.resolve() == inp.resolve():
        raise TidyUsageError(f"{out}: OUTPUT must differ from INPUT (files would be overwritten)")
    files = collect_inputs(inp, recursive)
    if recursive:  # never descend into the output folder if it lies inside the input
        o = out.resolve()
        files = [f for f in files if o not in f.resolve().parents]
    if not files:
        raise TidyError(f"{inp}: no images ({', '.join(IMAGE_SUFFIXES)}) in folder"
                        + ("" if recursive else " (use --recursive for subfolders)"))
    pairs = [(f, out / f.relative_to(inp).with_suffix(".png")) for f in files]
    names = [str(o).lower() for _, o in pairs]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise TidyError(f"{dup}: two inputs would be written to the same output (e.g. a.png and a.tif)")
    return pairs


def run(args: argparse.Namespace) -> int:
    from tidy.denoiser import Denoiser

    pairs = plan(Path(args.input).expanduser(), Path(args.output).expanduser(), args.recursive, args.output)
    den = Denoiser.from_pretrained(args.model, backend=args.backend, device=args.device, tonemap=args.tonemap,
                                   keep_16bit=args.keep_16bit, threads=args.threads, batch_size=1)
    from tqdm import tqdm

    bar = tqdm(pairs, unit="img", desc="denoise", disable=True if args.no_progress else None, file=sys.stderr)
    failed = 0
    t0 = time.perf_counter()
    for src, dst in bar:
        try:
            img = read_image(src)
            write_png_atomic(dst, den(img))
        except TidyError as exc:
            failed += 1
            msg = str(exc)
            if not msg.startswith(str(src)) and not msg.startswith(str(dst)):
                msg = f"{src}: {msg}"
            tqdm.write(f"tidy denoise: error: {msg}", file=sys.stderr)
    dt = time.perf_counter() - t0
    done = len(pairs) - failed
    rate = done / dt if dt > 0 else float("inf")
    print(f"denoised {done} of {len(pairs)} image(s) in {dt:.2f} s ({rate:.1f} images/s, model {den.name}, "
          f"backend {den.backend}, device {den.device})" + (f"; {failed} failed" if failed else ""))
    return 1 if failed else 0
