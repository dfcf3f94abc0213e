"""Milliseconds per 640x512 frame for each TIDY preset, torch eager and onnxruntime, on this CPU.

Usage:
    .venv/bin/python bench/model_speed.py                      # all presets; writes docs/results/model_speed.json
    .venv/bin/python bench/model_speed.py --presets lite tiny  # a subset
    .venv/bin/python bench/model_speed.py --lite-candidates    # the lite design study (onnxruntime)

Each timing is the median (and minimum) over ``--runs`` runs after ``--warmup`` runs, single
image ``[1, 1, H, W]``. ``paper`` and ``base`` take seconds per run on 2 cores, so they get
``--big-runs`` runs (default 3): say so when quoting them. onnxruntime runs the graph written by
``tidy.export.export_onnx`` (the rewritten export form) with ``--threads`` intra-op threads and
all graph optimisations. The load average printed with the machine line tells whether the
machine was quiet: timings taken while others use the cores are inflated and noisy.

``--v2-candidates`` times the TIDY-lite v2 candidates the same way.
``--lite-candidates`` times the design candidates for the ``lite`` preset, one live session at a
time over ``--passes`` passes (see :func:`bench_candidates` for why not round-robin); with
``--cpu-time`` it reports process CPU time on one thread instead of wall time.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from machine import machine_line  # bench/machine.py (bench/ is on sys.path when run as a script)
from result import Table, write_result  # noqa: E402

# name -> TIDY kwargs: the design candidates for the lite preset.
_B3 = dict(enc_blocks=[1, 1, 2], middle_blocks=2, dec_blocks=[1, 1, 1])
LITE_CANDIDATES: dict[str, dict] = {
    "probe w16 [1,1,2]/2/[1,1,1], LN everywhere": dict(width=16, **_B3),
    "probe, no LN": dict(width=16, plain_levels=4, **_B3),
    "probe, LN in middle only": dict(width=16, plain_levels=3, **_B3),
    "w12 [1,1,2]/2/[1,1,1], LN everywhere": dict(width=12, **_B3),
    "w12 [1,1,2]/2/[1,1,1], LN in middle only": dict(width=12, plain_levels=3, **_B3),
    "w14 [1,1,2]/2/[1,1,1], LN in middle only": dict(width=14, plain_levels=3, **_B3),
    "w16 [1,1,2]/2/[0,1,1], LN in middle only": dict(width=16, enc_blocks=[1, 1, 2], middle_blocks=2,
                                                      dec_blocks=[0, 1, 1], plain_levels=3),
    "w12 [1,1,2,2]/2/[1,1,1,1], LN from level 2": dict(width=12, enc_blocks=[1, 1, 2, 2], middle_blocks=2,
                                                        dec_blocks=[1, 1, 1, 1], plain_levels=2),
    "lite preset: w16 [1,1,1]/2/[1,1,1], LN in middle only": dict(width=16, enc_blocks=[1, 1, 1], middle_blocks=2,
                                                                   dec_blocks=[1, 1, 1], plain_levels=3),
}

# TIDY-lite v2: a level-2 Haar DWT front (16 bands at a quarter of lite's pixels),
# the stripe-aware StripContext and the nonlinear DeepFiLM, against today's lite.
_LITE = dict(width=16, enc_blocks=[1, 1, 1], middle_blocks=2, dec_blocks=[1, 1, 1], plain_levels=3)
_D2 = dict(dwt_levels=2, enc_blocks=[1, 1], middle_blocks=2, dec_blocks=[1, 1], plain_levels=2)
V2_CANDIDATES: dict[str, dict] = {
    "lite (today)": _LITE,
    "lite + strip + deep FiLM": dict(_LITE, strip=True, film_mode="deep"),
    "dwt2 w24 [1,1]/2/[1,1]": dict(_D2, width=24),
    "dwt2 w32 [1,1]/2/[1,1]": dict(_D2, width=32),
    "dwt2 w32 [1,1]/2/[1,1] + strip": dict(_D2, width=32, strip=True),
    "dwt2 w32 [1,1]/2/[1,1] + strip + deep FiLM": dict(_D2, width=32, strip=True, film_mode="deep"),
    "dwt2 w32 [1,1,1]/2/[1,1,1] + strip + deep FiLM": dict(_D2, width=32, enc_blocks=[1, 1, 1], dec_blocks=[1, 1, 1],
                                                          plain_levels=3, strip=True, film_mode="deep"),
    "dwt2 w32 [2,2]/2/[1,1] + strip + deep FiLM": dict(_D2, width=32, enc_blocks=[2, 2], strip=True, film_mode="deep"),
    "dwt2 w48 [1,1]/2/[1,1] + strip + deep FiLM": dict(_D2, width=48, strip=True, film_mode="deep"),
    "lite2 preset: dwt2 w32 [2,2]/2/[1,1] + strip + deep FiLM + global residual": dict(
        _D2, width=32, enc_blocks=[2, 2], strip=True, film_mode="deep", global_residual=True),
}


def machine_info(threads: int) -> str:
    return machine_line(threads, ("torch", "onnxruntime"))


def _time(fn, runs: int, warmup: int, clock=time.perf_counter) -> tuple[float, float]:
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(runs):
        t = clock()
        fn()
        ts.append((clock() - t) * 1e3)
    return statistics.median(ts), min(ts)


def ort_session(model, folder: str, threads: int, name: str = "m"):
    import onnxruntime as ort

    from tidy.export import export_onnx

    path = export_onnx(model, Path(folder) / f"{name}.onnx")
    so = ort.SessionOptions()
    so.intra_op_num_threads = threads
    so.inter_op_num_threads = 1
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    if threads == 1:
        so.add_session_config_entry("session.intra_op.allow_spinning", "0")
    return ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])


def bench_presets(args) -> None:
    import numpy as np
    import torch

    from tidy.model import build_model, model_complexity

    torch.set_num_threads(args.threads)
    x = torch.rand(1, 1, args.height, args.width, generator=torch.Generator().manual_seed(0))
    xn = x.numpy()
    print(machine_info(args.threads))
    print(f"frame {args.width}x{args.height}; median (min) ms over {args.runs} runs after {args.warmup} warm-up "
          f"({args.big_runs} runs for paper/base)\n")
    print("| preset | params | GMAC | torch eager ms | onnxruntime ms | runs |")
    print("|---|---:|---:|---:|---:|---:|")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.presets:
            torch.manual_seed(0)
            model = build_model(name).eval()
            cx = model_complexity(model, args.height, args.width)
            runs = args.big_runs if name in ("paper", "base") else args.runs
            warm = 1 if name in ("paper", "base") else args.warmup
            t_torch = t_ort = "-"
            row = [name, cx["params"], cx["macs"] / 1e9, None, None, None, None, runs]
            if not args.no_torch:
                with torch.inference_mode():
                    med, mn = _time(lambda: model(x), runs, warm)
                t_torch = f"{med:.1f} ({mn:.1f})"
                row[3:5] = [med, mn]
            if not args.no_ort:
                try:
                    sess = ort_session(model, tmp, args.threads, name)
                    med, mn = _time(lambda: sess.run(None, {"image": xn}), runs, warm)
                    t_ort = f"{med:.1f} ({mn:.1f})"
                    row[5:7] = [med, mn]
                    del sess
                except Exception as exc:  # report, keep going with the other presets
                    t_ort = f"failed: {str(exc).splitlines()[0][:60]}"
                    row[5] = t_ort
            rows.append(row)
            print(f"| {name} | {cx['params']:,} | {cx['macs'] / 1e9:.2f} | {t_torch} | {t_ort} | {runs} |", flush=True)
            del model
    _ = np  # numpy is used through torch's .numpy()
    if not args.no_result:
        cols = ["preset", "params", "GMAC", "torch eager ms", "torch min ms", "onnxruntime ms", "onnxruntime min ms", "runs"]
        write_result("model_speed", f"How fast is each TIDY network on one {args.width}x{args.height} frame?",
                     [Table(f"{args.width}x{args.height}, one image a call", cols, rows,
                            digits={"GMAC": 2, "torch eager ms": 1, "torch min ms": 1, "onnxruntime ms": 1,
                                    "onnxruntime min ms": 1})],
                     threads=args.threads,
                     method=(f"The network alone (no tone map, no pixel fill; `bench/denoise_speed.py` times the "
                             f"shipped `tidy.Denoiser`), randomly initialised (speed does not depend on the weights), "
                             f"input [1, 1, {args.height}, {args.width}]: the median and minimum over `--runs` runs "
                             f"after `--warmup` warm-up runs ({args.big_runs} runs for paper and base), torch eager "
                             f"and onnxruntime on the graph `tidy.export.export_onnx` writes, {args.threads} threads."),
                     notes=["30 frames/s is 33.3 ms a frame; the load average says whether the machine was quiet"])


def bench_candidates(args) -> None:
    """Time each candidate alone: one live session at a time, ``--passes`` passes over all of them.

    Round-robin over several live 2-thread sessions is not used: onnxruntime's intra-op threads
    spin for a while after a run, so the session that runs next competes with the last one's
    spinning threads (on the 2-core AMD box that inflated every median by 30-80 %). Each pass
    exports nothing anew; it opens the candidate's session, warms it up, times ``--runs`` runs and
    closes it. The table gives the median over passes of each pass's median (and the minimum run).
    """
    import gc

    import numpy as np

    from tidy.model import TIDY, model_complexity

    threads = 1 if args.cpu_time else args.threads
    clock = time.process_time if args.cpu_time else time.perf_counter
    x = np.random.default_rng(0).random((1, 1, args.height, args.width), dtype=np.float32)
    cands = V2_CANDIDATES if args.v2_candidates else LITE_CANDIDATES
    print(machine_info(threads))
    what = "process CPU time, 1 thread" if args.cpu_time else f"wall time, {threads} threads"
    print(f"{'v2' if args.v2_candidates else 'lite'} candidates, onnxruntime, {what}, one session at a time, "
          f"{args.passes} passes x {args.runs} runs after {args.warmup} warm-up\n")
    meds: dict[str, list[float]] = {n: [] for n in cands}
    mins: dict[str, float] = {n: float("inf") for n in cands}
    cx: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        models = {}
        for i, (name, kw) in enumerate(cands.items()):
            models[name] = (TIDY(**kw).eval(), f"c{i}")
            cx[name] = model_complexity(models[name][0], args.height, args.width)
        for _ in range(args.passes):
            for name, (model, tag) in models.items():
                sess = ort_session(model, tmp, threads, tag)
                for _ in range(args.warmup):
                    sess.run(None, {"image": x})
                ts = []
                for _ in range(args.runs):
                    t = clock()
                    sess.run(None, {"image": x})
                    ts.append((clock() - t) * 1e3)
                meds[name].append(statistics.median(ts))
                mins[name] = min(mins[name], min(ts))
                del sess
                gc.collect()
    first = next(iter(cands))
    ref = statistics.median(meds[first])
    print(f"| candidate | params | GMAC | ORT median ms | min ms | frames/s | vs {first} |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for n in cands:
        med = statistics.median(meds[n])
        print(f"| {n} | {cx[n]['params']:,} | {cx[n]['macs'] / 1e9:.2f} | {med:.1f} | {mins[n]:.1f} | "
              f"{1e3 / med:.1f} | {med / ref:.2f} |")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--presets", nargs="+", default=["tiny", "lite", "lite2", "base", "paper"])
    p.add_argument("--runs", type=int, default=20, help="timed runs per preset (default 20)")
    p.add_argument("--big-runs", type=int, default=3, help="timed runs for paper and base (default 3)")
    p.add_argument("--warmup", type=int, default=3)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--height", type=int, default=512)
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--no-torch", action="store_true", help="skip torch eager")
    p.add_argument("--no-ort", action="store_true", help="skip onnxruntime")
    p.add_argument("--lite-candidates", action="store_true", help="time the lite design candidates instead")
    p.add_argument("--passes", type=int, default=3, help="candidates: passes over all of them (default 3)")
    p.add_argument("--v2-candidates", action="store_true", help="time the TIDY-lite v2 candidates instead")
    p.add_argument("--cpu-time", action="store_true", help="candidates: 1 thread, process CPU time")
    p.add_argument("--no-result", action="store_true", help="do not write docs/results/model_speed.json")
    args = p.parse_args(argv)
    import warnings

    warnings.filterwarnings("ignore")
    if args.lite_candidates or args.v2_candidates:
        bench_candidates(args)
    else:
        bench_presets(args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
