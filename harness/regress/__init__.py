"""Regression of downstream metrics against a committed baseline (``harness regress``).

A **suite** (YAML, loaded into :class:`SuiteConfig`) lists runs: a pipeline, the sequences it runs
on (a registry name such as ``synthetic/corridor_circle``, or a ``synthetic:`` spec that builds a
:class:`~harness.datasets.synthetic.SyntheticSequence` directly, so CI can use small frames), the
variants to compare, the trials, and optional stage-parameter overrides (smaller images want
smaller pixel thresholds). Every (pipeline, sequence, variant) is one **row**, keyed
``"<pipeline>/<sequence label>/<variant>"``.

:func:`run_suite` runs it (each pipeline x sequence once, all its variants in one pass of the
reader, see :func:`harness.runner.run`); :func:`compare` checks every metric of every row against
the **baseline** (``tests/baselines/<suite>.json``, written by :func:`write_baseline` /
``--update``) under per-metric :class:`Tolerance` s:

* a metric regresses when it moved in its worse direction by more than
  ``max(abs, rel * |baseline|) * tolerance_scale`` (``better: lower`` for errors such as ATE,
  ``higher`` for features per frame or delta < 1.25; ``both`` flags either direction);
  a move beyond the tolerance in the good direction is reported as an improvement, not a failure;
* ``failed`` (the odometry's ``Fail``): a row that was not Fail must stay Fail-free; a row that was
  Fail and now works is an improvement; Fail == Fail compares nothing else (its numbers are NaN);
* a baseline row that the run did not produce is a regression (``missing``), unless the suite
  skipped it on purpose (e.g. the ``tidy`` variant without shipped weights: ``skipped`` with the
  reason); a row without a baseline is ``new`` (run ``--update`` to record it).

Determinism: the runner seeds every RANSAC and the synthetic world is a function of its seed, so
the same suite on the same machine gives the same numbers (a test runs a suite twice). Other
machines (other OpenCV builds, SIMD paths) may differ slightly; the tolerances absorb that.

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
    BASELINE_DIR,
    BETTER,
    DEFAULT_TOLERANCES,
    FAIL_KEY,
    REPO_ROOT,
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
from harness.regress.baseline import BASELINE_FORMAT, _git_revision, load_baseline, write_baseline
from harness.regress.compare import (MetricDiff, RegressReport, RowReport, _fmt, _num, band_verdict, compare,
                                     compare_row)

__all__ = [
    "BASELINE_DIR", "BASELINE_FORMAT", "BETTER", "DEFAULT_TOLERANCES", "FAIL_KEY", "REPO_ROOT", "SUITE_DIR",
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
