"""Regression of downstream metrics against a committed baseline (``harness regress``).

A **suite** (YAML, loaded into :class:`SuiteConfig`) lists runs: a pipeline, the sequences it runs
on (a registry name such as ``synthetic/corridor_circle``, or a ``synthetic:`` spec that builds a
:class:`~harness.datasets.synthetic.SyntheticSequence` directly, so CI can use small frames), the
variants to compare, the trials, and optional stage-parameter overrides (smaller images want
smaller pixel thresholds). Every (pipeline, sequence, variant) is one **row**, keyed
``"<pipeline>/<sequence label>/<variant>"``.

:func:`run_suite` runs it (each pipeline x sequence once, all its variants in one pass of the
reader, see :func:`harness.runner.run`); :func:`compare` checks every metric of every row against
the **baseline** (``<suite>.json`` beside the suite file: ``harness/suites/default.json`` for the
default suite), written by :func:`write_baseline` / ``--update`` with each run's
``baseline_trials``, every trial's value of every metric kept:

* a metric measured in several trials on both sides (the tio rows) is judged by the **band rule**
  (:func:`~harness.regress.compare.band_verdict`): it regresses when the new trials' median lies
  beyond the baseline trials' min-max band, widened on each side by ``band_widen`` (the suite's,
  0.25) times its width plus ``max(abs, rel * |baseline median|) * tolerance_scale``, on its worse
  side (``better: lower`` for errors such as ATE, ``higher`` for features per frame or delta < 1.25,
  ``both`` either way); beyond the better side it is an improvement, not a failure;
* a metric without trials (the deterministic depth rows, or a v1 baseline) keeps the tolerance
  rule: a move beyond ``max(abs, rel * |baseline|) * tolerance_scale`` in its worse direction;
* ``failed`` (the odometry's ``Fail``, most trials failed): with per-trial successes the band rule
  judges the share of working trials, so a row that worked in every baseline trial must work in
  most trials now, and one that failed in some baseline trials may fail now; a row that was Fail
  and now works is an improvement; Fail == Fail compares nothing else (its numbers are NaN); the
  noise-free oracle must never fail;
* a baseline row that the run did not produce is a regression (``missing``), unless the suite
  skipped it on purpose (e.g. the ``tidy`` variant without shipped weights: ``skipped`` with the
  reason); a row without a baseline is ``new`` (run ``--update`` to record it).

Determinism and other machines: every trial is seeded by the suite, so the same suite on the same
machine gives the same numbers (a test runs a suite twice). Another CPU runs other SIMD code in
OpenCV, which the odometry amplifies into another trajectory; the trials perturb the front-end as
much (their own seeds and input dither), so another machine's run is one more draw of the baseline's
distribution, and ``make test`` checks that with ``OPENCV_CPU_DISABLE=AVX2,FMA3``.

The package is a one-way chain: :mod:`~harness.regress.suite` (the suite model, loading),
:mod:`~harness.regress.execute` (running it), :mod:`~harness.regress.baseline` (baseline files)
and :mod:`~harness.regress.compare` (the verdict and its table); this module ties them together
in :func:`regress` and re-exports their names.

Example:
    >>> suite = load_suite("default")            # doctest: +SKIP
    >>> report = regress(suite)                  # doctest: +SKIP
    >>> print(report.table()); report.ok         # doctest: +SKIP
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable

from harness.errors import HarnessError

# The private names are re-exported too: tests and code from before the split import them from here.
from harness.regress.suite import (
    BETTER,
    DEFAULT_TOLERANCES,
    FAIL_KEY,
    SUITE_DIR,
    RunSpec,
    SequenceSpec,
    SuiteConfig,
    Tolerance,
    VariantOverride,
    _check_synthetic_keys,
    _parse_suite,
    _pipeline_label,
    available_suites,
    impersonate,
    load_suite,
    parse_suite,
    with_params,
    worsen,
)
from harness.regress.execute import SuiteResult, _clean_number, _resolve_pipeline, _row_metrics, _skip_reason, run_suite
from harness.regress.baseline import BASELINE_FORMAT, load_baseline, write_baseline
from harness.regress.compare import (MetricDiff, RegressReport, RowReport, _fmt, _num, band_verdict, compare,
                                     compare_row)

__all__ = [
    "BASELINE_FORMAT", "BETTER", "DEFAULT_TOLERANCES", "FAIL_KEY", "SUITE_DIR",
    "MetricDiff", "RegressReport", "RowReport", "RunSpec", "SequenceSpec", "SuiteConfig", "SuiteResult",
    "Tolerance", "VariantOverride",
    "available_suites", "band_verdict", "compare", "compare_row", "load_baseline", "load_suite", "parse_suite", "regress",
    "run_suite", "worsen", "impersonate", "with_params", "write_baseline",
]


def regress(suite: SuiteConfig | str | Path = "default", baseline: str | Path | None = None, *,
            update: bool = False, tolerance_scale: float = 1.0,
            progress: Callable[[str], None] | None = None, workers: int | None = 1) -> tuple[RegressReport | None, SuiteResult]:
    """Run ``suite`` and compare with (or, ``update=True``, rewrite) its baseline.

    Returns ``(report, result)``; ``report`` is None after an update.
    """
    cfg = suite if isinstance(suite, SuiteConfig) else load_suite(suite)
    path = Path(baseline) if baseline is not None else cfg.baseline_path()
    if tolerance_scale <= 0 or not math.isfinite(tolerance_scale):
        raise HarnessError(f"--tolerance-scale must be a positive number, got {tolerance_scale}")
    old = None
    if not update:
        old = load_baseline(path)  # fail before minutes of running when it is missing
    elif path.is_file():
        try:
            old = load_baseline(path)
        except HarnessError:
            old = None
    result = run_suite(cfg, progress=progress, workers=workers, update=update)
    if update:
        write_baseline(result, path, keep=old)
        return None, result
    return compare(result, old, cfg.all_tolerances(), tolerance_scale, path, widen=cfg.band_widen), result
