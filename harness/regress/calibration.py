"""The gate's error rates, estimated from the baseline's own trials: no pipeline runs.

A committed baseline keeps every trial's value of every compared metric, so the instrument's
spread on each row is on file. :func:`false_alarm_rate` replays the gate's rule
(:func:`~harness.regress.compare.compare_row`) on pseudo-checks drawn from those trials, where
nothing changed; :func:`power` does the same with the pseudo-check's ATE multiplied by a factor
on one row at a time.

**How a pseudo-check is drawn: a split without replacement.** Each draw splits a row's ``n``
baseline trials at random into a pseudo-check of the check's trial count ``m`` (7 vo, 5 tio) and a
pseudo-baseline of the other ``n - m``; the gate compares the two. The two halves are disjoint
trials of the same instrument, as a real check and its baseline are (a check runs other seeds), so
the rank test meets exactly its null. A bootstrap (the pseudo-check drawn with replacement from
the same trials the baseline keeps) would understate the false-alarm rate: its values are the
baseline's own, so they lie inside the baseline's spread by construction and tie with it, and a
test of a sample against itself rejects less often than one of two draws. The split's
pseudo-baseline is smaller than the real one (``n - m`` instead of ``n`` trials), so its median,
and with it the margin, is noisier, which errs towards more false alarms and less power. It also
makes the exact test's p values coarser: the smallest one-sided p of ``m`` against ``n - m`` trials
is ``1 / C(n, m)``, and a row where that lies above the level (:func:`unreachable`: the tio rows, 5
against 10, ``1 / 3003``, at the default level) can raise no false alarm and show no power on its
metrics in a split draw although the real gate (5 against 15, ``1 / 15504``) can reject there; those
rows count in the figures only through the share of working trials, and the reports name them.

Rows are drawn independently of each other, as separate runs of the suite would give; rows without
trials (the deterministic depth rows) cannot raise a false alarm and are not drawn.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from harness.errors import HarnessError
from harness.regress.compare import compare_row
from harness.regress.suite import (DEFAULT_LEVEL, DEFAULT_SUCCESS_LEVEL, DEFAULT_SUCCESS_MARGIN, FAIL_KEY, SUCCESS_KEY,
                                   TRIALS_KEY, SuiteConfig, Tolerance)

ATE_KEY = "ate_rmse"


def trial_rows(rows: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """The rows that keep per-trial successes (the ones a pseudo-check can be drawn from)."""
    return {k: r for k, r in rows.items() if isinstance((r.get(TRIALS_KEY) or {}).get(SUCCESS_KEY), list)}


def subset_row(row: dict[str, Any], idx: np.ndarray | list[int], ate_factor: float = 1.0) -> dict[str, Any]:
    """The row as a run of only the trials ``idx`` would have written it: the trials kept, ``failed``
    when more than half of them failed, each metric the median of its working trials (None when
    the row is ``Fail`` or none works); ``ate_factor`` multiplies every working trial's ATE."""
    trials = row[TRIALS_KEY]
    idx = [int(i) for i in idx]
    sub = {m: [v[i] for i in idx] for m, v in trials.items()}
    if ate_factor != 1.0 and ATE_KEY in sub:
        sub[ATE_KEY] = [None if v is None else float(v) * ate_factor for v in sub[ATE_KEY]]
    ok = sub[SUCCESS_KEY]
    failed = (len(ok) - sum(1 for s in ok if s)) * 2 > len(ok)
    out: dict[str, Any] = {FAIL_KEY: failed, TRIALS_KEY: sub}
    if row.get("oracle"):
        out["oracle"] = True
    for m, v in sub.items():
        if m == SUCCESS_KEY:
            continue
        w = [float(x) for x in v if x is not None]
        out[m] = float(statistics.median(w)) if w and not (failed and any(x is None for x in v)) else None
    return out


def _check_trials(key: str, check_trials: dict[str, int]) -> int:
    pipeline = key.split("/", 1)[0]
    if pipeline not in check_trials:
        raise HarnessError(f"no check trial count for pipeline {pipeline!r} (row {key}); have {sorted(check_trials)}")
    return int(check_trials[pipeline])


def split_draw(rows: dict[str, dict[str, Any]], check_trials: dict[str, int], rng: np.random.Generator,
               ate_factor: dict[str, float] | None = None) -> dict[str, tuple[dict[str, Any], dict[str, Any]]]:
    """One draw: per row, ``(pseudo-baseline, pseudo-check)`` from a split without replacement of its
    trials (the module docstring); ``ate_factor`` multiplies the named rows' pseudo-check ATE."""
    out = {}
    for key, row in rows.items():
        n = len(row[TRIALS_KEY][SUCCESS_KEY])
        m = _check_trials(key, check_trials)
        if not 0 < m < n:
            raise HarnessError(f"row {key}: a check of {m} trials cannot be split from {n} baseline trials")
        perm = rng.permutation(n)
        f = (ate_factor or {}).get(key, 1.0)
        out[key] = (subset_row(row, perm[m:]), subset_row(row, perm[:m], ate_factor=f))
    return out


def unreachable(rows: dict[str, dict[str, Any]], check_trials: dict[str, int], level: float) -> list[str]:
    """The rows whose split sizes (``m`` against ``n - m``) cannot reach ``level`` with the exact
    rank test: the smallest one-sided p, ``1 / C(n, m)``, lies above it."""
    out = []
    for key, row in trial_rows(rows).items():
        n, m = len(row[TRIALS_KEY][SUCCESS_KEY]), _check_trials(key, check_trials)
        if 0 < m < n and 1.0 / math.comb(n, m) >= level:
            out.append(key)
    return sorted(out)


@dataclass
class FalseAlarms:
    """:func:`false_alarm_rate`'s outcome."""

    rate: float
    """Share of draws in which at least one row regressed: the false-alarm rate per suite run."""
    draws: int
    rows: int
    per_row: dict[str, float] = field(default_factory=dict)
    """Share of draws in which each row regressed."""
    level: float = DEFAULT_LEVEL
    unreachable: list[str] = field(default_factory=list)
    """Rows whose metrics the split cannot test at ``level`` (:func:`unreachable`)."""

    def upper(self, z: float = 3.0) -> float:
        """An upper bound on the rate, ``z`` binomial standard errors above it (Wilson's)."""
        n, p = self.draws, self.rate
        den = 1 + z * z / n
        return (p + z * z / (2 * n) + z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))) / den


@dataclass
class Power:
    """:func:`power`'s outcome: per row, the share of draws in which the gate flagged that row."""

    factor: float
    draws: int
    per_row: dict[str, float]
    level: float = DEFAULT_LEVEL
    unreachable: list[str] = field(default_factory=list)
    """Rows whose split sizes cannot reach ``level`` (:func:`unreachable`): their power is not
    estimated (0 by construction) and they are left out of :attr:`median` and :attr:`range`."""

    def _measured(self) -> list[float]:
        return [v for k, v in self.per_row.items() if k not in self.unreachable]

    @property
    def median(self) -> float:
        return float(np.median(self._measured()))

    @property
    def range(self) -> tuple[float, float]:
        v = self._measured()
        return float(min(v)), float(max(v))


def false_alarm_rate(rows: dict[str, dict[str, Any]], check_trials: dict[str, int],
                     tolerances: dict[str, Tolerance], draws: int = 500, seed: int = 0,
                     level: float = DEFAULT_LEVEL, success_margin: float = DEFAULT_SUCCESS_MARGIN,
                     success_level: float = DEFAULT_SUCCESS_LEVEL) -> FalseAlarms:
    """The gate's false-alarm rate per suite run on a baseline's ``rows`` (``{key: row}``, as in the
    baseline file; rows without trials are left out): ``draws`` split draws of every row, each judged
    by :func:`~harness.regress.compare.compare_row`; a draw is a false alarm when any row regressed.
    ``check_trials``: the check's trial count per pipeline (``{"vo": 7, "tio": 5}``)."""
    rows = trial_rows(rows)
    rng = np.random.default_rng(seed)
    hits = {k: 0 for k in rows}
    any_hit = 0
    for _ in range(draws):
        bad = False
        for key, (old, new) in split_draw(rows, check_trials, rng).items():
            if compare_row(key, old, new, tolerances, 1.0, level, success_margin, success_level).status == "regressed":
                hits[key] += 1
                bad = True
        any_hit += bad
    return FalseAlarms(any_hit / draws, draws, len(rows), {k: v / draws for k, v in hits.items()}, level,
                       unreachable(rows, check_trials, level))


def power(rows: dict[str, dict[str, Any]], check_trials: dict[str, int], tolerances: dict[str, Tolerance],
          factor: float = 1.5, draws: int = 200, seed: int = 1, level: float = DEFAULT_LEVEL,
          success_margin: float = DEFAULT_SUCCESS_MARGIN, success_level: float = DEFAULT_SUCCESS_LEVEL) -> Power:
    """The gate's power for an ATE ``factor`` times worse, one row at a time: per row with ATE trials,
    the share of ``draws`` split draws in which the gate flags that row when its pseudo-check's
    working trials have their ATE multiplied by ``factor`` (the other rows are not judged)."""
    rows = {k: r for k, r in trial_rows(rows).items() if ATE_KEY in r[TRIALS_KEY]
            and any(v is not None for v in r[TRIALS_KEY][ATE_KEY])}
    rng = np.random.default_rng(seed)
    per = {}
    for key, row in rows.items():
        one = {key: row}
        hit = 0
        for _ in range(draws):
            old, new = split_draw(one, check_trials, rng, {key: factor})[key]
            hit += compare_row(key, old, new, tolerances, 1.0, level, success_margin,
                               success_level).status == "regressed"
        per[key] = hit / draws
    return Power(factor, draws, per, level, unreachable(rows, check_trials, level))


def check_trials_of(suite: SuiteConfig) -> dict[str, int]:
    """The check's trial count per pipeline of ``suite`` (a run without ``trials`` counts its
    pipeline's default)."""
    from harness.pipeline import load_pipeline
    from harness.regress.suite import _pipeline_label

    out: dict[str, int] = {}
    for r in suite.runs:
        label = _pipeline_label(r.pipeline)
        if r.trials is not None:
            out[label] = int(r.trials)
        else:
            try:
                out[label] = int(load_pipeline(r.pipeline).trials)
            except HarnessError:
                continue
    return out


@dataclass
class Calibration:
    """:func:`calibrate`'s outcome: the false-alarm rate per suite run and the power for an ATE
    ``factor`` times worse, on one baseline."""

    false_alarms: FalseAlarms
    power: Power
    baseline: str = ""

    def text(self) -> str:
        fa, pw = self.false_alarms, self.power
        lo, hi = pw.range
        worst = sorted(pw.per_row.items(), key=lambda kv: kv[1])
        n_pw = len(pw.per_row) - len(pw.unreachable)
        lines = [f"calibration of {self.baseline or 'the baseline'} (split draws, module harness.regress.calibration):",
                 f"  false alarms per suite run: {fa.rate:.4f} over {fa.draws} draws of {fa.rows} rows "
                 f"(3-sigma upper bound {fa.upper():.4f}; per-metric level {fa.level:g})",
                 f"  power for a {pw.factor:g}x ATE on one row: median {pw.median:.2f} over {n_pw} rows, "
                 f"range {lo:.2f}-{hi:.2f} ({pw.draws} draws a row)"]
        if fa.unreachable:
            lines.append(f"  {len(fa.unreachable)} rows whose split cannot reach the level (their metrics count in "
                         "neither figure, their share of working trials does): " + ", ".join(fa.unreachable))
        lines += [f"    {v:.2f}  {k}" for k, v in worst if k not in pw.unreachable]
        return "\n".join(lines)


def calibrate(suite: SuiteConfig, baseline: dict[str, Any], draws: int = 1000, power_draws: int = 200,
              factor: float = 1.5, seed: int = 0, baseline_path: str = "") -> Calibration:
    """:func:`false_alarm_rate` and :func:`power` of ``suite``'s gate (its tolerances, levels and
    check trial counts) on ``baseline`` (a loaded baseline document)."""
    if draws < 1 or power_draws < 1:
        raise HarnessError(f"calibration needs at least one draw, got {draws} and {power_draws}")
    rows, ct, tol = baseline.get("rows", {}), check_trials_of(suite), suite.all_tolerances()
    kw = dict(level=suite.level, success_margin=suite.success_margin, success_level=suite.success_level)
    fa = false_alarm_rate(rows, ct, tol, draws=draws, seed=seed, **kw)
    pw = power(rows, ct, tol, factor=factor, draws=power_draws, seed=seed + 1, **kw)
    return Calibration(fa, pw, baseline_path)
