"""Wall time of one ``harness sweep`` with 1 and 2 local workers, and on a local Ray.

Four small synthetic OBV bags (``--frames`` frames at ``--width`` x ``--height``, written once into
``--work``), tio with ``--variants`` and ``--trials``; each configuration sweeps into a fresh
folder, so nothing is reused. Prints the machine, each wall time and the speed-up over 1 worker.

    .venv/bin/python bench/sweep_speed.py [--frames 120] [--no-ray]
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from machine import machine_line  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=256)
    ap.add_argument("--variants", default="none,destripe,fpn_video")
    ap.add_argument("--trials", type=int, default=2)
    ap.add_argument("--no-ray", action="store_true")
    ap.add_argument("--work", type=Path, default=None, help="folder for the bags and sweeps (default: a temporary one)")
    args = ap.parse_args()

    from harness.cli import main as harness
    from harness.sweep import SweepConfig, run_sweep

    work = args.work or Path(tempfile.mkdtemp(prefix="sweep_speed_"))
    bags = []
    for scene, path in (("corridor", "circle"), ("room", "circle"), ("atrium", "eight"), ("corridor", "eight")):
        out = work / "bags" / f"{scene}_{path}"
        bag = out / f"{scene}_{path}.bag"
        if not bag.is_file():
            harness(["synth", "--scene", scene, "--trajectory", path, "--frames", str(args.frames), "--width", str(args.width),
                     "--height", str(args.height), "--format", "obv", "--out", str(out), "--no-progress"])
        bags.append(str(bag))
    variants = args.variants.split(",")
    print(machine_line(2, ("numpy", "cv2")))
    print(f"{len(bags)} sequences x {len(variants)} variants x {args.trials} trials, {args.frames} frames "
          f"{args.width}x{args.height}\n")
    configs = [("1 worker", dict(workers=1)), ("2 workers", dict(workers=2))]
    if not args.no_ray:
        configs.append(("Ray, local mode (2 CPUs)", dict(ray="")))
    times = {}
    for name, kw in configs:
        dest = work / f"sweep_{name.split()[0]}"
        shutil.rmtree(dest, ignore_errors=True)
        t = time.perf_counter()
        res = run_sweep(SweepConfig(pipeline="tio", sequences=bags, out=str(dest), variants=variants, trials=args.trials,
                                    **kw))  # fmt: skip
        times[name] = time.perf_counter() - t
        assert not res.failed(), res.failed()
    print("| executor | wall s | speed-up over 1 worker |")
    print("|---|---:|---:|")
    for name, t in times.items():
        print(f"| {name} | {t:.1f} | {times['1 worker'] / t:.2f} |")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from result import recorded

    raise SystemExit(recorded('sweep_speed', 'Wall time of one ``harness sweep`` with 1 and 2 local workers, and on a local Ray')(main)())
