"""Does what follows the pattern correction cost the tracker? tio bands over perturbation trials.

Three cases:

* ``faint``: a camera whose static stripes dominate and whose temporal noise is a quarter of the
  preset's (atrium, figure-eight, 640x512, 200 frames at 20 Hz, distorted, ``pattern_gain`` 3,
  ``temporal_gain`` 0.25): once the pattern is removed the frames are nearly clean.
* ``strong``: the same at full temporal noise (``temporal_gain`` 1).
* ``corridor``: the default tio corridor (640x512, 300 frames), ``--noise`` indoor_severe (the
  project's own camera model) or indep_v1 (the independent family).

For each variant: the 4-DoF ATE median and min-max over the trials, the mean track length's and the
inlier share's min-max, and the failed trials. Run it once plainly and once with
``OPENCV_CPU_DISABLE=AVX2,FMA3`` (what another x86-64 CPU runs).

    .venv/bin/python bench/tio_noharm.py --case faint --variants fpn_video,tidy,tidy_video,tidy_video_v1 --trials 5
    .venv/bin/python bench/tio_noharm.py --case corridor --noise indep_v1 --variants fpn_video,tidy_video,tidy --trials 9
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from machine import machine_line  # bench/machine.py (bench/ is on sys.path when run as a script)  # noqa: E402

CASES = {
    "faint": dict(scene="atrium", trajectory="eight", frames=200, noise="indoor_severe", pattern_gain=3,
                  temporal_gain=0.25, distortion=True, fps=20.0),
    "strong": dict(scene="atrium", trajectory="eight", frames=200, noise="indoor_severe", pattern_gain=3,
                   distortion=True, fps=20.0),
    "corridor": dict(scene="corridor", trajectory="circle", frames=300),
}


def band(values: list[float], fmt: str = "{:.3f}") -> str:
    return f"{fmt.format(min(values))}-{fmt.format(max(values))}" if values else "-"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", choices=sorted(CASES), default="faint")
    ap.add_argument("--noise", default=None, help="noise preset (corridor case; default indoor_severe)")
    ap.add_argument("--variants", default="fpn_video,tidy,tidy_video,tidy_video_v1")
    ap.add_argument("--trials", type=int, default=5)
    ap.add_argument("--json", default=None, help="also write every trial's metrics to this JSON file")
    args = ap.parse_args()

    import harness
    from harness.datasets.synthetic.sequence import SyntheticSequence
    from harness.pipeline import load_pipeline

    kw = dict(CASES[args.case])
    if args.noise:
        kw["noise"] = args.noise
    seq = SyntheticSequence(**kw)
    variants = [v for v in args.variants.split(",") if v]
    print(f"# tio, case {args.case}: {seq.source}, {kw['frames']} frames, {args.trials} trials\n")
    print(f"machine: {machine_line(2, ('numpy', 'cv2', 'onnxruntime'))}\n")
    t0 = time.perf_counter()
    res = harness.run(load_pipeline("tio"), seq, variants=variants, trials=args.trials, sinks=False).variants
    print("| variant | ATE [m] median (min-max) | mean track length | inlier share | failed |")
    print("|---|---|---|---|---:|")
    rows = {}
    for v in variants:
        m, trials = res[v].metrics, [dict(t) for t in res[v].trials]
        ok = [t for t in trials if not t["failed"]]
        ate = "Fail" if m["failed"] else f"{m['ate_rmse']:.3f} ({m['ate_lo']:.3f}-{m['ate_hi']:.3f})"
        print(f"| {v} | {ate} | {band([t['mean_track_length'] for t in ok], '{:.2f}')} | "
              f"{band([t['inlier_ratio'] for t in ok])} | {m['n_failed']} of {len(trials)} |")
        rows[v] = {"metrics": m, "trials": trials}
    print(f"\ntotal {time.perf_counter() - t0:.0f} s")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from result import recorded

    raise SystemExit(recorded('tio_noharm', 'Does what follows the pattern correction cost the tracker? tio bands over perturbation trials')(main)())
