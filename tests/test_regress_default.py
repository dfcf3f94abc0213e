"""The default regression suite against the committed baseline (harness/suites/default.json) on
this machine's own OpenCV code paths, and what the project claims of it. It runs first, on its own
worker (tests/conftest.py), beside tests/test_regress_cross_cpu.py on the other."""

from __future__ import annotations

import pytest


@pytest.mark.slow
def test_default_suite_passes_against_committed_baseline():
    """The default suite against the committed baseline, and what the project claims of it: the
    noise-free oracle initialises and tracks on every vo and every tio sequence, and TIDY beats the
    noisy input (vo: ATE, tracking and static features; tio: the share of working trials)."""
    from harness.regress import regress

    report, result = regress("default")
    print(report.table())
    assert report.ok, "\n".join(report.regression_lines())
    from tidy import weights as W

    if not W.pretrained_path(W.DEFAULT_MODEL).is_file():
        assert any("variant 'tidy' skipped" in n for n in result.notes)  # said, not silent
    vo = {k.rsplit("/", 1)[0] for k in result.rows if k.startswith("vo/")}
    tio = {k.rsplit("/", 1)[0] for k in result.rows if k.startswith("tio/")}
    assert len(vo) == 3 and len(tio) == 3
    for seq in sorted(vo):
        clean = result.rows[f"{seq}/clean"]
        assert not clean["failed"] and clean["coverage"] > 0.9 and clean["features_per_frame"] > 80, (seq, clean)
        tidy = result.rows.get(f"{seq}/tidy")
        if tidy is not None:  # with the shipped weights
            assert not tidy["failed"] and min(tidy["trials"]["success"]) == 1, (seq, tidy)
    for seq in sorted(tio):
        clean = result.rows[f"{seq}/clean"]
        assert min(clean["trials"]["success"]) == 1 and clean["coverage"] > 0.8, (seq, clean)
    if f"{next(iter(vo))}/tidy" in result.rows:
        _tidy_beats_the_noisy_input(result.rows)
        _tidy_works_more_often_than_the_noisy_input_in_the_vio(result.rows, sorted(tio))


def _tidy_works_more_often_than_the_noisy_input_in_the_vio(rows, seqs):
    """The VIO on TIDY's frames works in at least as many of the check's trials as on the noisy
    input on every sequence, and in more over the three; on the atrium the noisy input fails in
    most trials."""
    ok = {(s, v): sum(rows[f"{s}/{v}"]["trials"]["success"]) for s in seqs for v in ("none", "tidy")}
    assert all(ok[s, "tidy"] >= ok[s, "none"] for s in seqs), ok
    assert sum(ok[s, "tidy"] for s in seqs) > sum(ok[s, "none"] for s in seqs), ok
    atrium = "tio/atrium_circle_320x256_indoor_severe_s1"
    assert rows[f"{atrium}/none"]["failed"], ok



def _trial_vals(row, metric):
    return [v for v in row["trials"][metric] if v is not None]


def _tidy_beats_the_noisy_input(rows):
    """What holds of "TIDY beats the noisy input" over 7 perturbation trials: on the corridor TIDY's
    whole ATE band lies below the noisy input's; on the atrium the noisy input fails (most trials
    never initialise) and TIDY does not; on the room the rank test leaves the ATE undecided
    (docs/results/baseline_verdicts.md), but every TIDY trial covers more than a tenth more of the
    sequence than the noisy input. On all three TIDY's static-feature band (tracks stuck to the
    fixed pattern) lies below the noisy input's."""
    c, a, r = ("vo/corridor_circle_320x256_indoor_severe_s0", "vo/atrium_circle_320x256_indoor_severe_s1",
               "vo/room_eight_320x256_indoor_severe_s2")
    assert max(_trial_vals(rows[f"{c}/tidy"], "ate_rmse")) < min(_trial_vals(rows[f"{c}/none"], "ate_rmse"))
    assert rows[f"{a}/none"]["failed"] and not rows[f"{a}/tidy"]["failed"]
    assert min(_trial_vals(rows[f"{r}/tidy"], "coverage")) > rows[f"{r}/none"]["coverage"] + 0.1
    for seq in (c, a, r):
        assert max(_trial_vals(rows[f"{seq}/tidy"], "static_ratio")) < min(_trial_vals(rows[f"{seq}/none"], "static_ratio")), seq