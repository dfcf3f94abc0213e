"""``harness synth``: render a synthetic thermal sequence and write it in a dataset format.

Example::

    harness synth --scene corridor --trajectory circle --frames 300 --noise indoor_severe \\
        --format obv --out data/synth --seed 0

writes ``data/synth/corridor_circle.bag`` (plus its calibration text files). Formats and where
they go under ``--out`` (``NAME`` defaults to ``<scene>_<trajectory>``):

* ``obv``: ``OUT/NAME.bag`` (OdomBeyondVision-style ROS1 bag)
* ``ms2``: ``OUT/{sync_data,proj_depth,odom}/NAME/...`` (MS2 tree)
* ``vivid``: ``OUT/NAME/{Thermal,Depth_T,poses_T.txt,cam_T.txt}`` (Shin et al.'s ViViD layout)
* ``pairs``: ``OUT/NAME/{left_clean,right_noisy}/`` (SCaN-TIR-style training pairs, 8-bit)

Every writer takes ``(seq, out, progress=None)`` where ``progress(n_done, n_total)`` is called after
each frame; here it drives a tqdm bar.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

FORMATS = ("obv", "ms2", "vivid", "pairs")
SCENES = ("corridor", "atrium", "room")  # tidy.sim.scene.SCENES (not imported for --help speed)
TRAJECTORIES = ("circle", "linear", "eight", "static", "walk")
EXTRINSICS = ("obv_axes", "kalibr", "identity")  # harness.datasets.synthetic.imu_sim.EXTRINSICS


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scene", default="corridor", choices=SCENES, help="indoor scene (default: corridor)")
    p.add_argument("--trajectory", default="circle", choices=TRAJECTORIES, help="camera path (default: circle)")
    p.add_argument("--frames", type=int, default=300, help="number of frames (default: 300)")
    p.add_argument("--noise", default="indoor_severe",
                   help="camera noise preset: tidy.noise's clean, mild, outdoor, indoor_severe, ..., or the independent "
                        "family (tidy.noise.independent, written apart from the training generator): indep_v1, "
                        "indep_v1_nuc (NUC jumps at 4 s and 8 s) (default: indoor_severe)")
    p.add_argument("--format", required=True, choices=FORMATS, help="output dataset format")
    p.add_argument("--out", required=True, type=Path, help="output directory")
    p.add_argument("--name", default=None, help="sequence name in the output (default: <scene>_<trajectory>)")
    p.add_argument("--seed", type=int, default=0, help="seeds scene textures, camera noise and IMU noise (default: 0)")
    p.add_argument("--stereo", action="store_true", help="also render a rectified right camera (0.2 m baseline)")
    p.add_argument("--fps", type=float, default=30.0, help="frame rate in Hz (default: 30)")
    p.add_argument("--imu-rate", type=float, default=200.0, help="IMU rate in Hz (default: 200)")
    p.add_argument("--width", type=int, default=640, help="image width (default: 640)")
    p.add_argument("--height", type=int, default=512, help="image height (default: 512)")
    p.add_argument("--distortion", action="store_true", help="render through an OBV-like barrel distortion")
    p.add_argument("--pattern-gain", type=float, default=1.0,
                   help="scale the noise preset's column/row fixed pattern (3: static stripes dominate; default 1)")
    p.add_argument("--temporal-gain", type=float, default=1.0,
                   help="scale the noise preset's temporal noise (0.25 with --pattern-gain 3: nearly clean frames "
                        "once the pattern is removed; default 1)")
    p.add_argument("--extrinsic", default="obv_axes", choices=EXTRINSICS,
                   help="camera-IMU rotation: obv_axes (OBV handheld, rounded), kalibr (unrounded), identity")
    p.add_argument("--lever-arm", type=float, default=None,
                   help="IMU offset from the camera in metres (default: the extrinsic's own, 12 cm; 0: none)")
    p.add_argument("--imu-time-shift", type=float, default=0.0,
                   help="time shift the IMU stamps carry, stated in the calibration (t_imu = t_cam + shift; s)")
    p.add_argument("--imu-bias-scale", type=float, default=1.0, help="scale the simulated IMU biases (default 1)")
    p.add_argument("--speed", type=float, default=0.75, help="mean walking speed in m/s (default 0.75)")
    p.add_argument("--supersample", type=int, default=1, choices=(1, 2), help="2 = 2x2 anti-aliasing (slower)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def write_sequence(seq, fmt: str, out: Path, name: str, progress=None) -> Path:
    """Write ``seq`` with the writer of ``fmt`` under ``out``; returns the path written."""
    from harness.errors import HarnessError

    out = Path(out)
    if fmt == "obv":
        from harness.datasets.obv.writer import write_obv_bag

        return Path(write_obv_bag(seq, out / f"{name}.bag", progress=progress))
    if fmt == "ms2":
        from harness.datasets.ms2.writer import write_ms2

        write_ms2(seq, out, name, progress=progress)
        return out / "sync_data" / name
    if fmt == "vivid":
        from harness.datasets.vivid.writer import write_vivid

        return Path(write_vivid(seq, out / name, progress=progress))
    if fmt == "pairs":
        from harness.datasets.scantir.writer import write_pairs

        return Path(write_pairs(seq, out / name, progress=progress))
    raise HarnessError(f"synth: unknown format {fmt!r}; choose one of {list(FORMATS)}")


def run(args: argparse.Namespace) -> int:
    from harness.datasets.synthetic.sequence import SyntheticSequence

    seq = SyntheticSequence(
        scene=args.scene, trajectory=args.trajectory, frames=args.frames, noise=args.noise, seed=args.seed,
        stereo=args.stereo, fps=args.fps, imu_rate_hz=args.imu_rate, width=args.width, height=args.height,
        distortion=args.distortion, supersample=args.supersample, pattern_gain=args.pattern_gain,
        temporal_gain=args.temporal_gain, extrinsic=args.extrinsic, lever_arm_m=args.lever_arm,
        imu_time_shift_s=args.imu_time_shift, imu_bias_scale=args.imu_bias_scale, speed_mps=args.speed,
    )  # fmt: skip
    name = args.name or seq.name
    bar = None
    progress = None
    if not args.no_progress:
        from tqdm import tqdm

        bar = tqdm(total=len(seq), unit="frame", desc=f"synth {name} -> {args.format}")

        def progress(n_done: int, n_total: int) -> None:
            if bar.total != n_total:
                bar.total = n_total
            bar.update(n_done - bar.n)

    t0 = time.perf_counter()
    try:
        path = write_sequence(seq, args.format, args.out, name, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    dt = time.perf_counter() - t0
    gt = seq.ground_truth()
    print(f"wrote {path}: {len(seq)} frames {args.width}x{args.height}, {gt.length_m:.1f} m path, "
          f"noise {args.noise} (pattern x{args.pattern_gain:g}, temporal x{args.temporal_gain:g}), seed {args.seed}, {len(seq) / dt:.1f} frames/s")  # fmt: skip
    if args.format != "pairs":  # training pairs are not a sequence to run
        pipe = "depth" if args.stereo and args.format in ("ms2", "obv") else "tio"
        print(f"run it:  harness run {pipe} --seq {path}")
    return 0
