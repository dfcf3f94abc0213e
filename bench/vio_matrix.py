"""The VIO on a rig matrix: noise-free frames of simulated camera/IMU rigs, several trials per cell.

Each cell is a :class:`harness.datasets.synthetic.sequence.SyntheticConfig` (scene, motion, camera and IMU
rates, distortion, camera-IMU rotation and lever arm, the time shift its IMU stamps carry, IMU
biases), rendered once with ``noise="clean"`` into ``--cache`` (8-bit frames after the tio
pipeline's fixed tone map, the IMU as the sequence delivers it, the ground truth). A trial is what
``harness run tio`` calls a trial: its own KLT and front-end seeds and a 1 % one-grey-level dither
of the frames the tracker sees. Per cell: 4-DoF ATE (m and % of the path), its band (max - min over
the working trials, % of the median), RPE/dist, the unaligned ATE and the success rate.

``tuned`` marks the cells the back-end's defaults were chosen on; the others are held out.

    .venv/bin/python bench/vio_matrix.py --trials 3
    .venv/bin/python bench/vio_matrix.py --cells obv_walk,default --trials 5 --json runs/vio_matrix.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from machine import machine_line  # bench/machine.py (bench/ is on sys.path when run as a script)  # noqa: E402
from result import Table, write_result  # noqa: E402

OBV_WALK = dict(scene="corridor", trajectory="walk", frames=300, fps=20.0, imu_rate_hz=100.0, distortion=True,
                extrinsic="kalibr", imu_time_shift_s=-0.0288, speed_mps=0.9)
CELLS: dict[str, tuple[dict, bool]] = {
    # name: (SyntheticConfig fields, tuned)
    "default": (dict(scene="corridor", trajectory="circle", frames=300), True),
    "obv_walk": (OBV_WALK, False),
    "walk_30hz_400hz": ({**OBV_WALK, "fps": 30.0, "imu_rate_hz": 400.0, "frames": 400}, False),
    "walk_15hz_100hz": ({**OBV_WALK, "fps": 15.0, "frames": 220}, False),
    "walk_pinhole_identity": ({**OBV_WALK, "distortion": False, "extrinsic": "identity", "lever_arm_m": 0.0,
                               "imu_time_shift_s": 0.0}, False),
    "walk_shift_plus30ms": ({**OBV_WALK, "imu_time_shift_s": 0.03}, False),
    "walk_bias_x3": ({**OBV_WALK, "imu_bias_scale": 3.0}, False),
    "circle_kalibr_lever10": (dict(scene="corridor", trajectory="circle", frames=300, fps=20.0, imu_rate_hz=200.0,
                                   extrinsic="kalibr", lever_arm_m=0.10, distortion=True), False),
    "atrium_eight_200hz": (dict(scene="atrium", trajectory="eight", frames=300, fps=20.0, imu_rate_hz=200.0,
                                distortion=True, imu_time_shift_s=-0.03), False),
    "room_linear_30hz": (dict(scene="room", trajectory="linear", frames=300, fps=30.0, imu_rate_hz=200.0,
                              extrinsic="kalibr"), False),
}


def _key(params: dict) -> str:
    import hashlib

    return hashlib.sha1(json.dumps(params, sort_keys=True).encode()).hexdigest()[:10]


def render(name: str, params: dict, cache: Path) -> dict:
    """The cell's frames (8-bit, tone-mapped), IMU batches, ground truth, camera and extrinsic."""
    import pickle

    from harness.datasets.synthetic.sequence import SyntheticSequence
    from tidy.tonemap import fixed_range

    path = cache / f"{name}-{_key(params)}.pkl"
    if path.is_file():
        return {**pickle.loads(path.read_bytes()), "key": f"{name}-{_key(params)}"}
    seq = SyntheticSequence(noise="clean", **params)
    images, imus, lo, hi = [], [], None, None
    t0 = time.perf_counter()
    for fr in seq.frames():
        if lo is None:  # the tio pipeline's fixed_sequence tone map (first frame, 0.5/99.5 %, 5 % margin)
            lo, hi = np.percentile(fr.image, [0.5, 99.5])
            lo, hi = lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo)
        images.append((fr.t_ns, fixed_range(fr.image, lo, hi)))
        imus.append(fr.imu)
    out = dict(images=images, imus=imus, gt=seq.ground_truth(), camera=seq.camera, T_imu_cam=seq.T_imu_cam,
               imu_noise=seq.imu_noise, length_m=float(seq.ground_truth().length_m))
    cache.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".part")
    tmp.write_bytes(pickle.dumps(out))
    tmp.replace(path)
    print(f"  rendered {name}: {len(images)} frames in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return {**out, "key": f"{name}-{_key(params)}"}


def track(cell: dict, trial: int, cache: Path | None = None) -> list:
    """The trial's track frames (its KLT seed and input dither, as the tio pipeline's klt stage);
    cached beside the cell's frames when ``cache`` is given (they do not depend on the back-end)."""
    import pickle

    from harness.stages.klt_stage import dither_u8
    from harness.vo.klt import KLTConfig, KLTTracker

    path = None if cache is None else cache / f"{cell['key']}-tracks{trial}.pkl"
    if path is not None and path.is_file():
        return pickle.loads(path.read_bytes())
    kcfg = KLTConfig(max_features=150, seed=trial)
    kcfg.min_distance *= cell["camera"].width / 640.0  # as the klt stage scales it
    tr = KLTTracker(kcfg, cell["T_imu_cam"])
    out = []
    for n, ((t_ns, img), imu) in enumerate(zip(cell["images"], cell["imus"])):
        img = dither_u8(img, 0.01, np.random.default_rng([trial, n]))
        out.append(tr.track(img, cell["camera"], t_ns, imu))
    if path is not None:
        tmp = path.with_suffix(".part")
        tmp.write_bytes(pickle.dumps(out))
        tmp.replace(path)
    return out


def run_vio(cell: dict, tracks: list, trial: int, vio_overrides: dict | None = None):
    """The VIO on one trial's tracks; ``(metrics, result, back-end ms per keyframe)``."""
    from harness.eval.gravity import concat_imu, estimate_gravity
    from harness.eval.trajectory import evaluate_trajectory
    from harness.vo.odometry import OdometryConfig
    from harness.vo.vio import Vio, VioConfig

    scale = cell["camera"].width / 640.0  # the stages' pixel thresholds scale with the width
    vcfg = dataclasses.replace(VioConfig(), **(vio_overrides or {}))
    vcfg.kf_parallax_px *= scale
    fe = OdometryConfig(seed=trial)
    fe.init_parallax_px, fe.init_static_px, fe.kf_parallax_px = (fe.init_parallax_px * scale, fe.init_static_px * scale,
                                                                 fe.kf_parallax_px * scale)
    est = Vio(vcfg, cell["camera"], cell["T_imu_cam"], cell["imu_noise"], fe)
    for tf, imu in zip(tracks, cell["imus"]):
        est.step(tf, imu)
    res = est.result()
    if "gravity" not in cell:
        cell["gravity"] = estimate_gravity(cell["gt"], cell["T_imu_cam"], concat_imu(cell["imus"]))
    m = evaluate_trajectory(cell["gt"], res.trajectory, align="4dof", gravity=cell["gravity"])
    ms = float(np.median(est.stats.update_ms)) if est.stats.update_ms else float("nan")
    return m, res, ms


def summarise(name: str, tuned: bool, cell: dict, runs: list) -> dict:
    """One table row from the trials' ``(metrics, result, ms)``."""
    from harness.stages.odometry_stage import longest_run

    ok = [m for m, r, _ in runs if not m.failed and longest_run(r.lost_frames) <= 30]
    ate = np.array([m.ate_rmse for m in ok])
    row = dict(cell=name, tuned=tuned, path_m=cell["length_m"], trials=len(runs), success=len(ok) / len(runs),
               ate_m=float(np.median(ate)) if len(ate) else float("nan"),
               ate_min=float(ate.min()) if len(ate) else float("nan"),
               ate_max=float(ate.max()) if len(ate) else float("nan"),
               ate_trials=[round(float(m.ate_rmse), 4) if not m.failed else None for m, _, _ in runs],
               rpe_pct=float(np.median([m.rpe_t_rel_pct for m in ok])) if ok else float("nan"),
               unaligned_m=float(np.median([m.ate_unaligned_rmse for m in ok])) if ok else float("nan"),
               init_frame=[r.init_frame for _, r, _ in runs], reinit=[r.reinitialisations for _, r, _ in runs],
               backend_ms=float(np.median([ms for _, _, ms in runs])))
    row["ate_pct"] = 100.0 * row["ate_m"] / row["path_m"]
    row["band_pct"] = 100.0 * (row["ate_max"] - row["ate_min"]) / row["ate_m"] if len(ate) else float("nan")
    return row


def print_table(rows: list[dict]) -> None:
    hdr = (f"{'cell':24s} {'held out':8s} {'path m':>6s} {'ATE m':>7s} {'ATE %':>6s} {'band %':>6s} "
           f"{'RPE/d %':>7s} {'unal. m':>7s} {'success':>7s} {'ms/kf':>6s}  trials")
    print(hdr)
    print("-" * len(hdr))
    for r in rows:
        print(f"{r['cell']:24s} {'no' if r['tuned'] else 'yes':8s} {r['path_m']:6.2f} {r['ate_m']:7.4f} "
              f"{r['ate_pct']:6.3f} {r['band_pct']:6.1f} {r['rpe_pct']:7.2f} {r['unaligned_m']:7.3f} "
              f"{r['success']:7.2f} {r['backend_ms']:6.1f}  {r['ate_trials']}")
    held = [r for r in rows if not r["tuned"]]
    if held:
        pct = np.array([r["ate_pct"] for r in held])
        print(f"held-out cells: median ATE {np.nanmedian(pct):.3f} % of the path, worst {np.nanmax(pct):.3f} %, "
              f"worst band {np.nanmax([r['band_pct'] for r in held]):.1f} %, "
              f"success {min(r['success'] for r in held):.2f} at worst")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cells", default="all", help=f"comma-separated cells or 'all': {', '.join(CELLS)}")
    ap.add_argument("--trials", type=int, default=3)
    ap.add_argument("--cache", type=Path, default=Path.home() / ".cache" / "tidy-harness" / "vio_matrix")
    ap.add_argument("--vio", default="{}", help="VioConfig overrides as JSON, e.g. '{\"window_s\": 3.0}'")
    ap.add_argument("--json", type=Path, default=None, help="also write the rows here")
    ap.add_argument("--no-result", action="store_true", help="do not write docs/results/vio_matrix.json")
    ap.add_argument("--keep-tracks", action="store_true",
                    help="cache each trial's tracks too (for comparing back-end settings on the same tracks)")
    a = ap.parse_args(argv)
    names = list(CELLS) if a.cells == "all" else a.cells.split(",")
    unknown = [n for n in names if n not in CELLS]
    if unknown:
        print(f"vio_matrix: unknown cells {unknown}; valid: {', '.join(CELLS)}", file=sys.stderr)
        return 2
    overrides = json.loads(a.vio)
    print(f"machine: {machine_line(1, ('numpy', 'cv2'))}")
    print(f"VioConfig overrides: {overrides or 'none'}; {a.trials} trials a cell; noise-free frames")
    rows = []
    for name in names:
        params, tuned = CELLS[name]
        cell = render(name, params, a.cache)
        runs = [run_vio(cell, track(cell, k, a.cache if a.keep_tracks else None), k, overrides)
                for k in range(a.trials)]
        rows.append(summarise(name, tuned, cell, runs))
        print_table(rows[-1:])
    print()
    print_table(rows)
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps(rows, indent=1) + "\n")
    if not a.no_result:
        cols = ["cell", "held out", "path m", "ATE m", "ATE %", "band %", "RPE/dist %", "unaligned m", "success",
                "back-end ms/keyframe", "ATE of each trial m"]
        table = Table(f"Noise-free frames, {a.trials} trials a cell", cols,
                      [[r["cell"], not r["tuned"], r["path_m"], r["ate_m"], r["ate_pct"], r["band_pct"], r["rpe_pct"],
                        r["unaligned_m"], r["success"], r["backend_ms"],
                        " ".join("fail" if v is None else f"{v:.3f}" for v in r["ate_trials"])] for r in rows],
                      digits={"path m": 2, "ATE %": 2, "band %": 0, "RPE/dist %": 2, "success": 2,
                              "back-end ms/keyframe": 1})
        held = [r for r in rows if not r["tuned"]]
        notes = []
        if held:
            pct = np.array([r["ate_pct"] for r in held])
            notes.append(f"held-out cells: median ATE {np.nanmedian(pct):.3f} % of the path, worst {np.nanmax(pct):.3f} %, "
                         f"worst band {np.nanmax([r['band_pct'] for r in held]):.1f} %, lowest success "
                         f"{min(r['success'] for r in held):.2f}")
        notes.append(f"VioConfig overrides: {overrides or 'none'}")
        write_result("vio_matrix", "Does the VIO hold on camera/IMU rigs it was not tuned on?", [table], threads=1,
                     notes=notes,
                     method=("Each cell is a simulated camera/IMU rig (scene, motion, camera and IMU rates, distortion, "
                             "camera-IMU rotation and lever arm, the time shift its IMU stamps carry, IMU biases) "
                             "rendered noise-free. A trial has its own KLT and front-end seeds and a 1 % one-grey-level "
                             "dither of the frames, as `harness run tio`'s trials. `held out`: the back-end's defaults "
                             "were not chosen on this cell. ATE: 4-DoF, the median over the working trials; band: "
                             "max - min over them, % of the median; success: the share of trials that initialised "
                             "and were never lost for more than 30 frames."))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
