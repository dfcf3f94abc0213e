"""Frames per second at 640x512 for every denoiser, in one run on one machine.

Methods: ``none`` and the classical filters of :mod:`tidy.classical` (median 5x5, bilateral,
non-local means, wavelet BayesShrink, BM3D, destripe, destripe+BM3D), any ``harness.denoisers``
plug-in (names from :mod:`harness.stages.denoiser_registry`), and TIDY through
:class:`tidy.Denoiser` (``lite`` with the torch and onnxruntime backends, the latter also with
``spin=False``, onnxruntime's threads not busy-waiting, which matters on a shared CPU; ``base``
and ``paper`` too unless ``--skip-big``). Every method gets the same noisy 8-bit frame (a held-out real image
with the ``stripes`` benchmark noise when ``../shared/data`` is there, else a synthetic frame)
and is timed as ``median`` over ``--repeats`` calls after one warm-up call; slow methods (BM3D:
seconds per frame) get ``--slow-repeats`` calls, and a method whose warm-up call takes longer than
``--max-seconds`` gets one timed call after the warm-up.

Speed does not depend on the weights' values: when the shipped ``lite`` weights are absent (or for
``base``/``paper``, which have none) a randomly initialised network of the same preset is timed,
and the table says so. Threads: OpenCV, torch and onnxruntime are all set to ``--threads``
(default 2, this machine's cores).

    .venv/bin/python bench/denoise_speed.py [--repeats 20] [--threads 2] [--model lite|PATH]
        [--skip-big] [--methods median,bm3d,...] [--json out.json]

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
from result import Table, write_result  # noqa: E402

SLOW = {"bm3d", "destripe_bm3d"}
H, W = 512, 640


def machine_info(threads: int) -> dict:
    return _machine_info(threads, ("torch", "onnxruntime", "cv2", "numpy"))


def test_frame() -> tuple[np.ndarray, str]:
    """A noisy uint8 [512, 640] frame and a description of where it came from."""
    shared = Path(os.environ.get("TIDY_SHARED_THERMAL", ROOT.parent / "shared" / "data" / "thermal"))
    try:
        from tidy.data import benchmark_pair, held_out_files, load_image

        files = held_out_files([shared / "clean" / "roadscene"])
        img = load_image(files[0])
        if img.shape == (H, W) and img.dtype == np.uint8:
            return benchmark_pair(img, "stripes", files[0].name)[1], f"{files[0].name} + stripes noise"
    except Exception:  # noqa: BLE001 - fall back to synthetic data
        pass
    sys.path.insert(0, str(ROOT / "tests"))
    from conftest import smooth_thermal_image

    rng = np.random.default_rng(0)
    x = smooth_thermal_image(H, W).astype(np.float64) + rng.normal(0, 10, (H, W)) + rng.normal(0, 8, (1, W))
    return np.clip(np.rint(x), 0, 255).astype(np.uint8), "synthetic frame + noise (no ../shared data)"


def time_fn(fn, img: np.ndarray, repeats: int, max_seconds: float) -> tuple[list[float], float]:
    """(list of call times in s, warm-up time in s)."""
    t = time.perf_counter()
    fn(img)
    warm = time.perf_counter() - t
    times = []
    for _ in range(repeats if warm <= max_seconds else 1):
        t = time.perf_counter()
        fn(img)
        times.append(time.perf_counter() - t)
    return times, warm


def tidy_denoiser(preset_or_path: str, backend: str, threads: int, spin: bool = True):
    """(Denoiser, note): trained weights when available, else a random network of the preset."""
    from tidy import weights as W
    from tidy.denoiser import Denoiser
    from tidy.errors import TidyError
    from tidy.model import PRESETS, build_model

    try:
        return (Denoiser.from_pretrained(preset_or_path, backend=backend, threads=threads, spin=spin),
                "trained weights")
    except TidyError as exc:
        if preset_or_path not in PRESETS:
            raise
        why = "no shipped weights" if preset_or_path not in W.PRETRAINED else str(exc).split(":")[0] + " missing"
        import torch

        torch.manual_seed(0)
        return (Denoiser(build_model(preset_or_path), backend=backend, threads=threads, spin=spin,
                         name=f"{preset_or_path}(random)"), f"random init ({why}; speed only)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=20, help="timed calls per fast method (default 20)")
    ap.add_argument("--slow-repeats", type=int, default=1, help="timed calls for BM3D-based methods (default 1)")
    ap.add_argument("--max-seconds", type=float, default=5.0,
                    help="after a warm-up call slower than this, time one call only (default 5)")
    ap.add_argument("--threads", type=int, default=2, help="threads for OpenCV, torch and onnxruntime (default 2)")
    ap.add_argument("--model", default="lite2", help="TIDY weights of the fast rows: a preset with shipped weights "
                    "(default lite2, the shipped default) or a checkpoint path")
    ap.add_argument("--skip-big", action="store_true", help="skip the base and paper presets")
    ap.add_argument("--methods", default=None, help="comma-separated subset (names as in the table)")
    ap.add_argument("--json", default=None, help="also write the results to this JSON file")
    ap.add_argument("--no-result", action="store_true", help="do not write docs/results/denoise_speed.json")
    args = ap.parse_args()

    import cv2
    import torch

    cv2.setNumThreads(args.threads)
    torch.set_num_threads(args.threads)
    from harness.stages.denoiser_registry import classical_denoisers, make_denoiser, plugin_denoisers

    info = machine_info(args.threads)
    img, source = test_frame()
    frame_denoisers = [*classical_denoisers(), *plugin_denoisers()]
    methods: list[tuple[str, object, str]] = [(m, make_denoiser(m), "") for m in frame_denoisers]
    label = f"tidy-{Path(args.model).stem}"
    tidy_rows = [(f"{label} torch", args.model, "torch"), (f"{label} onnx", args.model, "onnx"),
                 (f"{label} onnx no-spin", args.model, "onnx-nospin")]
    if not args.skip_big:
        tidy_rows += [("tidy-base torch", "base", "torch"), ("tidy-base onnx", "base", "onnx"),
                      ("tidy-paper torch", "paper", "torch")]
    wanted = set(args.methods.split(",")) if args.methods else None
    for label, model, backend in tidy_rows:
        if wanted is not None and label not in wanted:
            continue
        den, note = tidy_denoiser(model, backend.split("-")[0], args.threads, spin=not backend.endswith("nospin"))
        methods.append((label, den, note))

    print(f"# Denoiser speed at {W}x{H} ({source})\n")
    print("machine: " + ", ".join(f"{k}={v}" for k, v in info.items()) + "\n")
    rows = []
    for name, fn, note in methods:
        if wanted is not None and name not in wanted:
            continue
        reps = args.slow_repeats if name in SLOW else args.repeats
        times, warm = time_fn(fn, img, reps, args.max_seconds)
        med = float(np.median(times))
        rows.append({"method": name, "ms": 1e3 * med, "fps": 1.0 / med, "runs": len(times),
                     "warmup_ms": 1e3 * warm, "note": note})
        print(f"  {name:18s} {1e3 * med:10.1f} ms  ({len(times)} runs)", file=sys.stderr, flush=True)
    ref = next((r for r in rows if r["method"] == "bm3d"), None)
    print("| method | ms/frame (median) | frames/s | x BM3D rate | runs | note |")
    print("| --- | ---: | ---: | ---: | ---: | --- |")
    for r in rows:
        rel = f"{ref['ms'] / r['ms']:.0f}" if ref else "-"
        r["x_bm3d"] = ref["ms"] / r["ms"] if ref else None
        print(f"| {r['method']} | {r['ms']:.1f} | {r['fps']:.2f} | {rel} | {r['runs']} | {r['note']} |")
    info["loadavg_end"] = [round(x, 2) for x in os.getloadavg()]
    print(f"\nload average at the end: {info['loadavg_end']} (on {info['logical_cores']} cores)")
    if args.json:
        Path(args.json).write_text(json.dumps({"machine": info, "frame": source, "size": [H, W], "results": rows},
                                              indent=2) + "\n")
    if not args.no_result:
        table = Table(f"{W}x{H}, one frame a call ({source})",
                      ["method", "ms/frame (median)", "frames/s", "x BM3D rate", "runs", "note"],
                      [[r["method"], r["ms"], r["fps"], r["x_bm3d"], r["runs"], r["note"]] for r in rows],
                      digits={"ms/frame (median)": 1, "frames/s": 2, "x BM3D rate": 0})
        write_result("denoise_speed", f"How fast is each denoiser on one {W}x{H} frame?", [table], threads=args.threads,
                     method=("Every method gets the same noisy 8-bit frame and is timed as the median over "
                             "`--repeats` calls after one warm-up call (BM3D-based methods: `--slow-repeats`). "
                             "OpenCV, torch and onnxruntime use `--threads` threads. TIDY rows run `tidy.Denoiser` "
                             "as shipped (the dead/hot pixel fill included); `no-spin`: onnxruntime's threads do not "
                             "busy-wait. A preset without shipped weights is timed with random weights (its note says so)."),
                     notes=["the load average says whether the machine was quiet: timings taken while other jobs "
                            "share the cores are inflated"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
