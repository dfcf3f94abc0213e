"""``harness regress [--suite FILE] [--baseline FILE] [--update] [--tolerance-scale X] [self-tests]``.

Self-tests (each must make the gate fail): ``--worsen VARIANTS``, ``--swap ROW=VARIANT``,
``--param STAGE.KEY=VALUE`` (e.g. ``odometry.use_gyro=false``). ``--calibrate`` runs nothing: it
measures the gate's false-alarm rate per suite run and its power for a 1.5x ATE regression on the
baseline's own trials (:mod:`harness.regress.calibration`).

A thin layer over :func:`harness.regress.regress`: runs the suite, prints the table of baseline,
new value and delta per metric, and exits 1 listing the offending rows when anything regressed.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from harness.commands._args import comma_list


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--suite", default="default",
                   help="suite name (harness/suites/<name>.yaml) or a path to a suite YAML (default: default)")
    p.add_argument("--baseline", default=None,
                   help="baseline JSON to compare with or, with --update, to write (default: the suite's "
                        "'baseline', else <suite>.json beside the suite file: harness/suites/default.json)")
    p.add_argument("--update", action="store_true",
                   help="run the suite and rewrite the baseline with its results (in a checkout, the committed "
                        "file the suite names; the path written is printed)")
    p.add_argument("--tolerance-scale", type=float, default=1.0,
                   help="multiply every tolerance by this factor (e.g. 2 on a noisier machine)")
    p.add_argument("--worsen", default=None, metavar="VARIANTS",
                   help="self-test: run these comma-separated variants with the add_noise denoiser under their "
                        "own baseline rows; the suite must then report a regression")
    p.add_argument("--swap", default=None, metavar="ROW=VARIANT[,...]",
                   help="self-test: run VARIANT's denoiser under ROW's baseline rows (tidy=destripe: the "
                        "destriper posing as TIDY); the suite must report it where the baseline separates them")
    p.add_argument("--param", action="append", default=[], metavar="STAGE.KEY=VALUE",
                   help="override a stage parameter in every run with that stage (VALUE is YAML: "
                        "odometry.use_gyro=false); repeatable")
    p.add_argument("--calibrate", type=int, default=None, metavar="DRAWS",
                   help="run no pipeline: measure the gate's false-alarm rate per suite run over DRAWS split "
                        "draws of the baseline's trials, and its power for a 1.5x ATE regression per row")
    p.add_argument("--changed-only", action="store_true", help="print only metrics that moved beyond their tolerance")
    p.add_argument("--quiet", action="store_true", help="no per-run progress lines")
    p.add_argument("--workers", type=int, default=1,
                   help="runs at once on a local process pool (harness sweep's executor; default 1)")


def _pairs(text: str, flag: str) -> dict[str, str]:
    from harness.errors import HarnessUsageError

    out = {}
    for item in comma_list(text, flag):
        a, sep, b = item.partition("=")
        if not sep or not a.strip() or not b.strip():
            raise HarnessUsageError(f"{flag}: expected ROW=VARIANT, got {item!r}")
        out[a.strip()] = b.strip()
    return out


def _stage_params(items: list[str]) -> dict[str, dict]:
    import yaml

    from harness.errors import HarnessUsageError

    out: dict[str, dict] = {}
    for item in items:
        key, sep, val = item.partition("=")
        stage, dot, name = key.strip().partition(".")
        if not sep or not dot or not stage or not name:
            raise HarnessUsageError(f"--param: expected STAGE.KEY=VALUE, got {item!r}")
        try:
            value = yaml.safe_load(val)
        except yaml.YAMLError:
            raise HarnessUsageError(f"--param {item!r}: the value is not YAML") from None
        out.setdefault(stage, {})[name] = value
    return out


def run(args: argparse.Namespace) -> int:
    from harness.errors import HarnessUsageError
    from harness.regress import impersonate, load_suite, regress, with_params, worsen

    suite = load_suite(args.suite)
    if args.calibrate is not None:
        return _calibrate(suite, args)
    if (args.swap or args.param) and args.update:
        raise HarnessUsageError("--swap / --param with --update would record a changed suite as the baseline")
    if args.swap:
        suite = impersonate(suite, _pairs(args.swap, "--swap"))
    if args.param:
        suite = with_params(suite, _stage_params(args.param))
    if args.worsen:
        names = comma_list(args.worsen, "--worsen")
        if args.update:
            raise HarnessUsageError("--worsen with --update would record a worsened baseline")
        suite = worsen(suite, names)
    progress = None if args.quiet else (lambda msg: print(f"regress: {msg}", file=sys.stderr, flush=True))
    report, result = regress(suite, args.baseline, update=args.update, tolerance_scale=args.tolerance_scale,
                             progress=progress, workers=args.workers)
    for note in result.notes:
        print(f"note: {note}")
    for where, w in result.warnings.items():
        print(f"warnings in {where}: " + ", ".join(f"{k}={v}" for k, v in w.items()))
    if report is None:
        path = Path(args.baseline) if args.baseline else suite.baseline_path()
        print(f"baseline updated: {path} ({len(result.rows)} rows, {len(result.skipped)} skipped, "
              f"{result.wall_s:.1f} s)")
        return 0
    print(report.table(only_changed=args.changed_only))
    for note in report.notes:
        if note not in result.notes:
            print(f"note: {note}")
    print(f"suite ran in {result.wall_s:.1f} s")
    if report.ok:
        print("regress: OK, no regression")
        return 0
    lines = report.regression_lines()
    print(f"regress: {len(lines)} row(s) regressed:", file=sys.stderr)
    for line in lines:
        print(f"  {line}", file=sys.stderr)
    return 1


def _calibrate(suite, args: argparse.Namespace) -> int:
    from harness.errors import HarnessUsageError
    from harness.regress import load_baseline
    from harness.regress.calibration import calibrate

    if args.update or args.swap or args.param or args.worsen:
        raise HarnessUsageError("--calibrate runs no pipeline: it takes no --update, --swap, --param or --worsen")
    path = Path(args.baseline) if args.baseline else suite.baseline_path()
    cal = calibrate(suite, load_baseline(path), draws=args.calibrate, power_draws=max(1, args.calibrate // 5),
                    baseline_path=str(path))
    print(cal.text())
    return 0
