"""Comparing a suite run with its baseline, and formatting the verdict.

:func:`compare_row` judges one row metric by metric (the rules are in the :mod:`harness.regress`
docstring): a metric that both sides recorded in several trials by a one-sided rank test with the
metric's :class:`~harness.regress.suite.Tolerance` as the practical margin (:func:`trial_verdict`),
the share of working trials by Fisher's one-sided test with a margin (:func:`share_verdict`), a
metric without trials by its tolerance alone; :func:`compare` does every row of a run and returns a
:class:`RegressReport`, whose :meth:`~RegressReport.table` prints baseline, now, effect, margin and p
per metric.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harness.errors import HarnessError
from harness.regress.execute import SuiteResult
from harness.regress.suite import (DEFAULT_LEVEL, DEFAULT_SUCCESS_LEVEL, DEFAULT_SUCCESS_MARGIN, FAIL_KEY, SUCCESS_KEY, TRIALS_KEY,
                                   Tolerance)


@dataclass
class MetricDiff:
    """One metric of one row: baseline, now, and the verdict."""

    row: str
    metric: str
    old: Any
    new: Any
    allowed: float | None = None
    status: str = "ok"  # ok | regressed | improved | new | missing
    note: str = ""
    p: float | None = None
    """The one-sided test's p when the trials were tested (the effect beyond the margin)."""
    effect: float | None = None
    """With trials: the Hodges-Lehmann effect, a ratio new / baseline (``ratio``) or a shift; for
    ``failed``, the change in the share of working trials."""
    ratio: bool = False

    @property
    def delta(self) -> float | None:
        if isinstance(self.old, bool) or isinstance(self.new, bool):
            return None
        if isinstance(self.old, (int, float)) and isinstance(self.new, (int, float)):
            return float(self.new) - float(self.old)
        return None


@dataclass
class RowReport:
    key: str
    status: str  # ok | regressed | improved | new | missing | skipped
    diffs: list[MetricDiff] = field(default_factory=list)
    note: str = ""


# The metric..p columns of a table line that has no metric to show.
_BLANK = f"{'-':<19} {'':>10} {'':>10} {'':>10} {'':>9} {'':>9} {'':>8}"


@dataclass
class RegressReport:
    """The verdict of :func:`compare`; ``ok`` is False when any row regressed."""

    suite: str
    rows: list[RowReport]
    baseline_path: str = ""
    tolerance_scale: float = 1.0
    notes: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    level: float = DEFAULT_LEVEL
    success_margin: float = DEFAULT_SUCCESS_MARGIN
    success_level: float = DEFAULT_SUCCESS_LEVEL

    @property
    def regressions(self) -> list[RowReport]:
        return [r for r in self.rows if r.status in ("regressed", "missing")]

    @property
    def ok(self) -> bool:
        return not self.regressions

    def counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for r in self.rows:
            out[r.status] = out.get(r.status, 0) + 1
        return out

    def table(self, only_changed: bool = False) -> str:
        """Old, new and delta of every compared metric, one line each; rows marked by verdict."""
        kw = max([len("row")] + [len(r.key) for r in self.rows])
        lines = _table_header(kw)
        for r in self.rows:
            lines.extend(_row_lines(r, kw, only_changed))
        lines.append("")
        lines.append(self._summary_line())
        return "\n".join(lines)

    def _summary_line(self) -> str:
        c = self.counts()
        return (f"suite {self.suite}: {len(self.rows)} rows: " + ", ".join(f"{v} {k}" for k, v in sorted(c.items()))
                + f" (one-sided rank test at {self.level:g} per metric, the tolerance as margin; share of "
                  f"working trials: Fisher at {self.success_level:g}, margin {self.success_margin:g}; tolerance scale "
                  f"{self.tolerance_scale:g}; baseline {self.baseline_path})")

    def regression_lines(self) -> list[str]:
        """One line per offending row: what moved, from what to what."""
        out = []
        for r in self.regressions:
            bad = [d for d in r.diffs if d.status in ("regressed", "missing")]
            what = "; ".join(f"share of working trials: {d.note}" if d.metric == FAIL_KEY and d.note.startswith("works")
                             else f"{d.metric} {_fmt(d.old)} -> {_fmt(d.new)}" + _why(d) for d in bad) or r.note
            out.append(f"{r.key}: {what}")
        return out


def _why(d: MetricDiff) -> str:
    """The effect, the test's p and the note of a regressed metric, in brackets (or nothing)."""
    parts = []
    if d.effect is not None and d.metric != FAIL_KEY:
        parts.append(f"x{d.effect:.3g}" if d.ratio else f"shift {_fmt(d.effect, True)}")
    if d.p is not None and d.metric != FAIL_KEY:
        parts.append(f"p {d.p:.2g}")
    if d.note:
        parts.append(d.note)
    return f" ({', '.join(parts)})" if parts else ""


def _table_header(kw: int) -> list[str]:
    """The column titles and a rule under them; ``kw`` is the width of the row column."""
    head = (f"{'row':<{kw}} {'metric':<19} {'baseline':>10} {'now':>10} {'delta':>10} {'effect':>9} "
            f"{'margin':>9} {'p':>8}  verdict")
    return [head, "-" * len(head)]


def _row_lines(r: RowReport, kw: int, only_changed: bool) -> list[str]:
    """The table lines of one row: one per shown metric, or one line saying why none is shown."""
    if r.status == "skipped":
        return [f"{r.key:<{kw}} {_BLANK}  skipped: {r.note}"]
    if r.status in ("new", "missing") and not r.diffs:
        return [f"{r.key:<{kw}} {_BLANK}  {r.status}: {r.note}"]
    lines = [_diff_line(r.key, d, kw) for d in r.diffs if not (only_changed and d.status == "ok")]
    if not lines:
        lines.append(f"{r.key:<{kw}} {_BLANK}  {r.status}: {r.note or f'{len(r.diffs)} metrics within tolerance'}")
    return lines


def _diff_line(key: str, d: MetricDiff, kw: int) -> str:
    """One metric's table line; a regression's verdict is upper-case so it stands out."""
    verdict = d.status.upper() if d.status == "regressed" else d.status
    if d.note:
        verdict += f" ({d.note})"
    if d.effect is None:
        effect = "-"
    elif d.ratio:
        effect = f"x{d.effect:.3g}"
    else:
        effect = _fmt(d.effect, True)
    p = "-" if d.p is None else f"{d.p:.2g}"
    return (f"{key:<{kw}} {d.metric:<19} {_fmt(d.old):>10} {_fmt(d.new):>10} {_fmt(d.delta, True):>10} "
            f"{effect:>9} {_fmt(d.allowed):>9} {p:>8}  {verdict}")


def _fmt(x: Any, signed: bool = False) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "Fail" if x else "ok"
    if isinstance(x, (int, float)):
        x = float(x)
        if not math.isfinite(x):
            return "nan"
        a = abs(x)
        s = f"{x:+.4g}" if signed else f"{x:.4g}"
        return s if a >= 1e-4 or a == 0 else (f"{x:+.2e}" if signed else f"{x:.2e}")
    return str(x)


def _num(x: Any) -> float | None:
    if x is None or isinstance(x, bool):
        return None
    try:
        f = float(x)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def _trial_values(row: dict[str, Any], metric: str) -> list[float]:
    """The finite per-trial values of ``metric`` in a row (``[]`` when it has none)."""
    return [v for v in _trial_list(row, metric) if v is not None]


def _trial_list(row: dict[str, Any], metric: str) -> list[float | None] | None:
    """Every trial's value of ``metric`` in a row, ``None`` where a trial has none (a failed trial's
    ATE); None when the row keeps no trials of it."""
    vals = (row.get(TRIALS_KEY) or {}).get(metric)
    if not isinstance(vals, list):
        return None
    return [_num(v) for v in vals]


@dataclass(frozen=True)
class TrialVerdict:
    """:func:`trial_verdict`'s outcome for one metric of one row."""

    status: str
    """``regressed``, ``improved`` or ``ok``."""
    p: float | None
    """The one-sided rank test's p on the side the effect lies (None when the effect is inside the
    margin, so no test was needed)."""
    effect: float | None
    """Hodges-Lehmann effect of the new trials against the baseline's over the working trials: the
    ratio new / baseline (``ratio``) or the shift new - baseline; None when one side has none."""
    ratio: bool
    worse_by: float
    """The effect as a move towards the worse side, in the metric's units (``inf``: every new trial
    failed where the baseline's worked; negative: towards the better side)."""
    allowed: float
    """The practical margin, ``max(abs, rel * |baseline median|) * scale``."""


def _signed(vals: list[float | None], better: str) -> list[float | None]:
    """Values as lower-is-better for the rank test (a higher-is-better metric negated; ``None``, a
    failed trial, stays the worst)."""
    return [None if v is None else (-v if better == "higher" else v) for v in vals]


def trial_verdict(old: list[float | None], new: list[float | None], tol: Tolerance, scale: float = 1.0,
                  level: float = DEFAULT_LEVEL) -> TrialVerdict:
    """The rule for a metric with trials on both sides (``None`` = a failed trial, ranked worst).

    The effect is the Hodges-Lehmann estimate over the working trials (:func:`harness.eval.compare.
    hodges_lehmann`: a ratio for a ``ratio`` tolerance with positive values, else a shift), read as a
    move towards the metric's worse side. The metric **regresses** when that move exceeds the margin
    ``tol.allowed(baseline median, scale)`` **and** the one-sided rank test of the new trials against
    the baseline's (:func:`harness.eval.compare.rank_test`, worse side only; ``better: both``:
    two-sided) is significant at ``level``. The same on the better side is ``improved``, never a
    failure. A significant but small shift, or a large but insignificant one, is ``ok``.
    """
    from harness.eval.compare import hodges_lehmann, rank_test

    ow = [v for v in old if v is not None]
    nw = [v for v in new if v is not None]
    med = float(statistics.median(ow)) if ow else 0.0
    allowed = tol.allowed(med, scale)
    effect, use_ratio = None, False
    if ow and nw:
        use_ratio = bool(tol.ratio and min(ow) > 0 and min(nw) > 0)
        effect = hodges_lehmann(nw, ow, log=use_ratio).estimate
        shift = (effect - 1.0) * abs(med) if use_ratio else effect
        worse_by = -shift if tol.better == "higher" else abs(shift) if tol.better == "both" else shift
    elif ow:  # every new trial failed
        worse_by = math.inf
    elif nw:  # every baseline trial failed, some new ones work
        worse_by = -math.inf if tol.better != "both" else math.inf
    else:
        return TrialVerdict("ok", None, None, False, 0.0, allowed)
    eps = 1e-12 * max(1.0, abs(med))
    a, b = _signed(new, tol.better), _signed(old, tol.better)
    if worse_by > allowed + eps:
        p = rank_test(a, b, "two-sided" if tol.better == "both" else "greater").p
        return TrialVerdict("regressed" if p < level else "ok", p, effect, use_ratio, worse_by, allowed)
    if tol.better != "both" and -worse_by > allowed + eps:
        p = rank_test(a, b, "less").p
        return TrialVerdict("improved" if p < level else "ok", p, effect, use_ratio, worse_by, allowed)
    return TrialVerdict("ok", None, effect, use_ratio, worse_by, allowed)


@dataclass(frozen=True)
class ShareVerdict:
    """:func:`share_verdict`'s outcome: the share of working trials, baseline against now."""

    status: str
    p: float | None
    """Fisher's exact one-sided p on the side the share moved (None inside the margin)."""
    ok_old: int
    n_old: int
    ok_new: int
    n_new: int

    @property
    def drop(self) -> float:
        return self.ok_old / self.n_old - self.ok_new / self.n_new

    def text(self) -> str:
        p = "" if self.p is None else f", Fisher p {self.p:.2g}"
        return f"works {self.ok_new}/{self.n_new} now, {self.ok_old}/{self.n_old} in the baseline{p}"


def share_verdict(old: list[float | None], new: list[float | None], margin: float = DEFAULT_SUCCESS_MARGIN,
                  level: float = DEFAULT_SUCCESS_LEVEL) -> ShareVerdict:
    """The rule for the share of working trials (per-trial successes, 1/0), in every row.

    **Regressed** when the share dropped by more than ``margin`` and Fisher's exact test, one-sided
    (the new trials work less often), is significant at ``level``; the same the other way is
    ``improved``. So 7 of 7 working dropping to 4 of 7 against 21 of 21 is judged like any other
    drop, and a row whose baseline failed in some trials may still regress.
    """
    from scipy.stats import fisher_exact

    o = [v for v in old if v is not None]
    n = [v for v in new if v is not None]
    ko, kn = sum(v >= 0.5 for v in o), sum(v >= 0.5 for v in n)
    if not o or not n:
        return ShareVerdict("ok", None, ko, len(o), kn, len(n))
    drop = ko / len(o) - kn / len(n)
    table = [[kn, len(n) - kn], [ko, len(o) - ko]]
    if drop > margin + 1e-12:
        p = float(fisher_exact(table, alternative="less").pvalue)
        return ShareVerdict("regressed" if p < level else "ok", p, ko, len(o), kn, len(n))
    if -drop > margin + 1e-12:
        p = float(fisher_exact(table, alternative="greater").pvalue)
        return ShareVerdict("improved" if p < level else "ok", p, ko, len(o), kn, len(n))
    return ShareVerdict("ok", None, ko, len(o), kn, len(n))


def compare_row(key: str, old: dict[str, Any], new: dict[str, Any], tolerances: dict[str, Tolerance],
                scale: float = 1.0, level: float = DEFAULT_LEVEL, success_margin: float = DEFAULT_SUCCESS_MARGIN,
                success_level: float = DEFAULT_SUCCESS_LEVEL) -> RowReport:
    """Verdict for one row (see the :mod:`harness.regress` docstring for the rules)."""
    old_fail = bool(old.get(FAIL_KEY, False))
    if new.get("oracle") and new.get(FAIL_KEY):
        # The noise-free frames are the front-end's upper bound: a Fail there is a bug of the
        # front-end or the renderer, never a baseline to keep (not even Fail -> Fail).
        return RowReport(key, "regressed", [MetricDiff(key, FAIL_KEY, old_fail, True, status="regressed",
                                                       note="the noise-free oracle failed")])
    old_s, new_s = _trial_list(old, SUCCESS_KEY), _trial_list(new, SUCCESS_KEY)
    with_trials = bool(old_s) and bool(new_s)
    diffs: list[MetricDiff] = []
    if with_trials:
        sv = share_verdict(old_s, new_s, success_margin, success_level)
        diffs.append(MetricDiff(key, FAIL_KEY, old_fail, bool(new.get(FAIL_KEY, False)), allowed=success_margin,
                                status=sv.status, note=sv.text(), p=sv.p,
                                effect=sv.ok_new / sv.n_new - sv.ok_old / sv.n_old if sv.n_old and sv.n_new else None))
    else:
        fail = _fail_diff(key, old, new)
        if fail is not None:
            diffs.append(fail)
            if fail.status == "regressed":
                return RowReport(key, "regressed", diffs)
            if fail.new:  # Fail now and in the baseline: a Fail's numbers are NaN
                return RowReport(key, "ok", diffs, note=fail.note or "Fail in both")
    for metric, tol in tolerances.items():
        d = _metric_diff(key, metric, tol, old, new, old_fail, scale, level)
        if d is not None:
            diffs.append(d)
    statuses = {d.status for d in diffs}
    row_status = "regressed" if "regressed" in statuses else "improved" if "improved" in statuses else "ok"
    return RowReport(key, row_status, diffs)


def _fail_diff(key: str, old: dict[str, Any], new: dict[str, Any]) -> MetricDiff | None:
    """The ``failed`` verdict of a row without per-trial successes (a v1 baseline), or None when
    neither side records it: a row that was not Fail must stay Fail-free."""
    if FAIL_KEY not in old and FAIL_KEY not in new:
        return None
    old_fail, new_fail = bool(old.get(FAIL_KEY, False)), bool(new.get(FAIL_KEY, False))
    if old_fail and not new_fail:
        return MetricDiff(key, FAIL_KEY, True, False, status="improved", note="was Fail, now works")
    if not new_fail:
        return MetricDiff(key, FAIL_KEY, old_fail, new_fail, status="ok")
    if old_fail:
        return MetricDiff(key, FAIL_KEY, True, True, status="ok", note="Fail in both")
    return MetricDiff(key, FAIL_KEY, False, True, status="regressed", note=f"now Fail: {new.get('reason', '')}".strip())


def _metric_diff(key: str, metric: str, tol: Tolerance, old: dict[str, Any], new: dict[str, Any],
                 old_fail: bool, scale: float, level: float = DEFAULT_LEVEL) -> MetricDiff | None:
    """The verdict on one metric of a row, or None when neither side has it: the rank test with the
    tolerance as margin (:func:`trial_verdict`) when the baseline keeps two or more trials of it and
    the run some, else the tolerance rule on the two values."""
    if metric not in old and metric not in new:
        return None
    o, n = _num(old.get(metric)), _num(new.get(metric))
    if metric not in old:
        return MetricDiff(key, metric, None, n, status="new")
    old_t, new_t = _trial_list(old, metric), _trial_list(new, metric)
    if old_t is not None and new_t and len(old_t) >= 2 and metric in new:
        v = trial_verdict(old_t, new_t, tol, scale, level)
        return MetricDiff(key, metric, o, n, allowed=v.allowed, status=v.status, p=v.p, effect=v.effect,
                          ratio=v.ratio, note="every trial failed now" if v.worse_by == math.inf and
                          v.status == "regressed" else "")
    if o is None and n is None:
        return MetricDiff(key, metric, None, None, status="ok")
    if o is None:
        status = "improved" if old_fail else "new"
        return MetricDiff(key, metric, None, n, status=status, note="no baseline value")
    if n is None:
        return MetricDiff(key, metric, o, None, status="regressed", note="no value now")
    allowed = tol.allowed(o, scale)
    return MetricDiff(key, metric, o, n, allowed=allowed, status=_moved(o, n, allowed, tol.better))


def _moved(o: float, n: float, allowed: float, better: str) -> str:
    """``regressed``, ``improved`` or ``ok``: did ``o -> n`` move beyond ``allowed``, and which way."""
    d = n - o
    worse = d if better == "lower" else -d if better == "higher" else abs(d)
    gain = -d if better == "lower" else d if better == "higher" else 0.0
    # A hair of float slack, so a value exactly at the limit is not a regression.
    eps = 1e-12 * max(1.0, abs(o))
    if worse > allowed + eps:
        return "regressed"
    if gain > allowed + eps:
        return "improved"
    return "ok"


def compare(result: SuiteResult, baseline: dict[str, Any], tolerances: dict[str, Tolerance],
            scale: float = 1.0, baseline_path: str | Path = "", level: float = DEFAULT_LEVEL,
            success_margin: float = DEFAULT_SUCCESS_MARGIN, success_level: float = DEFAULT_SUCCESS_LEVEL
            ) -> RegressReport:
    """Compare a suite run with a baseline; see the :mod:`harness.regress` docstring for the rules."""
    if scale <= 0 or not math.isfinite(scale):
        raise HarnessError(f"--tolerance-scale must be a positive number, got {scale}")
    base_rows: dict[str, Any] = baseline.get("rows", {})
    rows: list[RowReport] = []
    for key in sorted(set(base_rows) | set(result.rows) | set(result.skipped)):
        if key in result.skipped:
            rows.append(RowReport(key, "skipped", note=result.skipped[key]))
        elif key not in result.rows:
            rows.append(RowReport(key, "missing", note="in the baseline but not produced by this suite run"))
        elif key not in base_rows:
            rows.append(RowReport(key, "new", note="no baseline row; run `harness regress --update` to record it"))
        else:
            rows.append(compare_row(key, base_rows[key], result.rows[key], tolerances, scale, level, success_margin,
                                    success_level))
    notes = list(result.notes)
    if baseline.get("suite") not in (None, result.suite):
        notes.append(f"baseline was written for suite {baseline.get('suite')!r}, not {result.suite!r}")
    reused = _reused_seeds(baseline.get("seeds"), result.seeds)
    if reused:
        notes.append(f"this run's trials reuse baseline seeds in {', '.join(reused)}: the comparison is not "
                     "of independent draws")
    return RegressReport(result.suite, rows, str(baseline_path), scale, notes, result.wall_s, level=level,
                         success_margin=success_margin, success_level=success_level)


def _reused_seeds(old: Any, new: dict[str, dict[str, Any]]) -> list[str]:
    """The ``<pipeline>/<sequence>`` runs whose trial seeds this run shares with the baseline's."""
    if not isinstance(old, dict):
        return []
    out = []
    for k, v in sorted(new.items()):
        o = old.get(k)
        if isinstance(o, dict) and set(o.get("trial_seeds") or []) & set(v.get("trial_seeds") or []):
            out.append(k)
    return out
