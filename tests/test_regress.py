"""``harness regress``: suite parsing, comparison rules, determinism, a deliberately worse variant,
and the default suite against the committed baseline (harness/suites/default.json)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from harness.cli import main
from harness.errors import HarnessError
from harness.regress import (
    DEFAULT_TOLERANCES,
    band_verdict,
    SuiteResult,
    Tolerance,
    compare,
    compare_row,
    load_baseline,
    load_suite,
    parse_suite,
    run_suite,
    worsen,
    write_baseline,
)

SMALL = {"klt": {"max_features": 150}, "odometry": {"init_min_points": 20}}  # pixel thresholds scale with the 320-px width by themselves
TINY = {
    "name": "tiny",
    "runs": [{
        "pipeline": "vo", "variants": ["destripe", "tidy", "clean"], "trials": 3, "baseline_trials": 5,
        "params": SMALL,
        "sequences": [{"synthetic": {"scene": "corridor", "trajectory": "circle", "noise": "indoor_severe",
                                     "frames": 90, "width": 320, "height": 256, "seed": 0}, "label": "corridor"}],
    }],
}


# ------------------------------------------------------------------------------------ parsing

def test_default_suite_parses_with_typed_entries():
    s = load_suite("default")
    assert s.name == "default" and s.runs[0].pipeline == "vo"
    assert s.runs[0].sequences[0].synthetic["width"] == 320
    assert s.runs[0].trials == 7 and s.runs[0].baseline_trials == 21 and s.runs[0].params == {}
    assert s.band_widen == 0.25
    assert s.baseline_path().name == "default.json"



def test_baseline_path_lies_beside_the_suite_file(tmp_path):
    from harness.regress import SUITE_DIR

    default = load_suite("default").baseline_path()
    assert default == SUITE_DIR / "default.json" and default.is_file()  # the committed file --update rewrites
    suite = tmp_path / "tiny.yaml"
    suite.write_text(yaml.safe_dump(TINY))
    assert load_suite(suite).baseline_path() == tmp_path / "tiny.json"
    suite.write_text(yaml.safe_dump({**TINY, "baseline": "b/other.json"}))
    assert load_suite(suite).baseline_path() == tmp_path / "b" / "other.json"
    assert parse_suite(TINY).baseline_path() == SUITE_DIR / "tiny.json"  # no file: the package's folder

@pytest.mark.parametrize("mutate, words", [
    (lambda d: d.update(bogus=1), ["unknown key 'bogus'", "valid keys", "runs"]),
    (lambda d: d["runs"][0].update(variant="x"), ["runs[0]", "unknown key 'variant'", "variants"]),
    (lambda d: d["runs"][0]["sequences"][0].update(frames=3), ["sequences[0]", "'frames'", "synthetic"]),
    (lambda d: d["runs"][0]["params"].update(tracker={"x": 1}), ["stage 'tracker'", "klt, odometry"]),
    (lambda d: d["runs"][0]["params"]["klt"].update(max_feat=3), ["klt.params", "max_feat", "max_features"]),
    (lambda d: d["runs"][0].update(variant_overrides={"nope": {"denoiser": "add_noise"}}), ["unknown variant 'nope'"]),
    (lambda d: d["runs"][0].update(variant_overrides={"clean": {"denoiser": "magic"}}), ["unknown denoiser 'magic'"]),
    (lambda d: d["runs"].append(json.loads(json.dumps(d["runs"][0]))), ["rows repeat", "vo/corridor"]),
    (lambda d: d.update(tolerances={"ate_rmse": {"rel": 0.1, "better": "up"}}), ["better must be one of"]),
    (lambda d: d["runs"][0]["sequences"][0]["synthetic"].update(colour=1), ["unknown synthetic key", "scene"]),
])
def test_suite_errors_name_the_problem(mutate, words):
    d = json.loads(json.dumps(TINY))
    mutate(d)
    with pytest.raises(HarnessError) as ei:
        s = parse_suite(d, "x.yaml")
        from harness.regress import _resolve_pipeline

        for r in s.runs:
            _resolve_pipeline(r, s)
            for q in r.sequences:
                q.open()
    msg = str(ei.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, msg


def test_unknown_suite_lists_suites():
    with pytest.raises(HarnessError, match="suites: default"):
        load_suite("nonexistent")


# --------------------------------------------------------------------------- comparison rules

TOL = dict(DEFAULT_TOLERANCES)


def _row(**kw):
    base = {"failed": False, "ate_rmse": 0.10, "static_ratio": 0.05, "features_per_frame": 100.0}
    base.update(kw)
    return base


@pytest.mark.parametrize("new, status", [
    (_row(), "ok"),
    (_row(ate_rmse=0.114), "ok"),          # +14 % < 15 %
    (_row(ate_rmse=0.116), "regressed"),   # +16 %
    (_row(ate_rmse=0.05), "improved"),     # better beyond the tolerance: not a failure
    (_row(static_ratio=0.079), "ok"),      # +0.029 absolute
    (_row(static_ratio=0.081), "regressed"),
    (_row(features_per_frame=89.0), "regressed"),  # higher is better: -11 %
    (_row(features_per_frame=150.0), "improved"),
    (_row(failed=True, ate_rmse=None, reason="no estimate"), "regressed"),
    (_row(ate_rmse=None), "regressed"),    # a number disappeared without a Fail
])
def test_compare_row_rules(new, status):
    r = compare_row("vo/s/v", _row(), new, TOL)
    assert r.status == status, [(d.metric, d.status) for d in r.diffs]


def test_fail_rules():
    failed = {"failed": True, "ate_rmse": None, "reason": "never initialised", "static_ratio": 0.3}
    # Fail -> Fail: nothing else compared, not a regression even if the track stats moved.
    assert compare_row("k", failed, dict(failed, static_ratio=0.9), TOL).status == "ok"
    # Fail -> works: an improvement.
    r = compare_row("k", failed, _row(), TOL)
    assert r.status == "improved" and r.diffs[0].note == "was Fail, now works"
    # works -> Fail: a regression naming the reason.
    r = compare_row("k", _row(), failed, TOL)
    assert r.status == "regressed" and "never initialised" in r.diffs[0].note


def _trow(ates, success=None, **kw):
    """A row with per-trial values (what the band rule reads): median ATE and its trials."""
    ok = [a for a in ates if a is not None]
    row = _row(ate_rmse=float(np.median(ok)) if ok else None, **kw)
    row["trials"] = {"ate_rmse": list(ates), "success": success or [int(a is not None) for a in ates]}
    return row


def test_band_rule_widens_the_baseline_trials_min_max():
    base = _trow([0.10, 0.12, 0.20])  # band 0.10-0.20, median 0.12
    # slack = 0.25 * 0.10 (band width) + max(0.002, 0.15 * 0.12) = 0.025 + 0.018 = 0.043
    st, slack, band = band_verdict([0.10, 0.12, 0.20], 0.24, TOL["ate_rmse"], widen=0.25)
    assert (st, band) == ("ok", (0.10, 0.20)) and slack == pytest.approx(0.043)
    assert compare_row("k", base, _trow([0.23, 0.24, 0.26]), TOL).status == "ok"  # median 0.24 < 0.243
    r = compare_row("k", base, _trow([0.20, 0.25, 0.40]), TOL)  # median 0.25 > 0.243
    assert r.status == "regressed"
    d = next(d for d in r.diffs if d.metric == "ate_rmse")
    assert d.band == (0.10, 0.20) and d.allowed == pytest.approx(0.043) and "0.1-0.2" in compare(
        SuiteResult("t", rows={"k": _trow([0.20, 0.25, 0.40])}), {"rows": {"k": base}}, TOL).table()
    assert compare_row("k", base, _trow([0.03, 0.05, 0.06]), TOL).status == "improved"  # below 0.10 - 0.043
    # the widening decides the first case: without it 0.24 lies beyond 0.20 + 0.018
    assert compare_row("k", base, _trow([0.23, 0.24, 0.26]), TOL, widen=0.0).status == "regressed"
    # without trials on the baseline side the tolerance rule applies
    assert compare_row("k", _row(ate_rmse=0.12), _trow([0.23, 0.24, 0.26]), TOL).status == "regressed"


def test_fail_rule_with_trials_follows_the_baseline_share_of_working_trials():
    now_fail = _trow([None, None, 0.1], failed=True, reason="2 of 3 trials failed")
    # every baseline trial worked: Fail now is a regression
    r = compare_row("k", _trow([0.1, 0.1, 0.1]), now_fail, TOL)
    assert r.status == "regressed" and "worked in all 3 trials" in r.diffs[0].note
    # the baseline failed in 2 of 5 trials itself: Fail now is within its spread
    r = compare_row("k", _trow([0.1, None, 0.1, None, 0.1]), now_fail, TOL)
    assert r.status == "ok" and "failed in 2 of 5 trials too" in r.diffs[0].note


def test_tolerance_scale_and_limits():
    assert compare_row("k", _row(), _row(ate_rmse=0.125), TOL, scale=2.0).status == "ok"
    assert compare_row("k", _row(), _row(ate_rmse=0.125), TOL, scale=1.0).status == "regressed"
    # the absolute floor: 0.001 -> 0.0025 is +150 % but within abs 0.002
    assert compare_row("k", _row(ate_rmse=0.001), _row(ate_rmse=0.0025), TOL).status == "ok"
    assert Tolerance(rel=0.1, abs=0.0).allowed(-2.0) == pytest.approx(0.2)
    both = {"x": Tolerance(abs=1.0, better="both")}
    assert compare_row("k", {"x": 5.0}, {"x": 6.5}, both).status == "regressed"
    assert compare_row("k", {"x": 5.0}, {"x": 3.5}, both).status == "regressed"


def test_compare_rows_missing_new_skipped():
    base = {"rows": {"a/s/none": _row(), "a/s/gone": _row(), "a/s/tidy": _row()}}
    res = SuiteResult("t", rows={"a/s/none": _row(), "a/s/fresh": _row()}, skipped={"a/s/tidy": "weights not found"})
    rep = compare(res, base, TOL)
    st = {r.key: r.status for r in rep.rows}
    assert st == {"a/s/none": "ok", "a/s/gone": "missing", "a/s/fresh": "new", "a/s/tidy": "skipped"}
    assert not rep.ok and [r.key for r in rep.regressions] == ["a/s/gone"]
    table = rep.table()
    assert "skipped: weights not found" in table and "missing" in table and "baseline" in table.splitlines()[0]
    with pytest.raises(HarnessError, match="tolerance-scale"):
        compare(res, base, TOL, scale=0)


def test_baseline_write_is_atomic_and_keeps_skipped_rows(tmp_path):
    path = tmp_path / "b" / "tiny.json"
    old = {"rows": {"vo/s/tidy": _row(ate_rmse=0.01), "vo/s/old": _row()}}
    res = SuiteResult("tiny", rows={"vo/s/none": _row(ate_rmse=float("nan"))}, skipped={"vo/s/tidy": "no weights"})
    write_baseline(res, path, keep=old)
    doc = load_baseline(path)
    assert set(doc["rows"]) == {"vo/s/none", "vo/s/tidy"}  # tidy kept, the stale row dropped
    assert doc["rows"]["vo/s/none"]["ate_rmse"] is None or math.isnan(doc["rows"]["vo/s/none"]["ate_rmse"])
    assert doc["kept_from_previous"] == ["vo/s/tidy"]
    assert sorted(p.name for p in path.parent.iterdir()) == ["tiny.json"]  # no temporary left
    json.loads(path.read_text())  # plain JSON (no NaN tokens from _row_metrics rows)
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(HarnessError, match="not a regress baseline"):
        load_baseline(tmp_path / "bad.json")
    with pytest.raises(HarnessError, match="--update"):
        load_baseline(tmp_path / "absent.json")


def test_tidy_variant_skipped_with_a_note_without_weights(monkeypatch, tmp_path):
    from tidy import weights as W

    monkeypatch.setattr(W, "WEIGHTS_DIR", tmp_path)  # no lite.pt there
    d = json.loads(json.dumps(TINY))
    d["runs"][0]["variants"] = ["tidy"]
    res = run_suite(parse_suite(d))
    assert res.rows == {}
    assert list(res.skipped) == ["vo/corridor/tidy"] and "not found" in res.skipped["vo/corridor/tidy"]
    assert any("variant 'tidy' skipped" in n for n in res.notes)


# ------------------------------------------------------------ running: determinism, worse variant

@pytest.fixture(scope="module")
def tiny_baseline(tmp_path_factory):
    """The tiny suite run once through the CLI with --update (the baseline), as files."""
    d = tmp_path_factory.mktemp("regress")
    suite = d / "tiny.yaml"
    suite.write_text(yaml.safe_dump(TINY))
    base = d / "tiny.json"
    assert main(["regress", "--suite", str(suite), "--baseline", str(base), "--update", "--quiet"]) == 0
    return suite, base


def test_suite_is_deterministic(tiny_baseline):
    suite, base = tiny_baseline
    rows = load_baseline(base)["rows"]
    again = run_suite(load_suite(suite), update=True).rows  # the baseline's own 5 trials again
    assert json.dumps(again, sort_keys=True) == json.dumps(rows, sort_keys=True)
    assert len(rows["vo/corridor/destripe"]["trials"]["ate_rmse"]) == 5
    # and the numbers are real: both variants track, the oracle better than destripe
    assert not rows["vo/corridor/clean"]["failed"] and not rows["vo/corridor/destripe"]["failed"]
    assert rows["vo/corridor/clean"]["ate_rmse"] < rows["vo/corridor/destripe"]["ate_rmse"]


def test_worse_variant_is_caught(tiny_baseline, capsys):
    suite, base = tiny_baseline
    rc = main(["regress", "--suite", str(suite), "--baseline", str(base), "--worsen", "destripe", "--quiet"])
    out, err = capsys.readouterr()
    assert rc == 1
    assert "regressed" in err and "vo/corridor/destripe" in err
    assert "vo/corridor/clean" not in err  # the untouched variant still passes
    assert "REGRESSED" in out and "baseline" in out


def test_a_weaker_denoiser_under_a_stronger_ones_row_is_caught(tiny_baseline, capsys):
    """The destriper posing as TIDY. On this short corridor their ATE trial bands overlap on OpenCV's
    own paths and only just part with AVX2/FMA3 off (0.014 against 0.016), so the ATE cannot be what
    tells them apart; the baseline separates them in the flicker against the clean frames (the same
    in every trial: it reads the undithered frames), and the gate must report the row there, and
    leave the rows it did not touch alone."""
    suite, base = tiny_baseline
    rows = load_baseline(base)["rows"]
    tidy, destripe = rows["vo/corridor/tidy"]["trials"], rows["vo/corridor/destripe"]["trials"]
    assert max(tidy["flicker"]) < 0.7 * min(destripe["flicker"])  # flicker: apart
    rc = main(["regress", "--suite", str(suite), "--baseline", str(base), "--swap", "tidy=destripe", "--quiet"])
    out, err = capsys.readouterr()
    assert rc == 1 and "vo/corridor/tidy: " in err and "flicker" in err, err
    assert "vo/corridor/destripe" not in err and "vo/corridor/clean" not in err


def test_a_broken_odometry_is_caught(tiny_baseline, capsys):
    """PnP's inlier threshold three times too loose (outliers enter the poses and stay in the map):
    the ATE leaves its band (measured on OpenCV's own paths: tidy 0.012 -> 0.035, destripe
    0.016 -> 0.048; with AVX2/FMA3 off, where this fixture writes its own baseline: destripe
    0.018 -> 0.046, clean's RPE 0.016 -> 0.025, tidy inside its band). The gyro prior dropped is not such a break here: on these 30 fps synthetic paths the
    constant-velocity prior does as well, and the default suite's medians stay inside every band
    (bench/README.md, "What the gate catches")."""
    suite, base = tiny_baseline
    rc = main(["regress", "--suite", str(suite), "--baseline", str(base), "--param", "odometry.pnp_reproj_px=6",
               "--quiet"])
    out, err = capsys.readouterr()
    assert rc == 1 and "regressed" in err and "ate_rmse" in err, err


def test_self_test_flags_say_what_is_wrong(tiny_baseline, capsys):
    suite, base = tiny_baseline
    for args, words, code in ((["--swap", "tidy"], "expected ROW=VARIANT", 2),
                              (["--swap", "bm3d=tidy"], "no run of suite", 1),
                              (["--param", "odometry=1"], "STAGE.KEY=VALUE", 2),
                              (["--param", "nostage.x=1"], "no run of suite", 1),
                              (["--swap", "tidy=destripe", "--update"], "would record", 2)):
        assert main(["regress", "--suite", str(suite), "--baseline", str(base), "--quiet", *args]) == code, args
        err = capsys.readouterr().err
        assert words in err and len(err.strip().splitlines()) == 1, err


def test_worsen_needs_a_known_variant():
    with pytest.raises(HarnessError, match="no run of suite 'tiny' has variant"):
        worsen(parse_suite(TINY), ["bilateral"])


# ---------------------------------------------------------------- the default suite on main

@pytest.mark.slow
def test_default_suite_passes_against_committed_baseline():
    """The default suite against the committed baseline, and what the project claims of it: the
    noise-free oracle initialises and tracks on every vo sequence, and TIDY beats the noisy input."""
    from harness.regress import regress

    report, result = regress("default")
    print(report.table())
    assert report.ok, "\n".join(report.regression_lines())
    from tidy import weights as W

    if not W.pretrained_path(W.DEFAULT_MODEL).is_file():
        assert any("variant 'tidy' skipped" in n for n in result.notes)  # said, not silent
    tio = {k.rsplit("/", 1)[0] for k in result.rows if k.startswith("vo/")}
    assert len(tio) == 3
    for seq in sorted(tio):
        clean = result.rows[f"{seq}/clean"]
        assert not clean["failed"] and clean["coverage"] > 0.9 and clean["features_per_frame"] > 80, (seq, clean)
        tidy = result.rows.get(f"{seq}/tidy")
        if tidy is not None:  # with the shipped weights
            assert not tidy["failed"] and min(tidy["trials"]["success"]) == 1, (seq, tidy)
    if f"{next(iter(tio))}/tidy" in result.rows:
        _tidy_beats_the_noisy_input(result.rows)


def _trial_vals(row, metric):
    return [v for v in row["trials"][metric] if v is not None]


def _tidy_beats_the_noisy_input(rows):
    """What holds of "TIDY beats the noisy input" over 7 perturbation trials, on every CPU path tried
    (bench/README.md, "Numbers that hold on another CPU"): on the corridor TIDY's whole ATE band lies
    below the noisy input's; on the atrium the noisy input fails (most trials never initialise) and
    TIDY works in every trial; on the room the ATE bands overlap (no result), but TIDY tracks the
    whole sequence in every trial and the noisy input only about three quarters of it. On all three
    TIDY's static-feature band (tracks stuck to the fixed pattern) lies below the noisy input's."""
    c, a, r = ("vo/corridor_circle_320x256_indoor_severe_s0", "vo/atrium_circle_320x256_indoor_severe_s1",
               "vo/room_eight_320x256_indoor_severe_s2")
    assert max(_trial_vals(rows[f"{c}/tidy"], "ate_rmse")) < min(_trial_vals(rows[f"{c}/none"], "ate_rmse"))
    assert rows[f"{a}/none"]["failed"] and not rows[f"{a}/tidy"]["failed"]
    assert min(_trial_vals(rows[f"{r}/tidy"], "coverage")) > rows[f"{r}/none"]["coverage"] + 0.1
    for seq in (c, a, r):
        assert max(_trial_vals(rows[f"{seq}/tidy"], "static_ratio")) < min(_trial_vals(rows[f"{seq}/none"], "static_ratio")), seq


def test_cli_regress_quiet_runs_and_reports(capsys, tiny_baseline):
    rc = main(["regress", "--quiet", "--suite", str(tiny_baseline[0]), "--baseline", str(tiny_baseline[1])])
    out, err = capsys.readouterr()
    assert rc == 0 and "regress: OK" in out, err + out


def test_cli_errors_are_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"name": "bad", "runs": [{"pipeline": "vo", "sequence": ["x"]}]}))
    for argv, words in (
        (["regress", "--suite", str(bad)], ["bad.yaml: runs[0]", "'sequences' must be a non-empty list"]),
        (["regress", "--baseline", str(tmp_path / "none.json")], ["none.json: baseline not found", "--update"]),
        (["regress", "--tolerance-scale", "0", "--baseline", str(tmp_path / "none.json")], ["tolerance-scale"]),
        (["regress", "--worsen", "clean", "--update"], ["--worsen with --update"]),
    ):
        rc = main(argv)
        out, err = capsys.readouterr()
        assert rc in (1, 2) and err.count("\n") == 1, (argv, err)
        for w in words:
            assert w in err, (argv, err)


def test_a_bad_last_run_fails_before_anything_runs(monkeypatch):
    import harness.runner

    monkeypatch.setattr(harness.runner, "run", lambda *a, **k: pytest.fail("ran before checking the suite"))
    d = json.loads(json.dumps(TINY))
    d["runs"].append({"pipeline": "vo", "variants": ["nope"], "sequences": [{"name": "synthetic/x", "label": "b"}]})
    with pytest.raises(HarnessError, match="unknown variant 'nope'"):
        run_suite(parse_suite(d))
    d["runs"][1] = {"pipeline": "vo", "sequences": [{"synthetic": {"sceen": "x"}}]}
    with pytest.raises(HarnessError, match="unknown synthetic key"):
        run_suite(parse_suite(d))


def test_oracle_fail_is_a_regression_even_against_a_fail_baseline():
    tol = DEFAULT_TOLERANCES
    old = {"failed": True, "oracle": True}
    assert compare_row("vo/s/clean", old, {"failed": True, "oracle": True}, tol).status == "regressed"
    assert compare_row("vo/s/none", {"failed": True}, {"failed": True}, tol).status == "ok"  # a noisy Fail may stay
    ok = {"failed": False, "oracle": True, "ate_rmse": 0.01, "ate_trials": [0.01, 0.012], "ate_lo": 0.01}
    assert compare_row("vo/s/clean", old, ok, tol).status == "improved"
