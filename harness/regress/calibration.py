"""The gate's error rates, measured on the baseline's own trials: no pipeline runs.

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
and with it the margin, is noisier, which errs towards more false alarms and less power: the
figures bound the real gate's false-alarm rate from above and its power from below.

Rows are drawn independently of each other, as separate runs of the suite would give; rows without
trials (the deterministic depth rows) cannot raise a false alarm and are not drawn.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from harness.regress.compare import compare_row
from harness.regress.suite import (DEFAULT_LEVEL, DEFAULT_SUCCESS_LEVEL, DEFAULT_SUCCESS_MARGIN, FAIL_KEY, SUCCESS_KEY, TRIALS_KEY,
                                   Tolerance)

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
        raise ValueError(f"no check trial count for pipeline {pipeline!r} (row {key}); have {sorted(check_trials)}")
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
            raise ValueError(f"row {key}: a check of {m} trials cannot be split from {n} baseline trials")
        perm = rng.permutation(n)
        f = (ate_factor or {}).get(key, 1.0)
        out[key] = (subset_row(row, perm[m:]), subset_row(row, perm[:m], ate_factor=f))
    return out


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

    @property
    def median(self) -> float:
        return float(np.median(list(self.per_row.values())))

    @property
    def range(self) -> tuple[float, float]:
        v = list(self.per_row.values())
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
    return FalseAlarms(any_hit / draws, draws, len(rows), {k: v / draws for k, v in hits.items()}, level)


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
    return Power(factor, draws, per, level)
