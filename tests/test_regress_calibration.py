"""The regression gate's error rates, estimated (harness.regress.calibration): on synthetic trials
with a known spread, and on the committed baseline's own trials (harness/suites/default.json). No
pipeline runs here."""

from __future__ import annotations

import json

import numpy as np
import pytest

from harness.cli import main
from harness.regress import DEFAULT_LEVEL, DEFAULT_TOLERANCES, SUITE_DIR, Tolerance, load_suite
from harness.regress.calibration import (calibrate, check_trials_of, false_alarm_rate, power, split_draw,
                                         subset_row)

ATE = {"ate_rmse": DEFAULT_TOLERANCES["ate_rmse"]}


def _rows(n_rows: int, spread: float, n: int = 21, seed: int = 0, pipeline: str = "vo") -> dict:
    """Rows whose ATE trials are log-normal around 0.1 with log-sd ``spread``, every trial working."""
    rng = np.random.default_rng(seed)
    out = {}
    for i in range(n_rows):
        a = rng.lognormal(np.log(0.1), spread, n)
        out[f"{pipeline}/s{i}/v"] = {"failed": False, "ate_rmse": float(np.median(a)),
                                     "trials": {"ate_rmse": [float(x) for x in a], "success": [1] * n}}
    return out


def test_a_split_draw_is_without_replacement_and_rebuilds_the_row():
    row = {"failed": False, "trials": {"ate_rmse": [float(i + 1) for i in range(21)], "success": [1] * 21}}
    old, new = split_draw({"vo/s/v": row}, {"vo": 7}, np.random.default_rng(0))["vo/s/v"]
    a, b = old["trials"]["ate_rmse"], new["trials"]["ate_rmse"]
    assert len(a) == 14 and len(b) == 7 and sorted(a + b) == row["trials"]["ate_rmse"]  # disjoint, all used
    assert new["ate_rmse"] == float(np.median(b)) and not new["failed"]
    half = {"trials": {"ate_rmse": [0.1, 0.2, None, None, None], "success": [1, 1, 0, 0, 0]}, "oracle": True}
    sub = subset_row(half, [0, 1, 2, 3, 4], ate_factor=1.5)
    assert sub["failed"] and sub["ate_rmse"] is None and sub["oracle"]  # more than half failed: Fail
    assert sub["trials"]["ate_rmse"][:2] == [pytest.approx(0.15), pytest.approx(0.3)]
    assert not subset_row(half, [0, 1, 2, 3])["failed"]  # half failed: a tie is not Fail
    with pytest.raises(Exception, match="cannot be split"):
        split_draw({"vo/s/v": row}, {"vo": 21}, np.random.default_rng(0))


def test_a_known_shift_is_detected_at_the_stated_power():
    """A 1.5x ATE on rows whose 21 trials spread by a log-sd of 0.1 (a tight row, such as the oracle's)
    is caught in every draw; at a log-sd of 0.3 (a wide row) it is caught rarely: the gate's power
    depends on the row's spread."""
    tight = power(_rows(5, 0.1), {"vo": 7}, ATE, factor=1.5, draws=100)
    assert tight.median == 1.0 and tight.range[0] >= 0.98
    wide = power(_rows(5, 0.3), {"vo": 7}, ATE, factor=1.5, draws=100)
    assert wide.median < 0.25
    # and a larger factor on the wide rows is caught again
    assert power(_rows(5, 0.3), {"vo": 7}, ATE, factor=3.0, draws=50).median >= 0.9


def test_the_null_false_alarm_rate_is_within_its_bound():
    # the rank test alone (no margin): a split of exchangeable trials is its exact null
    zero = {"ate_rmse": Tolerance(better="lower", ratio=True)}
    fa = false_alarm_rate(_rows(1, 0.3), {"vo": 7}, zero, draws=2000, level=0.05)
    assert 0.03 <= fa.rate <= 0.05 + 3 * (0.05 * 0.95 / 2000) ** 0.5
    # the gate (margin and default level) over a suite's worth of such rows
    fa = false_alarm_rate(_rows(30, 0.3), {"vo": 7}, ATE, draws=300, level=DEFAULT_LEVEL)
    assert fa.rate <= 0.01 and fa.rows == 30


def test_a_bootstrap_would_understate_the_false_alarm_rate():
    """The pseudo-check drawn with replacement from the very trials the baseline keeps ties with
    them and lies inside them by construction: at a level of 0.05 without a margin it rejects less
    often than the split, which meets the test's exact null."""
    from harness.regress.compare import trial_verdict

    zero = Tolerance(better="lower", ratio=True)
    rows = _rows(1, 0.3)
    vals = rows["vo/s0/v"]["trials"]["ate_rmse"]
    rng = np.random.default_rng(1)
    boot = np.mean([trial_verdict(vals, list(rng.choice(vals, 7)), zero, level=0.05).status == "regressed"
                    for _ in range(1000)])
    split = false_alarm_rate(rows, {"vo": 7}, {"ate_rmse": zero}, draws=1000, level=0.05).rate
    assert boot < 0.7 * split, (boot, split)


# ------------------------------------------------------------------- the committed baseline

STATED_FALSE_ALARMS = 0.015
"""The bound on a default-suite run's false-alarm rate (the per-metric level aims at about 1 %)."""
STATED_POWER_MEDIAN = 0.08
"""The committed baseline's median power for a 1.5x ATE over the vo rows (pinned: rewriting the
baseline moves it)."""


@pytest.fixture(scope="module")
def committed():
    return load_suite("default"), json.loads((SUITE_DIR / "default.json").read_text())


@pytest.mark.slow
def test_committed_baseline_false_alarm_rate_is_within_the_stated_bound(committed):
    """What `harness regress --calibrate 2000` gives on the committed baseline, draw for draw: the
    false-alarm rate per suite run under its bound, the median power for a 1.5x ATE over the vo rows
    as pinned."""
    suite, doc = committed
    assert check_trials_of(suite) == {"vo": 7, "tio": 5, "depth": 1}
    cal = calibrate(suite, doc, draws=2000, power_draws=400)
    assert cal.false_alarms.rows == 30  # every vo and tio row; the depth rows keep no trials
    assert cal.false_alarms.rate <= STATED_FALSE_ALARMS, cal.text()
    assert cal.power.median == pytest.approx(STATED_POWER_MEDIAN, abs=0.005), cal.text()
    # the power for the ATE regression: the rows with a tight spread catch it
    per = cal.power.per_row
    for seq in ("vo/corridor_circle_320x256_indoor_severe_s0/clean",
                "vo/corridor_circle_320x256_indoor_severe_s0/destripe"):
        assert per[seq] >= 0.9, cal.text()
    # a tio split cannot reach the level: those rows are named, not estimated
    tio = sorted(k for k in per if k.startswith("tio/"))
    assert cal.power.unreachable == tio == cal.false_alarms.unreachable and len(tio) == 9
    assert max(per[k] for k in tio) <= 0.1 and "cannot reach the level" in cal.text()  # share false alarms only


def test_cli_calibrate_prints_both_figures(capsys):
    assert main(["regress", "--calibrate", "5"]) == 0
    out = capsys.readouterr().out
    assert "false alarms per suite run" in out and "power for a 1.5x ATE" in out
    assert main(["regress", "--calibrate", "5", "--update"]) == 2
    assert "--calibrate runs no pipeline" in capsys.readouterr().err
