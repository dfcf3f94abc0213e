"""End-to-end speed of the odometry pipelines for one variant at 640x512, and the share of each stage.

Stages timed per frame: decode (reading the frame from the sequence's bag, as the runner does),
tone mapping (16-bit -> 8-bit, fixed sequence range), denoise (the variant's denoiser), track (KLT)
and odometry (one trial: the visual-inertial back-end of the ``tio`` pipeline with ``--estimator
vio``, the default, or the monocular front-end of ``vo``). For the VIO it also prints the back-end's
cost per keyframe (the smoother's update) and the landmarks a keyframe observes. Medians over frames after ``--warmup`` frames; frames/s is 1000 / the
median of the per-frame total.

    .venv/bin/python bench/tio_speed.py                       # TIDY-lite (shipped weights), onnxruntime
    .venv/bin/python bench/tio_speed.py --variant destripe     # any variant of pipelines/tio.yaml
    .venv/bin/python bench/tio_speed.py --model PATH           # TIDY from a checkpoint
    .venv/bin/python bench/tio_speed.py --prefetch             # as `harness run` does by default

``--prefetch`` denoises on a worker thread one frame ahead while the main thread decodes, tone-maps,
tracks and runs the odometry (:mod:`harness.prefetch`, what the runner does unless ``--no-prefetch``);
frames/s is then the frames over the wall time of the timed frames, and the per-stage times are
measured inside each thread (the two threads share the cores, so the shares no longer add up).
Without it every stage runs in turn and frames/s is 1000 / the median per-frame total.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from result import Table, write_result  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seq", default="synthetic/corridor_circle")
    ap.add_argument("--variant", default="tidy")
    ap.add_argument("--model", default=None, help="TIDY checkpoint path (default: the variant's model)")
    ap.add_argument("--backend", default=None, help="onnx or torch (TIDY only)")
    ap.add_argument("--estimator", choices=["vio", "vo"], default="vio",
                    help="vio: the visual-inertial back-end (harness.vo.vio); vo: the monocular front-end")
    ap.add_argument("--frames", type=int, default=290)
    ap.add_argument("--warmup", type=int, default=10)
    ap.add_argument("--prefetch", action="store_true", help="denoise on a worker thread one frame ahead")
    ap.add_argument("--no-result", action="store_true", help="do not write docs/results/tio_speed_*.json")
    ap.add_argument("--spin", choices=["on", "off"], default=None,
                    help="onnxruntime thread spinning (default: the variant's setting)")
    args = ap.parse_args()

    from harness.datasets import open_sequence
    from harness.pipeline import load_pipeline
    from harness.prefetch import lookahead_map
    from harness.stages.denoiser_registry import make_denoiser
    from harness.vo.klt import KLTConfig, KLTTracker
    from harness.vo.odometry import MonoOdometry, OdometryConfig
    from harness.tonemapping import StreamToneMapper

    cfg = load_pipeline("tio" if args.estimator == "vio" else "vo")
    vs = cfg.variant(args.variant)
    params = dict(vs.params)
    if args.model:
        params["model"] = args.model
    if args.backend:
        params["backend"] = args.backend
    if args.spin is not None:
        params["spin"] = args.spin == "on"
    den = make_denoiser(vs.denoiser, params)
    seq = open_sequence(args.seq)
    mapper = StreamToneMapper(cfg.tonemap)
    tracker = KLTTracker(KLTConfig(max_features=150), T_imu_cam=seq.T_imu_cam)
    if args.estimator == "vio":
        from harness.vo.vio import Vio, VioConfig

        odo = Vio(VioConfig(), seq.camera, seq.T_imu_cam, seq.imu_noise, OdometryConfig())
    else:
        odo = MonoOdometry(OdometryConfig(), seq.camera, T_imu_cam=seq.T_imu_cam)

    def read():
        it = iter(seq.frames(max_frames=args.frames + args.warmup))
        while True:
            t0 = time.perf_counter()
            try:
                fr = next(it)
            except StopIteration:
                return
            t1 = time.perf_counter()
            img8 = mapper(fr.image)
            yield fr, img8, [t1 - t0, time.perf_counter() - t1]

    def denoise(item):
        t = time.perf_counter()
        out8 = den(item[1])
        return out8, time.perf_counter() - t

    rows = []
    wall_start = None
    if args.prefetch:
        source = lookahead_map(denoise, read(), depth=1)
    else:
        source = ((item, denoise(item)) for item in read())
    try:
        for k, ((fr, _, times), (out8, t_den)) in enumerate(source):
            if k == args.warmup:
                wall_start = time.perf_counter()
            t3 = time.perf_counter()
            tf = tracker.track(out8, seq.camera, fr.t_ns, fr.imu)
            t4 = time.perf_counter()
            odo.step(tf, fr.imu)
            t5 = time.perf_counter()
            rows.append(times + [t_den, t4 - t3, t5 - t4])
    finally:
        source.close()
    wall = time.perf_counter() - wall_start if wall_start is not None else float("nan")
    a = np.asarray(rows[args.warmup:]) * 1e3
    if len(a) == 0:
        print("no frames timed", file=sys.stderr)
        return 1
    names = ["decode", "tonemap", "denoise", "track", args.estimator]
    total = a.sum(axis=1)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, load average {load:.1f}")
    print(f"sequence {seq.dataset}/{seq.name} {seq.camera.width}x{seq.camera.height}, variant {args.variant} "
          f"({vs.denoiser}), {len(a)} frames after {args.warmup} warm-up, "
          f"{'denoise on a worker thread' if args.prefetch else 'stages in turn'}, onnxruntime spin {params.get('spin', True)}")
    print()
    print("| stage | median ms | mean ms | share of mean total |")
    print("|---|---:|---:|---:|")
    for i, n in enumerate(names):
        print(f"| {n} | {np.median(a[:, i]):.1f} | {a[:, i].mean():.1f} | {100 * a[:, i].mean() / total.mean():.0f}% |")
    print(f"| **total** | {np.median(total):.1f} | {total.mean():.1f} | 100% |")
    print()
    if args.estimator == "vio":
        st = odo.stats
        u = np.asarray(st.update_ms)
        r = odo.result()
        if len(u):
            print(f"vio back-end: {len(u)} keyframe updates, median {np.median(u):.1f} ms, 90th percentile "
                  f"{np.percentile(u, 90):.1f} ms, max {u.max():.1f} ms a keyframe; median "
                  f"{np.median(st.landmarks_per_kf):.0f} landmarks observed a keyframe; initialised at frame "
                  f"{r.init_frame}, {r.reinitialisations} re-initialisations")
        else:
            print(f"vio back-end: never initialised in {r.frames} frames")
    if args.prefetch:
        end = f"end to end: {len(a) / wall:.1f} frames/s ({len(a)} frames in {wall:.2f} s wall, denoise on a worker thread)"
    else:
        end = (f"end to end: {1000 / np.median(total):.1f} frames/s (median frame), {1000 / total.mean():.1f} frames/s "
               f"(mean), {len(a) / wall:.1f} frames/s over the wall time")
    print(end)
    if not args.no_result:
        rows_t = [[n, float(np.median(a[:, i])), float(a[:, i].mean()), 100 * a[:, i].mean() / total.mean()]
                  for i, n in enumerate(names)] + [["total", float(np.median(total)), float(total.mean()), 100.0]]
        name = f"tio_speed_{args.variant}" + ("_prefetch" if args.prefetch else "") + ("_vo" if args.estimator == "vo" else "")
        notes = [end]
        if args.estimator == "vio" and len(odo.stats.update_ms):
            u = np.asarray(odo.stats.update_ms)
            notes.append(f"vio back-end: {len(u)} keyframe updates, median {np.median(u):.1f} ms, 90th percentile "
                         f"{np.percentile(u, 90):.1f} ms a keyframe")
        write_result(name, f"How fast does the {'tio' if args.estimator == 'vio' else 'vo'} pipeline run with "
                           f"`{args.variant}` at {seq.camera.width}x{seq.camera.height}?",
                     [Table(f"{seq.dataset}/{seq.name}, {len(a)} frames after {args.warmup} warm-up, "
                            f"{'denoise on a worker thread' if args.prefetch else 'stages in turn'}",
                            ["stage", "median ms", "mean ms", "share of mean total %"], rows_t,
                            digits={"median ms": 1, "mean ms": 1, "share of mean total %": 0})],
                     threads=os.cpu_count() or 1, notes=notes,
                     method=("Per frame: decode (the frame from the sequence's bag), tone map, denoise (the variant), "
                             "track (KLT) and odometry (one trial of the back-end). Without `--prefetch` the stages "
                             "run in turn; with it the denoiser runs one frame ahead on a worker thread and the "
                             "per-stage times, measured inside each thread, no longer add up."))
    return 0


if __name__ == "__main__":
    sys.exit(main())
