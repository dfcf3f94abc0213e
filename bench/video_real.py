"""Temporal TIDY on real thermal content: panning crops of real frames and real still-camera sequences.

Two kinds of real footage (:mod:`tidy.video_real`), each with a static fixed pattern plus temporal
noise added (:mod:`tidy.noise.video_pattern`: a model written apart from the training generator and
never trained on: smoothed column offsets, row offsets, per-pixel offsets, hot and dead pixels, a
column gain, per-frame Gaussian noise):

* **Panning**: a window slides over one real frame of ``clean/roadscene`` (the reported set) or
  ``clean/infrared100`` (the set the gate and update were tuned on), its vertical speed varying:
  real content with a known motion. At full contrast under moderate noise, and squeezed to a
  fraction of its contrast under strong noise (a low-contrast pan the gate must still open on).
* **Still camera** (``seq/tno_fire``, ``seq/tno_fire_heli``; ``seq/tno_tree`` moves a little):
  smoke, a helicopter and people move in front of a camera that stands still. The gate must stay
  shut (no burn-in): ``tidy_video`` then equals ``tidy``.

Each case runs ``--trials`` pattern/noise seeds. PSNR is against the frames as they were before the
pattern and noise (the real frames' own mild noise included), averaged over the frames from
``--start`` on; ``warm-up`` is ``tidy_video - tidy`` over the frames before. The baselines are the
destriper and, on every ``--bm3d-every``-th evaluated frame (BM3D is slow), BM3D and destripe +
BM3D. ``*_hp`` rows are the earlier estimator (``register=False, block_gate=True``: the high-pass
update and the block gate alone), the ablation.

    .venv/bin/python bench/video_real.py [--data ../shared/data/thermal] [--images 3] [--trials 3]
        [--sets roadscene,infrared100] [--still tno_fire,tno_fire_heli,tno_tree] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))
from machine import machine_line  # noqa: E402
from result import Table, write_result  # noqa: E402

from tidy.noise.video_pattern import add_noise  # noqa: E402
from tidy.video_real import pan_frames, psnr, still_frames  # noqa: E402

DATA = ROOT.parent / "shared" / "data" / "thermal"
STILL = ("tno_fire", "tno_fire_heli", "tno_tree")


def variants(den, bm3d: bool = True) -> dict:
    """Name -> a factory of a fresh per-stream denoiser (uint8 -> uint8)."""
    from tidy.classical import get as classical
    from tidy.video import FpnConfig, VideoDenoiser

    hp = FpnConfig(register=False, block_gate=True)
    v = {
        "none": lambda: (lambda x: x),
        "destripe": lambda: classical("destripe"),
        "tidy": lambda: den,
        "fpn_video_hp": lambda: VideoDenoiser(None, hp),
        "fpn_video": lambda: VideoDenoiser(None),
        "tidy_video_hp": lambda: VideoDenoiser(den, hp),
        "tidy_video": lambda: VideoDenoiser(den),
    }
    if bm3d:
        v["bm3d"] = lambda: classical("bm3d")
        v["destripe_bm3d"] = lambda: classical("destripe_bm3d")
    return v


STATELESS = ("none", "destripe", "tidy", "bm3d", "destripe_bm3d")


def run_case(clean: list[np.ndarray], noisy: list[np.ndarray], den, start: int, bm3d_every: int) -> dict:
    """Per variant: mean PSNR from ``start`` on, and for the temporal ones the gate's updates."""
    out: dict = {}
    for name, make in variants(den, bm3d=bm3d_every > 0).items():
        f = make()
        slow = name in ("bm3d", "destripe_bm3d")
        ps, warm = [], []
        for k, (x, c) in enumerate(zip(noisy, clean)):
            if slow and (k < start or (k - start) % bm3d_every):
                continue  # single-frame: only the frames it is scored on
            y = f(x)
            (ps if k >= start else warm).append(psnr(y, c))
        out[name] = float(np.mean(ps))
        if warm:
            out[name + "@warmup"] = float(np.mean(warm))
        if hasattr(f, "fpn"):
            out[name + "#updates"] = int(f.fpn.updates)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=DATA)
    ap.add_argument("--images", type=int, default=3, help="real frames per clean set to pan over")
    ap.add_argument("--trials", type=int, default=3, help="pattern/noise seeds per case")
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--start", type=int, default=20, help="frames before this are the warm-up")
    ap.add_argument("--bm3d-every", type=int, default=5, help="BM3D on every k-th scored frame (0: none)")
    ap.add_argument("--sets", default="roadscene,infrared100", help="clean sets to pan over ('' for none)")
    ap.add_argument("--still", default=",".join(STILL), help="still-camera sequences ('' for none)")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--no-result", action="store_true", help="do not write docs/results/video_real.json")
    args = ap.parse_args()
    if not (args.data / "clean").is_dir():
        print(f"{args.data}: no real thermal data here (clean/, seq/); pass --data", file=sys.stderr)
        return 2
    import cv2

    from tidy.denoiser import Denoiser

    den = Denoiser.from_pretrained("lite2")
    print(machine_line(1))
    t_start = time.time()
    cases = []
    for set_name in filter(None, args.sets.split(",")):
        files = sorted((args.data / "clean" / set_name).glob("*.png"))[: args.images]
        for f in files:
            img = cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)
            for contrast, sigma in ((1.0, 4.0), (0.3, 8.0)):
                clean = pan_frames(img, n=args.frames, contrast=contrast)
                cases.append((f"pan {set_name}/{f.stem} c{contrast} s{sigma:g}", "pan", set_name, clean, sigma))
    for name in filter(None, args.still.split(",")):
        if (args.data / "seq" / name).is_dir():
            for sigma in (2.0, 4.0, 8.0):
                cases.append((f"still {name} s{sigma:g}", "still", name, still_frames(args.data, name), sigma))
    results = []
    for label, kind, set_name, clean, sigma in cases:
        trials = []
        for t in range(args.trials):
            noisy = add_noise(clean, seed=100 + t, sigma=sigma)
            start = args.start if kind == "pan" else 1
            trials.append(run_case(clean, noisy, den, start, args.bm3d_every if kind == "pan" else 0))
        keys = trials[0].keys()
        row = {"case": label, "kind": kind, "set": set_name, "sigma": sigma,
               "mean": {k: float(np.mean([tr[k] for tr in trials])) for k in keys},
               "min": {k: float(np.min([tr[k] for tr in trials])) for k in keys},
               "max": {k: float(np.max([tr[k] for tr in trials])) for k in keys}}
        gain = [tr["tidy_video"] - tr["tidy"] for tr in trials]
        row["gain"] = gain  # per trial: tidy_video - tidy
        row["warmup_gain"] = [tr["tidy_video@warmup"] - tr["tidy@warmup"] for tr in trials if "tidy@warmup" in tr]
        results.append(row)
        m = row["mean"]
        print(f"{label:44s} tidy {m['tidy']:6.2f}  tidy_video {m['tidy_video']:6.2f} "
              f"(gain {min(gain):+.2f}..{max(gain):+.2f})  fpn_video {m['fpn_video']:6.2f}  "
              f"updates {m['tidy_video#updates']:.0f}/{len(clean) - 1}  [{time.time() - t_start:.0f} s]", flush=True)
    table = _table(results, args.trials)
    if not args.no_result:
        write_result("video_real", "Does temporal TIDY beat single-frame TIDY on real thermal footage?", [table],
                     threads=1,
                     method=("Real footage with a static fixed pattern and temporal noise added (`tidy.noise.video_pattern`, "
                             "a family written apart from the training generator): panning windows over real frames "
                             "(`tidy.video_real.pan_frames`; full contrast with temporal sigma 4 and 0.3 of the contrast "
                             "with sigma 8) and still-camera sequences, where the estimate must not burn the scene in. "
                             f"PSNR over the frames from {args.start} on (pans); warm-up: tidy_video - tidy before them; "
                             f"BM3D on every {args.bm3d_every}-th scored frame; updates: frames the pattern estimate "
                             "learnt from."))
    if args.json:
        args.json.write_text(json.dumps({"machine": machine_line(1), "args": {k: str(v) for k, v in vars(args).items()},
                                         "results": results}, indent=1))
    return 0


COLS = ["none", "destripe", "bm3d", "destripe_bm3d", "tidy", "fpn_video_hp", "fpn_video", "tidy_video_hp", "tidy_video"]


def _table(results: list[dict], trials: int) -> Table:
    """The PSNR table (mean over the trials), printed and returned for the result page."""
    header = ["case", *COLS, "tidy_video - tidy", "its band", "warm-up band", "updates"]
    rows = []
    for r in results:
        m, g, wg = r["mean"], r["gain"], r["warmup_gain"]
        rows.append([r["case"], *[m.get(c) for c in COLS], float(np.mean(g)), f"{min(g):+.2f}..{max(g):+.2f}",
                     f"{min(wg):+.2f}..{max(wg):+.2f}" if wg else "-", round(m["tidy_video#updates"])])
    print("\n| " + " | ".join(header) + " |")
    print("|---" * len(header) + "|")
    for row in rows:
        print("| " + " | ".join("-" if v is None else f"{v:.2f}" if isinstance(v, float) else str(v) for v in row) + " |")
    return Table(f"PSNR dB against the frames before the pattern and noise (mean over {trials} seeds)", header, rows,
                 digits={c: 2 for c in [*COLS, "tidy_video - tidy"]})


if __name__ == "__main__":
    raise SystemExit(main())
