"""Regression of downstream metrics against a committed baseline (``harness regress``).

A **suite** (YAML, loaded into :class:`SuiteConfig`) lists runs: a pipeline, the sequences it runs
on (a registry name such as ``synthetic/corridor_circle``, or a ``synthetic:`` spec that builds a
:class:`~harness.datasets.synthetic.sequence.SyntheticSequence` directly, so CI can use small frames), the
variants to compare, the trials, and optional stage-parameter overrides (smaller images want
smaller pixel thresholds). Every (pipeline, sequence, variant) is one **row**, keyed
``"<pipeline>/<sequence label>/<variant>"``.

:func:`run_suite` runs it (each pipeline x sequence once, all its variants in one pass of the
reader, see :func:`harness.runner.run`); :func:`compare` checks every metric of every row against
the **baseline** (``<suite>.json`` beside the suite file: ``harness/suites/default.json`` for the
default suite), written by :func:`write_baseline` / ``--update`` with each run's
``baseline_trials``, every trial's value of every metric kept:

* a metric with several trials on both sides (every vo and tio row) is judged by a
  **one-sided rank test with a practical margin** (:func:`~harness.regress.compare.trial_verdict`):
  it regresses only when the Hodges-Lehmann effect of the new trials against the baseline's (the
  ratio new / baseline for ATE and RPE, a shift for the rest) lies beyond the metric's
  :class:`~harness.regress.suite.Tolerance` ``max(abs, rel * |baseline median|) * tolerance_scale``
  on its worse side (``better: lower`` for errors such as ATE, ``higher`` for features per frame or
  delta < 1.25, ``both`` either way) **and** Mann-Whitney's exact test of the new trials against the
  baseline's, worse side only, is significant at the suite's ``level`` (a failed trial ranks
  worst); the same on the better side is reported as an improvement and never fails. A tiny but
  significant shift passes, so does a large one the trials cannot tell from chance;
* the **share of working trials** is judged in every row, failures in the baseline or not
  (:func:`~harness.regress.compare.share_verdict`): a drop by more than ``success_margin`` that
  Fisher's exact test, one-sided, finds significant at ``success_level`` is a regression; the noise-free
  oracle must never be ``Fail``;
* a metric without trials (the deterministic depth rows, or a v1 baseline) keeps the tolerance
  rule: a move beyond ``max(abs, rel * |baseline|) * tolerance_scale`` in its worse direction, and
  without per-trial successes a row that was not ``Fail`` must stay so;
* the level is chosen so that a whole default-suite run raises a false alarm in at most about 1 %
  of runs, a rate estimated (not assumed) by resampling the baseline's own trials
  (:mod:`harness.regress.calibration`, which also estimates the power for a 1.5x ATE regression);
* a baseline row that the run did not produce is a regression (``missing``), unless the suite
  skipped it on purpose (e.g. the ``tidy`` variant without shipped weights: ``skipped`` with the
  reason); a row without a baseline is ``new`` (run ``--update`` to record it).

Determinism and other machines: every trial is seeded by the suite, so the same suite on the same
machine gives the same numbers (a test runs a suite twice); a check's trials run at other seeds
than the baseline's (:data:`~harness.regress.suite.CHECK_SEED_OFFSET` added), so a check is a fresh
draw, never a replay of the baseline's first trials. Another CPU runs other SIMD code in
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

# The private names are re-exported too: tests import them from this package.
from harness.regress.suite import (
    BETTER,
    CHECK_SEED_OFFSET,
    DEFAULT_LEVEL,
    DEFAULT_SUCCESS_LEVEL,
    DEFAULT_SUCCESS_MARGIN,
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
from harness.regress.execute import (SuiteResult, _clean_number, _resolve_pipeline, _row_metrics, _skip_reason, run_suite,
                                     trial_seeds)
from harness.regress.baseline import BASELINE_FORMAT, load_baseline, write_baseline
from harness.regress.compare import (MetricDiff, RegressReport, RowReport, ShareVerdict, TrialVerdict, _fmt, _num,
                                     compare, compare_row, share_verdict, trial_verdict)

__all__ = [
    "BASELINE_FORMAT", "BETTER", "CHECK_SEED_OFFSET", "DEFAULT_LEVEL", "DEFAULT_SUCCESS_LEVEL", "DEFAULT_SUCCESS_MARGIN", "DEFAULT_TOLERANCES",
    "FAIL_KEY", "SUITE_DIR",
    "MetricDiff", "RegressReport", "RowReport", "RunSpec", "SequenceSpec", "ShareVerdict", "SuiteConfig", "SuiteResult",
    "Tolerance", "TrialVerdict", "VariantOverride",
    "available_suites", "compare", "compare_row", "load_baseline", "load_suite", "parse_suite", "regress",
    "run_suite", "share_verdict", "trial_seeds", "trial_verdict", "worsen", "impersonate", "with_params",
    "write_baseline",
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
    return compare(result, old, cfg.all_tolerances(), tolerance_scale, path, level=cfg.level,
                   success_margin=cfg.success_margin, success_level=cfg.success_level), result
