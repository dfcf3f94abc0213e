"""Do the perturbation bands hold another CPU's result? The same runs on OpenCV's own code paths
and with some switched off (``OPENCV_CPU_DISABLE``), side by side.

For the regression suite (``--suite default``) each CPU setting writes a baseline with the suite's
``baseline_trials`` into ``--out`` (``harness regress --update --baseline ...``); for a pipeline run
(``--run "tio --seq synthetic/corridor_circle"``) each setting runs ``harness run`` with
``--trials``. The table gives per row the median and min-max band of every setting and whether each
median lies inside the plain band and the plain median inside the other's band.

    python bench/cpu_bands.py --suite default --out /tmp/bands
    python bench/cpu_bands.py --run "tio" --trials 9 --out /tmp/bands_demo
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import statistics
import subprocess
import sys
import time
from pathlib import Path

SETTINGS = {"plain": "", "sse4": "AVX2,FMA3"}


def _env(disable: str) -> dict:
    env = dict(os.environ)
    env.pop("OPENCV_CPU_DISABLE", None)
    if disable:
        env["OPENCV_CPU_DISABLE"] = disable
    return env


def suite_rows(suite: str, out: Path, setting: str, workers: int) -> dict[str, list]:
    """Row key -> the ATE of every trial (``None`` where a trial failed), from a baseline written
    under ``setting`` (reused when it exists)."""
    path = out / f"{suite}_{setting}.json"
    if not path.exists():
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "harness.cli", "regress", "--suite", suite, "--update", "--quiet",
                        "--baseline", str(path), "--workers", str(workers)], env=_env(SETTINGS[setting]), check=True)
        print(f"# {setting}: {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    rows = json.loads(path.read_text())["rows"]
    return {k: (r.get("trials") or {}).get("ate_rmse") for k, r in rows.items() if k.startswith("tio/")}


def run_rows(run: str, trials: int, out: Path, setting: str) -> dict[str, list]:
    """Variant -> the ATE of every trial, from ``harness run <run>`` under ``setting``."""
    d = out / f"run_{setting}"
    if not list(d.glob("**/metrics.json")):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "harness.cli", "run", *shlex.split(run), "--trials", str(trials),
                        "--out", str(d), "--no-rerun", "--no-mcap"], env=_env(SETTINGS[setting]), check=True)
        print(f"# {setting}: {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    m = json.loads(next(d.glob("**/metrics.json")).read_text())
    return {v: r.get("ate_trials") for v, r in m["variants"].items()}


def _band(vals: list | None) -> tuple[float, float, float, int, int] | None:
    ok = [v for v in (vals or []) if v is not None]
    if not ok:
        return None
    return statistics.median(ok), min(ok), max(ok), len(ok), len(vals or [])


def table(rows: dict[str, dict[str, list]]) -> str:
    names = list(rows)
    ref = names[0]
    head = "| row | " + " | ".join(f"{n}: median (min-max) [ok/trials]" for n in names) + " | each median in the other's band |"
    lines = [head, "|" + "---|" * (len(names) + 2)]
    n_in = n_all = 0
    for key in sorted(rows[ref]):
        bands = {n: _band(rows[n].get(key)) for n in names}
        cells = ["Fail" if b is None else f"{b[0]:.4f} ({b[1]:.4f}-{b[2]:.4f}) [{b[3]}/{b[4]}]" for b in bands.values()]
        verdict = []
        for n in names[1:]:
            a, b = bands[ref], bands[n]
            if a is None or b is None:
                verdict.append("both Fail" if a is None and b is None else "one Fail")
                continue
            inside = a[1] <= b[0] <= a[2] and b[1] <= a[0] <= b[2]
            n_in += inside
            n_all += 1
            verdict.append("yes" if inside else "**no**")
        lines.append(f"| {key} | " + " | ".join(cells) + " | " + ", ".join(verdict) + " |")
    lines.append(f"\n{n_in} of {n_all} comparable rows: each median inside the other's band.")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--suite", help="a regress suite (its baseline_trials)")
    g.add_argument("--run", help="arguments of `harness run`, e.g. \"tio --seq synthetic/corridor_circle\"")
    ap.add_argument("--trials", type=int, default=9, help="trials of --run (default 9)")
    ap.add_argument("--out", required=True, help="folder for the runs (re-runs reuse them)")
    ap.add_argument("--workers", type=int, default=2, help="regress workers (default 2)")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = {s: suite_rows(a.suite, out, s, a.workers) if a.suite else run_rows(a.run, a.trials, out, s) for s in SETTINGS}
    print(table(rows))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from result import recorded

    raise SystemExit(recorded('cpu_bands', "Do the perturbation bands hold another CPU's result?")(main)())
