"""Comparing a suite run with its baseline, and formatting the verdict.

:func:`compare_row` judges one row metric by metric (the rules are in the :mod:`harness.regress`
docstring): a metric that both sides measured in several trials is judged by the baseline trials'
band (:func:`band_verdict`), one without trials by its :class:`~harness.regress.suite.Tolerance`;
:func:`compare` does every row of a run and returns a :class:`RegressReport`, whose
:meth:`~RegressReport.table` prints baseline, band, now and delta per metric.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harness.errors import HarnessError
from harness.regress.execute import SuiteResult
from harness.regress.suite import FAIL_KEY, SUCCESS_KEY, TRIALS_KEY, Tolerance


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
    band: tuple[float, float] | None = None
    """The baseline trials' min-max when the verdict came from the band rule (``allowed`` is then the
    slack added on each side of it)."""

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


# The metric..allowed columns of a table line that has no metric to show.
_BLANK = f"{'-':<19} {'':>10} {'':>17} {'':>10} {'':>10} {'':>9}"


@dataclass
class RegressReport:
    """The verdict of :func:`compare`; ``ok`` is False when any row regressed."""

    suite: str
    rows: list[RowReport]
    baseline_path: str = ""
    tolerance_scale: float = 1.0
    notes: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    band_widen: float = 0.0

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
                + f" (band widening {self.band_widen:g}, tolerance scale {self.tolerance_scale:g}; "
                  f"baseline {self.baseline_path})")

    def regression_lines(self) -> list[str]:
        """One line per offending row: what moved, from what to what."""
        out = []
        for r in self.regressions:
            bad = [d for d in r.diffs if d.status in ("regressed", "missing")]
            what = "; ".join(f"{d.metric} {_fmt(d.old)} -> {_fmt(d.new)}" + (f" ({d.note})" if d.note else "")
                             for d in bad) or r.note
            out.append(f"{r.key}: {what}")
        return out


def _table_header(kw: int) -> list[str]:
    """The column titles and a rule under them; ``kw`` is the width of the row column."""
    head = (f"{'row':<{kw}} {'metric':<19} {'baseline':>10} {'baseline band':>17} {'now':>10} {'delta':>10} "
            f"{'allowed':>9}  verdict")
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
    band = "-" if d.band is None else f"{_fmt(d.band[0])}-{_fmt(d.band[1])}"
    return (f"{key:<{kw}} {d.metric:<19} {_fmt(d.old):>10} {band:>17} {_fmt(d.new):>10} "
            f"{_fmt(d.delta, True):>10} {_fmt(d.allowed):>9}  {verdict}")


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
    vals = (row.get(TRIALS_KEY) or {}).get(metric) or []
    return [f for f in (_num(v) for v in vals) if f is not None]


def band_verdict(old_trials: list[float], new_median: float, tol: Tolerance, scale: float = 1.0,
                 widen: float = 0.25) -> tuple[str, float, tuple[float, float]]:
    """The band rule: ``(status, slack, (lo, hi))``.

    ``lo``..``hi`` is the min-max of the baseline's trials; the slack on each side is
    ``widen * (hi - lo) + max(abs, rel * |baseline median|) * scale``. The new trials' median beyond
    ``hi + slack`` (for ``better: lower``; below ``lo - slack`` for ``higher``; either for ``both``)
    is ``regressed``, beyond the other side ``improved``, else ``ok``.
    """
    lo, hi = min(old_trials), max(old_trials)
    med = float(statistics.median(old_trials))
    slack = widen * (hi - lo) + tol.allowed(med, scale)
    eps = 1e-12 * max(1.0, abs(med))
    above, below = new_median > hi + slack + eps, new_median < lo - slack - eps
    if tol.better == "lower":
        status = "regressed" if above else "improved" if below else "ok"
    elif tol.better == "higher":
        status = "regressed" if below else "improved" if above else "ok"
    else:
        status = "regressed" if (above or below) else "ok"
    return status, slack, (lo, hi)


SUCCESS_TOL = Tolerance(abs=0.0, better="higher")
"""The per-trial success (1 = the trial was evaluated and did not fail) under the band rule: a row
whose baseline trials all worked must keep a majority of working trials; one whose baseline failed
in some trials may fail now."""


def compare_row(key: str, old: dict[str, Any], new: dict[str, Any], tolerances: dict[str, Tolerance],
                scale: float = 1.0, widen: float = 0.25) -> RowReport:
    """Verdict for one row (see the :mod:`harness.regress` docstring for the rules)."""
    old_fail = bool(old.get(FAIL_KEY, False))
    if new.get("oracle") and new.get(FAIL_KEY):
        # The noise-free frames are the front-end's upper bound: a Fail there is a bug of the
        # front-end or the renderer, never a baseline to keep (not even Fail -> Fail).
        return RowReport(key, "regressed", [MetricDiff(key, FAIL_KEY, old_fail, True, status="regressed",
                                                       note="the noise-free oracle failed")])
    fail = _fail_diff(key, old, new, widen)
    diffs: list[MetricDiff] = [] if fail is None else [fail]
    if fail is not None and fail.status == "regressed":
        return RowReport(key, "regressed", diffs)
    if fail is not None and fail.new:
        # Fail now (in both, or allowed by the baseline's own failed trials): a Fail's numbers are NaN
        return RowReport(key, "ok", diffs, note=fail.note or "Fail in both")
    for metric, tol in tolerances.items():
        d = _metric_diff(key, metric, tol, old, new, old_fail, scale, widen)
        if d is not None:
            diffs.append(d)
    statuses = {d.status for d in diffs}
    row_status = "regressed" if "regressed" in statuses else "improved" if "improved" in statuses else "ok"
    return RowReport(key, row_status, diffs)


def _fail_diff(key: str, old: dict[str, Any], new: dict[str, Any], widen: float) -> MetricDiff | None:
    """The ``failed`` verdict of a row, or None when neither side records it.

    With per-trial successes on both sides the band rule judges the share of working trials;
    without them a row that was not Fail must stay Fail-free.
    """
    if FAIL_KEY not in old and FAIL_KEY not in new:
        return None
    old_fail, new_fail = bool(old.get(FAIL_KEY, False)), bool(new.get(FAIL_KEY, False))
    if old_fail and not new_fail:
        return MetricDiff(key, FAIL_KEY, True, False, status="improved", note="was Fail, now works")
    if not new_fail:
        return MetricDiff(key, FAIL_KEY, old_fail, new_fail, status="ok")
    if old_fail:
        return MetricDiff(key, FAIL_KEY, True, True, status="ok", note="Fail in both")
    why = f"now Fail: {new.get('reason', '')}".strip()
    old_s, new_s = _trial_values(old, SUCCESS_KEY), _trial_values(new, SUCCESS_KEY)
    if old_s and new_s:
        status, slack, band = band_verdict(old_s, float(statistics.median(new_s)), SUCCESS_TOL, 1.0, widen)
        n_bad = sum(v < 0.5 for v in old_s)
        if status != "regressed":
            return MetricDiff(key, FAIL_KEY, False, True, status="ok", band=band, allowed=slack,
                              note=f"Fail now; the baseline failed in {n_bad} of {len(old_s)} trials too")
        return MetricDiff(key, FAIL_KEY, False, True, status="regressed", band=band, allowed=slack,
                          note=f"{why}; the baseline worked in all {len(old_s)} trials")
    return MetricDiff(key, FAIL_KEY, False, True, status="regressed", note=why)


def _metric_diff(key: str, metric: str, tol: Tolerance, old: dict[str, Any], new: dict[str, Any],
                 old_fail: bool, scale: float, widen: float = 0.25) -> MetricDiff | None:
    """The verdict on one metric of a row, or None when neither side has it: the band rule when
    the baseline has two or more trial values of it and the run has some, else the tolerance."""
    if metric not in old and metric not in new:
        return None
    o, n = _num(old.get(metric)), _num(new.get(metric))
    if metric not in old:
        return MetricDiff(key, metric, None, n, status="new")
    if o is None and n is None:
        return MetricDiff(key, metric, None, None, status="ok")
    if o is None:
        status = "improved" if old_fail else "new"
        return MetricDiff(key, metric, None, n, status=status, note="no baseline value")
    if n is None:
        return MetricDiff(key, metric, o, None, status="regressed", note="no value now")
    old_t, new_t = _trial_values(old, metric), _trial_values(new, metric)
    if len(old_t) >= 2 and new_t:
        status, slack, band = band_verdict(old_t, n, tol, scale, widen)
        return MetricDiff(key, metric, o, n, allowed=slack, status=status, band=band)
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
            scale: float = 1.0, baseline_path: str | Path = "", widen: float = 0.25) -> RegressReport:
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
            rows.append(compare_row(key, base_rows[key], result.rows[key], tolerances, scale, widen))
    notes = list(result.notes)
    if baseline.get("suite") not in (None, result.suite):
        notes.append(f"baseline was written for suite {baseline.get('suite')!r}, not {result.suite!r}")
    return RegressReport(result.suite, rows, str(baseline_path), scale, notes, result.wall_s, band_widen=widen)
