"""The regression gate's error rates on the committed baseline: false alarms per suite run, and power.

Runs no pipeline. Each row's baseline trials are split at random, without replacement, into a
pseudo-check of the check's size and a pseudo-baseline of the rest, and the gate's rule
(:func:`harness.regress.compare.compare_row`) judges every row (:mod:`harness.regress.calibration`;
``harness regress --calibrate DRAWS`` prints the same for one factor). The power of a ``F`` x worse
ATE on one row is the share of draws in which the gate flags that row when its pseudo-check's ATE is
multiplied by ``F``.

    .venv/bin/python bench/regress_calibration.py [--draws 2000] [--factors 1.5,2,3]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from result import Table, write_result  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite", default="default")
    ap.add_argument("--draws", type=int, default=2000, help="false-alarm draws (power: a fifth of them a row)")
    ap.add_argument("--factors", default="1.5,2,3", help="ATE factors whose power is estimated")
    ap.add_argument("--no-result", action="store_true", help="do not write docs/results/regress_calibration.json")
    args = ap.parse_args(argv)
    from harness.regress import load_baseline, load_suite
    from harness.regress.calibration import calibrate

    suite = load_suite(args.suite)
    path = suite.baseline_path()
    base = load_baseline(path)
    factors = [float(f) for f in args.factors.split(",") if f.strip()]
    cals = {}
    for f in factors:
        cals[f] = calibrate(suite, base, draws=args.draws, power_draws=max(1, args.draws // 5), factor=f,
                            baseline_path=str(path))
        print(cals[f].text(), flush=True)
    fa = cals[factors[0]].false_alarms
    rows_fa = [[fa.draws, fa.rows, fa.rate, fa.upper(), fa.level, len(fa.unreachable)]]
    pw_rows = []
    for f, cal in cals.items():
        lo, hi = cal.power.range
        pw_rows.append([f"{f:g}x", cal.power.median, lo, hi, len(cal.power.per_row) - len(cal.power.unreachable),
                        cal.power.draws])
    keys = sorted(cals[factors[0]].power.per_row)
    per_row = [[k, *[None if k in cals[f].power.unreachable else cals[f].power.per_row[k] for f in factors]] for k in keys]
    rel = Path(path).resolve()
    try:
        rel = rel.relative_to(Path(__file__).resolve().parents[1])
    except ValueError:
        pass
    tables = [
        Table("False alarms per suite run", ["draws", "rows with trials", "rate", "3-sigma upper bound",
                                             "per-metric level", "rows the split cannot test"], rows_fa,
              digits={"rate": 4, "3-sigma upper bound": 4, "per-metric level": 4}),
        Table("Power for an ATE F times worse on one row", ["F", "median over rows", "lowest row", "highest row",
                                                            "rows", "draws a row"], pw_rows, digits={}),
        Table("Power per row", ["row", *[f"{f:g}x" for f in factors]], per_row, digits={}),
    ]
    if not args.no_result:
        write_result("regress_calibration", "How often does the regression gate cry wolf, and what does it catch?",
                     tables, method=(f"Split draws of the committed baseline `{rel.as_posix()}` (suite `{args.suite}`): "
                                     "each row's trials split at random, without replacement, into a pseudo-check of "
                                     "the check's size and a pseudo-baseline of the rest, judged by the gate's rule. "
                                     "The pseudo-baseline is smaller than the real one, which errs towards more false "
                                     "alarms and less power. Rows whose split sizes cannot reach the per-metric level "
                                     "(`-` in the last table) count in neither figure; their share of working trials "
                                     "is still judged. `tests/test_regress_calibration.py` bounds the rate."),
                     notes=[f"false-alarm draws {args.draws}; power draws {max(1, args.draws // 5)} a row"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
