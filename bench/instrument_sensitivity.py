"""Where the tio front-end's sensitivity enters, one stage at a time.

The odometry's ATE moves when OpenCV runs other SIMD code paths (``OPENCV_CPU_DISABLE``), which is
what another x86-64 CPU does. This script separates the stages: the denoised 8-bit frames of each
variant are computed once and saved, then every stage runs in a subprocess under each CPU setting:

* **KLT** (LK, forward-backward check, F-RANSAC, Shi-Tomasi detection) on the same frames: how far
  the tracked points move between CPU settings at the first frames, and the frame from which the
  set of live feature ids differs;
* **odometry** (E-RANSAC, recoverPose, PnP RANSAC and LM refinement, keyframe and initialisation
  thresholds) on *the same tracks* under each CPU setting: whether it amplifies anything by itself;
* **odometry fed perturbed tracks**: the plain tracks plus a 1e-6 px or 1e-3 px jitter, or in a
  shuffled order: how a sub-pixel change of the tracks becomes an ATE change;
* **the image**: a dither of the 8-bit frames the KLT sees (+-1 grey level on 1 % of the pixels, as
  the pipeline's trials do) against the CPU change, end to end;
* **the first OpenCV call that differs**: every call of the odometry logged (inputs hashed before the
  call, outputs after) under both CPU settings on the same tracks, and where the two estimates part.

``python bench/instrument_sensitivity.py --seq room --variants none,destripe,tidy,clean --out /tmp/sens``
prints the tables; the frames and every stage's output stay in ``--out`` (re-runs reuse them).
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

SEQUENCES = {  # the regress suite's tio sequences (harness/suites/default.yaml)
    "corridor": dict(scene="corridor", trajectory="circle", noise="indoor_severe", frames=120, width=320, height=256, seed=0),
    "atrium": dict(scene="atrium", trajectory="circle", noise="indoor_severe", frames=120, width=320, height=256, seed=1),
    "room": dict(scene="room", trajectory="eight", noise="indoor_severe", frames=120, width=320, height=256, seed=2),
}
CPUS = {"plain": "", "avx2": "AVX512-SKX,AVX512-CLX", "sse4": "AVX2,FMA3"}  # OPENCV_CPU_DISABLE values


def _sequence(spec: dict):
    from harness.datasets.synthetic.sequence import SyntheticSequence

    return SyntheticSequence(**spec)


def make_frames(seq_name: str, variants: list[str], out: Path) -> None:
    """The tone-mapped, denoised 8-bit frames of every variant (``frames_<v>.npy``) and the frames'
    metadata without images (``meta.pkl``)."""
    from harness.pipeline import load_pipeline
    from harness.stages.denoiser_registry import make_denoiser
    from harness.tonemapping import StreamToneMapper

    cfg = load_pipeline("tio")
    seq = _sequence(SEQUENCES[seq_name])
    noisy, clean = StreamToneMapper(cfg.tonemap), StreamToneMapper(cfg.tonemap)
    dens = {v: make_denoiser(cfg.variant(v).denoiser, cfg.variant(v).params) for v in variants
            if cfg.variant(v).denoiser != "oracle_clean"}
    imgs: dict[str, list] = {v: [] for v in variants}
    meta = []
    for fr in seq.frames():
        x8, c8 = noisy(fr.image), clean(fr.clean)
        for v in variants:
            imgs[v].append(c8 if v not in dens else dens[v](x8))
        fr.image = fr.clean = fr.gt_depth = fr.right = fr.clean_right = None
        meta.append(fr)
    out.mkdir(parents=True, exist_ok=True)
    for v, ims in imgs.items():
        np.save(out / f"frames_{v}.npy", np.stack(ims))
    with open(out / "meta.pkl", "wb") as f:
        pickle.dump({"frames": meta, "seq": SEQUENCES[seq_name]}, f)


def _ctx(seq, seed: int):
    from harness.stages.base import StageContext

    return StageContext(sequence=seq, variant="v", trial=0, seed=seed, ground_truth=seq.ground_truth())


def run_klt(d: Path, variant: str, tag: str, dither: float, dither_seed: int) -> None:
    """KLT over the saved frames of ``variant`` (in this process's CPU setting) -> ``tracks_<v>_<tag>.pkl``."""
    from harness.core.run_types import FrameData
    from harness.core.tracks import TrackFrame
    from harness.pipeline import load_pipeline
    from harness.config import from_dict
    from harness.stages.klt_stage import KLTStage, dither_u8

    meta = pickle.load(open(d / "meta.pkl", "rb"))
    seq = _sequence(meta["seq"])
    frames = np.load(d / f"frames_{variant}.npy")
    cfg = load_pipeline("tio")
    kcfg = from_dict(KLTStage.Config, {**cfg.stages[0].params, "dither_fraction": 0.0}, "klt")
    st = KLTStage(kcfg, _ctx(seq, 0))  # the stage's own dither off: this script applies it
    rng = np.random.default_rng(dither_seed)
    out = []
    for fr, img in zip(meta["frames"], frames):
        fd = FrameData(frame=fr, input8=img, image8=dither_u8(img, dither, rng))
        st.process(fd)
        out.append(fd.output("klt", TrackFrame))
    with open(d / f"tracks_{variant}_{tag}.pkl", "wb") as f:
        pickle.dump(out, f)


def run_odo(d: Path, variant: str, tracks_tag: str, tag: str, seeds: list[int], jitter: float, shuffle: bool) -> None:
    """The odometry over saved tracks, one run per seed -> ``odo_<v>_<tag>.json``."""
    import dataclasses

    from harness.config import from_dict
    from harness.core.run_types import FrameData
    from harness.pipeline import load_pipeline
    from harness.stages.odometry_stage import OdometryStage, PoseFrame

    meta = pickle.load(open(d / "meta.pkl", "rb"))
    seq = _sequence(meta["seq"])
    tracks = pickle.load(open(d / f"tracks_{variant}_{tracks_tag}.pkl", "rb"))
    cfg = load_pipeline("tio")
    ocfg = from_dict(OdometryStage.Config, cfg.stages[1].params, "odometry")
    res = []
    for s in seeds:
        st = OdometryStage(ocfg, _ctx(seq, s))
        rng = np.random.default_rng(10_000 + s)
        poses, kfs, n_map = [], [], []
        for fr, tf in zip(meta["frames"], tracks):
            if jitter or shuffle:
                order = rng.permutation(len(tf.ids)) if shuffle else np.arange(len(tf.ids))
                j = rng.normal(0, jitter, tf.pts.shape) if jitter else 0.0
                tf = dataclasses.replace(tf, ids=tf.ids[order], pts=tf.pts[order] + (j if np.isscalar(j) else j[order]),
                                         pts_undist=tf.pts_undist[order] + (j if np.isscalar(j) else j[order]),
                                         status=tf.status[order], track_len=tf.track_len[order])
            fd = FrameData(frame=fr, input8=None, image8=None)
            fd.outputs["klt"] = tf
            st.process(fd)
            T = fd.output("odometry", PoseFrame).T_world_cam
            poses.append(None if T is None else [float(x) for x in T[:3, 3]])
            kfs.append(st.odo._keyframes)
            n_map.append(len(st.odo._map))
        m = st.summary()
        r = {k: m.get(k) for k in ("ate_rmse", "failed", "init_frame", "keyframes", "reinitialisations",
                                   "n_lost", "segments", "coverage")}
        res.append(dict(r, positions=poses, keyframes_so_far=kfs, map_points=n_map))
    (d / f"odo_{variant}_{tag}.json").write_text(json.dumps(res))


TRACED = ("findEssentialMat", "recoverPose", "solvePnPRansac", "solvePnPRefineLM", "projectPoints", "Rodrigues")


def run_trace(d: Path, variant: str, tag: str) -> None:
    """The odometry (seed 0) over the plain tracks with every OpenCV call it makes logged as
    ``(function, frame, hash of the inputs before the call, hash of the outputs)`` -> ``trace_<v>_<tag>.json``."""
    import hashlib

    import cv2

    log, frame = [], [0]

    def digest(x) -> str:
        m = hashlib.sha1()

        def add(o):
            if isinstance(o, np.ndarray):
                m.update(np.ascontiguousarray(o).tobytes())
            elif isinstance(o, (tuple, list)):
                for e in o:
                    add(e)
            else:
                m.update(repr(o if isinstance(o, (int, float, bool, type(None))) else type(o)).encode())

        add(x)
        return m.hexdigest()[:12]

    for name in TRACED:
        fn = getattr(cv2, name)

        def wrapped(*a, _fn=fn, _name=name, **k):
            before = digest((a, sorted(k.items())))  # before: some calls write into their arguments
            out = _fn(*a, **k)
            log.append((_name, frame[0], before, digest(out)))
            return out

        setattr(cv2, name, wrapped)
    import harness.stages.odometry_stage as odometry_stage

    orig = odometry_stage.OdometryStage.process

    def counting(self, fd):
        orig(self, fd)
        frame[0] += 1

    odometry_stage.OdometryStage.process = counting
    run_odo(d, variant, "plain", f"trace_{tag}", [0], 0.0, False)
    (d / f"trace_{variant}_{tag}.json").write_text(json.dumps(log))


def _first_divergence(d: Path, v: str) -> dict:
    """The first OpenCV call whose inputs agree between the plain and the SSE4 run but whose outputs do not."""
    a = json.loads((d / f"trace_{v}_plain.json").read_text())
    b = json.loads((d / f"trace_{v}_sse4.json").read_text())
    for x, y in zip(a, b):
        if x[2] != y[2]:
            return {"first_input_difference": x[0], "frame": x[1]}
        if x[3] != y[3]:
            return {"first_output_difference": x[0], "frame": x[1], "identical_calls_before": a.index(x)}
    return {"identical_calls": min(len(a), len(b))}


def _sub(cpu: str, *args: str) -> None:
    env = dict(os.environ, OPENCV_CPU_DISABLE=CPUS[cpu])
    subprocess.run([sys.executable, __file__, *args], env=env, check=True)


def _tracks_diff(a, b) -> dict:
    """How two track streams of the same frames differ: the first frame whose points differ, the
    largest point difference at that frame, and the first frame whose live id sets differ."""
    first_pt = first_ids = None
    dmax = 0.0
    same_ids_frames = 0
    for k, (ta, tb) in enumerate(zip(a, b)):
        if np.array_equal(ta.ids, tb.ids):
            same_ids_frames += 1
            dp = np.abs(ta.pts - tb.pts).max() if len(ta.ids) else 0.0
            if dp > 0 and first_pt is None:
                first_pt, dmax = k, float(dp)
        elif first_ids is None:
            first_ids = k
    return {"first_point_diff_frame": first_pt, "point_diff_px": dmax, "first_id_diff_frame": first_ids,
            "frames_with_same_ids": same_ids_frames}


def _pose_divergence(d: Path, v: str) -> list[dict]:
    """Per seed, plain against SSE4 odometry on the same tracks: the first frame whose pose differs
    and by how much, the first frame whose map size or keyframe count differs, and the distance
    between the two estimates 5 frames after that and at the end (in the estimate's own units, the
    first baseline's length)."""
    a = json.loads((d / f"odo_{v}_plain.json").read_text())
    b = json.loads((d / f"odo_{v}_plainklt_sse4odo.json").read_text())
    out = []
    for ra, rb in zip(a, b):
        dist = [None if (pa is None or pb is None) else float(np.linalg.norm(np.subtract(pa, pb)))
                for pa, pb in zip(ra["positions"], rb["positions"])]
        first = next((k for k, x in enumerate(dist) if x), None)
        flip = next((k for k, (x, y, p, q) in enumerate(zip(ra["map_points"], rb["map_points"], ra["keyframes_so_far"],
                                                             rb["keyframes_so_far"])) if x != y or p != q), None)
        def at(k):
            return None if k is None or k >= len(dist) or dist[k] is None else float(f"{dist[k]:.2g}")
        out.append({"first_pose_diff_frame": first, "diff_then": at(first), "first_decision_flip_frame": flip,
                    "diff_before_flip": at(None if flip is None else flip - 1), "diff_5_after_flip": at(None if flip is None else flip + 5),
                    "diff_at_end": at(len(dist) - 1)})
    return out


def _ates(d: Path, v: str, tag: str) -> list:
    return [None if r["failed"] else round(r["ate_rmse"], 4) for r in json.loads((d / f"odo_{v}_{tag}.json").read_text())]


def study(seq: str, variants: list[str], out: Path, seeds: int, dithers: int) -> None:
    d = out / seq
    if not (d / "meta.pkl").exists():
        t0 = time.perf_counter()
        make_frames(seq, variants, d)
        print(f"# frames of {seq}: {time.perf_counter() - t0:.0f} s", flush=True)
    seed_list = ",".join(str(s) for s in range(seeds))
    report = {}
    for v in variants:
        for cpu in CPUS:
            _sub(cpu, "klt", str(d), v, cpu)
            _sub(cpu, "odo", str(d), v, cpu, cpu, seed_list)  # the whole chain in one CPU setting
        _sub("plain", "odo", str(d), v, "sse4", "sse4klt_plainodo", seed_list)  # KLT alone perturbed
        _sub("sse4", "odo", str(d), v, "plain", "plainklt_sse4odo", seed_list)  # odometry alone perturbed
        for jit in ("1e-6", "1e-3"):
            _sub("plain", "odo", str(d), v, "plain", f"jit{jit}", seed_list, "--jitter", jit)
        _sub("plain", "odo", str(d), v, "plain", "shuffle", seed_list, "--shuffle")
        for cpu in ("plain", "sse4"):
            _sub(cpu, "trace", str(d), v, cpu)
        for k in range(dithers):
            _sub("plain", "klt", str(d), v, f"dither{k}", "--dither", "0.01", "--dither-seed", str(k))
            _sub("plain", "odo", str(d), v, f"dither{k}", f"dither{k}", "0")
        tr = {c: pickle.load(open(d / f"tracks_{v}_{c}.pkl", "rb")) for c in CPUS}
        rep = {"klt_avx2_vs_plain": _tracks_diff(tr["plain"], tr["avx2"]),
               "klt_sse4_vs_plain": _tracks_diff(tr["plain"], tr["sse4"]),
               "klt_dither0_vs_plain": _tracks_diff(tr["plain"], pickle.load(open(d / f"tracks_{v}_dither0.pkl", "rb")))}
        for tag in ("plain", "avx2", "sse4", "sse4klt_plainodo", "plainklt_sse4odo", "jit1e-6", "jit1e-3", "shuffle"):
            rep[f"ate_{tag}"] = _ates(d, v, tag)
        rep["ate_dither"] = [_ates(d, v, f"dither{k}")[0] for k in range(dithers)]
        rep["opencv_first_divergence"] = _first_divergence(d, v)
        rep["pose_divergence"] = _pose_divergence(d, v)
        odo = json.loads((d / f"odo_{v}_plain.json").read_text())
        odo_sse = json.loads((d / f"odo_{v}_plainklt_sse4odo.json").read_text())
        rep["init_kf_plain"] = [(r["init_frame"], r["keyframes"], r["reinitialisations"]) for r in odo]
        rep["init_kf_sse4odo"] = [(r["init_frame"], r["keyframes"], r["reinitialisations"]) for r in odo_sse]
        report[v] = rep
        print(json.dumps({v: rep}, indent=1), flush=True)
    (d / "report.json").write_text(json.dumps(report, indent=1))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd")
    s = sub.add_parser("study")
    s.add_argument("--seq", default="room", choices=sorted(SEQUENCES))
    s.add_argument("--variants", default="none,destripe,tidy,clean")
    s.add_argument("--out", default="/tmp/instrument_sensitivity")
    s.add_argument("--seeds", type=int, default=5)
    s.add_argument("--dithers", type=int, default=5)
    k = sub.add_parser("klt")
    k.add_argument("dir"), k.add_argument("variant"), k.add_argument("tag")
    k.add_argument("--dither", type=float, default=0.0), k.add_argument("--dither-seed", type=int, default=0)
    o = sub.add_parser("odo")
    o.add_argument("dir"), o.add_argument("variant"), o.add_argument("tracks"), o.add_argument("tag"), o.add_argument("seeds")
    o.add_argument("--jitter", type=float, default=0.0), o.add_argument("--shuffle", action="store_true")
    t = sub.add_parser("trace")
    t.add_argument("dir"), t.add_argument("variant"), t.add_argument("tag")
    a = ap.parse_args(argv)
    if a.cmd == "trace":
        run_trace(Path(a.dir), a.variant, a.tag)
    elif a.cmd == "klt":
        run_klt(Path(a.dir), a.variant, a.tag, a.dither, a.dither_seed)
    elif a.cmd == "odo":
        run_odo(Path(a.dir), a.variant, a.tracks, a.tag, [int(x) for x in a.seeds.split(",")], a.jitter, a.shuffle)
    else:
        study(a.seq, a.variants.split(","), Path(a.out), a.seeds, a.dithers)


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from result import recorded

    raise SystemExit(recorded('instrument_sensitivity', "Where the tio front-end's sensitivity enters, one stage at a time")(main)())
