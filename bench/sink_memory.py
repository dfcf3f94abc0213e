"""Max RSS of ``harness run`` with and without each recording sink, at several frame counts.

One synthetic OBV bag with clean frames (corridor, circle, ``--width`` x ``--height``, as many
frames as the largest ``--frames``; written once into ``--work`` and reused), then for every frame
count and sink set (none, MCAP only, Rerun only, both) one ``harness run tio --variants
none,tidy_video --trials 1 --max-frames N`` in its own subprocess, whose peak resident memory
comes from ``os.wait4`` (that child alone). Memory that grows with the run shows as a difference
between the frame counts within a row. Prints the machine, its load, and a markdown table.

``--repo DIR`` runs the harness of another checkout (``PYTHONPATH=DIR``, e.g. a worktree of an
older revision) with this Python, for a before/after comparison on the same bag and machine.

    .venv/bin/python bench/sink_memory.py                       # 300 and 2000 frames, 4 sink sets
    .venv/bin/python bench/sink_memory.py --frames 100,300 --sinks rerun,both --jobs 2
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

from machine import load_average, machine_line  # noqa: E402

SINKS = {"none": ["--no-rerun", "--no-mcap"], "mcap": ["--no-rerun"], "rerun": ["--no-mcap"], "both": []}


def make_bag(work: Path, frames: int, width: int, height: int, repo: Path) -> Path:
    bag = work / f"corridor_circle_{width}x{height}_{frames}.bag"
    if not bag.is_file():
        work.mkdir(parents=True, exist_ok=True)
        subprocess.run([sys.executable, "-m", "harness.cli", "synth", "--scene", "corridor", "--trajectory", "circle",
                        "--frames", str(frames), "--width", str(width), "--height", str(height), "--format", "obv",
                        "--out", str(work), "--name", bag.stem, "--no-progress"], check=True, env=_env(repo))  # fmt: skip
    return bag


def _env(repo: Path) -> dict:
    return dict(os.environ, PYTHONPATH=str(repo), OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "2"))


def max_rss_mb(bag: Path, frames: int, sinks: str, variants: str, repo: Path) -> tuple[float, float]:
    """(max RSS in MB, wall seconds) of one run in its own process."""
    with tempfile.TemporaryDirectory(prefix="sink_memory_") as out:
        cmd = [sys.executable, "-m", "harness.cli", "run", "tio", "--seq", str(bag), "--variants", variants,
               "--trials", "1", "--max-frames", str(frames), "--out", out, "--no-progress", *SINKS[sinks]]  # fmt: skip
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, env=_env(repo), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        _, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
        err = proc.stderr.read()
        proc.stderr.close()
        if proc.returncode != 0:
            raise SystemExit(f"error: {' '.join(cmd)} failed (rc {proc.returncode}): {err.strip().splitlines()[-1:]}")
        return usage.ru_maxrss / 1024.0, time.perf_counter() - t0  # ru_maxrss is in KiB on Linux


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", default="300,2000", help="comma-separated frame counts")
    ap.add_argument("--sinks", default="none,mcap,rerun,both", help=f"comma-separated sink sets of {', '.join(SINKS)}")
    ap.add_argument("--variants", default="none,tidy_video")
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=256)
    ap.add_argument("--jobs", type=int, default=1, help="measurements at once (each its own process)")
    ap.add_argument("--repo", type=Path, default=ROOT, help="checkout whose harness runs (default: this one)")
    ap.add_argument("--work", type=Path, default=Path(os.path.expanduser("~/.cache/tidy-harness/bench/sink_memory")),
                    help="folder for the synthetic bag (kept and reused)")
    args = ap.parse_args()
    frames = [int(f) for f in args.frames.split(",")]
    sets = [s for s in args.sinks.split(",") if s]
    bad = [s for s in sets if s not in SINKS]
    if bad:
        ap.error(f"unknown sink set(s) {', '.join(bad)}; valid: {', '.join(SINKS)}")
    repo = args.repo.resolve()
    bag = make_bag(args.work, max(frames), args.width, args.height, repo)
    rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=repo, capture_output=True, text=True).stdout.strip() \
        or "not a git checkout"
    print(f"# sink memory: tio, variants {args.variants}, 1 trial, {bag.name} (clean frames), harness of {repo} ({rev})")
    print(f"# {machine_line(int(os.environ.get('OMP_NUM_THREADS', '2')), modules=('torch', 'rerun', 'mcap'))}")
    jobs = [(s, f) for s in sets for f in frames]
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        res = dict(zip(jobs, pool.map(lambda j: max_rss_mb(bag, j[1], j[0], args.variants, repo), jobs)))
    print(f"# load average at the end {'/'.join(f'{x:.1f}' for x in load_average())}; {args.jobs} measurement(s) at once\n")
    print("| sinks | " + " | ".join(f"{f} frames: max RSS [MB] (wall s)" for f in frames) + " |")
    print("|---|" + "---|" * len(frames))
    for s in sets:
        print(f"| {s} | " + " | ".join(f"{res[(s, f)][0]:.0f} ({res[(s, f)][1]:.0f})" for f in frames) + " |")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from result import recorded

    raise SystemExit(recorded('sink_memory', 'Max RSS of ``harness run`` with and without each recording sink, at several frame counts')(main)())
