"""``harness regress``: suite parsing, comparison rules, determinism, a deliberately worse variant,
and the default suite against the committed baseline (harness/suites/default.json)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import missing_data
import yaml

from harness.cli import main
from harness.errors import HarnessError
from harness.regress import (
    CHECK_SEED_OFFSET,
    DEFAULT_LEVEL,
    DEFAULT_TOLERANCES,
    SuiteResult,
    Tolerance,
    compare,
    compare_row,
    load_baseline,
    load_suite,
    parse_suite,
    run_suite,
    share_verdict,
    trial_verdict,
    worsen,
    write_baseline,
)

SMALL = {"klt": {"max_features": 150}, "odometry": {"init_min_points": 20}}  # pixel thresholds scale with the 320-px width by themselves
# Fewer check trials than the default suite's: the exact rank test's smallest p is larger there, so
# the tiny suite states a level its trial counts can reach (the default level is for the default suite's).
TINY = {
    "name": "tiny",
    "level": 0.01,
    "runs": [{
        "pipeline": "vo", "variants": ["destripe", "tidy", "clean"], "trials": 4, "baseline_trials": 8,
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
    assert s.runs[1].pipeline == "tio" and (s.runs[1].trials, s.runs[1].baseline_trials) == (5, 15)
    assert s.level == DEFAULT_LEVEL and s.baseline_path().name == "default.json"


def test_the_old_band_widen_key_is_a_one_line_error():
    with pytest.raises(HarnessError) as ei:
        parse_suite({**TINY, "band_widen": 0.25}, "old.yaml")
    msg = str(ei.value)
    assert "\n" not in msg and "old.yaml: 'band_widen'" in msg and "rank test" in msg and "delete the key" in msg
    with pytest.raises(HarnessError, match="level must be a number in"):
        parse_suite({**TINY, "level": 0})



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
    """A row with per-trial values (what the rank test reads): median ATE of the working trials."""
    ok = [a for a in ates if a is not None]
    row = _row(ate_rmse=float(np.median(ok)) if ok else None, **kw)
    row["trials"] = {"ate_rmse": list(ates), "success": success or [int(a is not None) for a in ates]}
    return row


BASE21 = [round(0.080 + 0.002 * i, 3) for i in range(21)]  # evenly spaced around a median of 0.1


def test_a_significant_shift_beyond_the_margin_regresses_and_the_table_says_so():
    new = [0.150, 0.155, 0.160, 0.165, 0.170, 0.175, 0.180]  # all above the baseline's max
    v = trial_verdict(BASE21, new, TOL["ate_rmse"], level=1e-4)
    # every new trial above every baseline trial: the smallest p there is
    assert v.status == "regressed" and v.p == pytest.approx(1 / math.comb(28, 7))
    assert v.ratio and v.effect == pytest.approx(1.65, abs=0.03) and v.allowed == pytest.approx(0.015)
    rep = compare(SuiteResult("t", rows={"k": _trow(new)}), {"rows": {"k": _trow(BASE21)}}, TOL, level=1e-4)
    line = next(ln for ln in rep.table().splitlines() if "ate_rmse" in ln)
    assert "REGRESSED" in line and "x1.6" in line and "0.015" in line and "8.4e-07" in line
    assert "rank test at 0.0001" in rep.table()


def test_a_tiny_significant_shift_passes_and_a_large_insignificant_one_too():
    tight = [0.100 + 0.0001 * i for i in range(21)]
    shifted = [0.1045 + 0.0001 * i for i in range(7)]  # every trial above the baseline's
    v = trial_verdict(tight, shifted, TOL["ate_rmse"], level=1e-4)
    assert v.effect == pytest.approx(1.04, abs=0.01) and v.status == "ok"  # inside the ATE's margin
    from harness.eval.compare import rank_test

    assert rank_test(shifted, tight, "greater").p < 1e-6  # significant: the margin alone passes it
    # a large ratio on the median, but the trials spread too widely for the test to tell it from chance
    wide = [0.02 * 1.11 ** i for i in range(21)]
    v = trial_verdict(wide, [x * 1.5 for x in wide[3:21:3]] + [wide[10] * 1.5], TOL["ate_rmse"], level=1e-4)
    assert v.effect > 1.3 and v.p > 1e-4 and v.status == "ok"


def test_improvements_are_reported_on_the_other_side_and_never_fail():
    better = [0.040, 0.042, 0.044, 0.046, 0.048, 0.050, 0.052]
    v = trial_verdict(BASE21, better, TOL["ate_rmse"], level=1e-4)
    assert v.status == "improved" and v.effect < 0.6 and v.p < 1e-6
    r = compare_row("k", _trow(BASE21), _trow(better), TOL, level=1e-4)
    assert r.status == "improved" and compare(SuiteResult("t", rows={"k": _trow(better)}),
                                              {"rows": {"k": _trow(BASE21)}}, TOL, level=1e-4).ok
    # higher-is-better: fewer features is the worse side
    fpf = Tolerance(rel=0.10, abs=2.0, better="higher")
    base = [100.0 + i for i in range(21)]
    assert trial_verdict(base, [70.0 + i for i in range(7)], fpf, level=1e-4).status == "regressed"
    assert trial_verdict(base, [140.0 + i for i in range(7)], fpf, level=1e-4).status == "improved"


def test_the_test_is_one_sided_not_two_sided():
    """A case between the two: the one-sided p is under the level, the two-sided one (twice it) is
    not; a gate that ran the two-sided test would pass this regression."""
    from harness.eval.compare import rank_test

    new = [0.125, 0.119, 0.118, 0.116, 0.114, 0.113, 0.111]  # all but one among the baseline's top trials
    tol = Tolerance(rel=0.10, abs=0.002, better="lower", ratio=True)
    one, two = rank_test(new, BASE21, "greater").p, rank_test(new, BASE21, "two-sided").p
    assert one == pytest.approx(0.00083, abs=1e-5) and two == pytest.approx(2 * one, rel=0.05)
    v = trial_verdict(BASE21, new, tol, level=0.001)
    assert v.status == "regressed" and v.p == pytest.approx(one) and v.effect > 1.1


def test_failed_trials_rank_worst_and_are_not_dropped():
    """Three working new trials at 1.3x and four failed: with the failures ranked worst every new
    trial lies above every baseline trial (p = 1 / C(28, 7)); with them dropped, three trials above
    21 give p = 1 / C(24, 3) = 4.9e-4, which a level of 1e-4 does not reject."""
    new = [0.130, 0.131, 0.132, None, None, None, None]
    v = trial_verdict(BASE21, new, TOL["ate_rmse"], level=1e-4)
    assert v.status == "regressed" and v.p == pytest.approx(1 / math.comb(28, 7))
    dropped = trial_verdict(BASE21, [x for x in new if x is not None], TOL["ate_rmse"], level=1e-4)
    assert dropped.status == "ok" and dropped.p == pytest.approx(1 / math.comb(24, 3))
    # every new trial failed: regressed whatever the values were, with the reason said
    r = compare_row("k", _trow(BASE21), _trow([None] * 7, failed=True, reason="7 of 7 trials failed"), TOL, level=1e-4)
    d = next(d for d in r.diffs if d.metric == "ate_rmse")
    assert r.status == "regressed" and d.note == "every trial failed now"


def test_the_band_rule_would_pass_what_the_rank_test_catches():
    """A band rule: the new median beyond the baseline's min-max widened by a quarter of its
    width plus the tolerance. One baseline trial at 3x the median widens that band to hold a 1.5x
    regression whose every trial lies above the other twenty baseline trials; the rank test (a
    failed or wild trial is one rank, not a band edge) catches it."""
    base = BASE21[:20] + [0.300]
    new = [0.150, 0.151, 0.152, 0.153, 0.154, 0.155, 0.156]
    med = float(np.median(base))
    band_hi = max(base) + 0.25 * (max(base) - min(base)) + max(0.002, 0.15 * med)
    assert float(np.median(new)) < band_hi  # the band rule: ok
    v = trial_verdict(base, new, TOL["ate_rmse"], level=1e-4)
    assert v.status == "regressed" and v.effect > 1.4


def test_share_of_working_trials_is_judged_in_every_row():
    # every baseline trial worked: three working of seven now regresses; four of seven does not reach
    # this level; neither row is Fail, which a rule judging the share only in Fail rows would need
    sv = share_verdict([1] * 21, [1, 1, 1, 0, 0, 0, 0], level=0.01)
    assert sv.status == "regressed" and sv.p == pytest.approx(0.0017094, rel=1e-4)
    assert share_verdict([1] * 21, [1, 1, 1, 1, 0, 0, 0], level=0.01).p == pytest.approx(0.010684, rel=1e-4)
    # a baseline that failed in some trials may still regress
    sv = share_verdict([1] * 15 + [0] * 6, [1, 0, 0, 0, 0, 0, 0], level=0.02)
    assert sv.status == "regressed" and "works 1/7 now, 15/21 in the baseline" in sv.text()
    # a drop inside the margin is not tested at all, whatever the level
    assert share_verdict([1] * 21, [1] * 6 + [0], level=0.5).status == "ok"
    assert share_verdict([0] * 15 + [1] * 6, [1] * 7, level=0.02).status == "improved"
    # in a row: the share verdict on `failed`, and the ATE judged by its own trials as well
    base = _trow(BASE21)
    now = _trow([0.100, 0.101, 0.102, None, None, None, None])
    r = compare_row("k", base, now, TOL, success_level=0.02)
    d = r.diffs[0]
    assert r.status == "regressed" and d.metric == "failed" and d.status == "regressed" and "3/7" in d.note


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


@pytest.mark.slow
def test_suite_is_deterministic(tiny_baseline):
    suite, base = tiny_baseline
    rows = load_baseline(base)["rows"]
    one = load_suite(suite)
    one.runs[0].variants = ["destripe"]  # one row again, with the baseline's own trials
    again = run_suite(one, update=True).rows
    assert list(again) == ["vo/corridor/destripe"]
    assert json.dumps(again["vo/corridor/destripe"], sort_keys=True) == json.dumps(rows["vo/corridor/destripe"], sort_keys=True)
    assert len(rows["vo/corridor/destripe"]["trials"]["ate_rmse"]) == 8
    # and the numbers are real: both variants track, the oracle better than destripe
    assert not rows["vo/corridor/clean"]["failed"] and not rows["vo/corridor/destripe"]["failed"]
    assert rows["vo/corridor/clean"]["ate_rmse"] < rows["vo/corridor/destripe"]["ate_rmse"]


@pytest.mark.slow
def test_a_check_draws_other_trials_than_the_baseline(tiny_baseline, capsys, monkeypatch):
    """``harness regress --quiet`` against an unchanged baseline passes and says so. The baseline
    records its seeds; a check runs CHECK_SEED_OFFSET above them, so its trials are fresh draws:
    none of its seeds is the baseline's and its first trials are not the baseline's first trials (as
    they would be if both ran at the run's own seed). One check run serves both: the command's
    call of ``harness.regress.regress`` is recorded on its way through."""
    import harness.regress as regress_module

    suite, base = tiny_baseline
    doc = load_baseline(base)
    assert doc["seeds"] == {"vo/corridor": {"seed": 0, "trial_seeds": [0, 1000, 2000, 3000, 4000, 5000, 6000, 7000]}}
    assert doc["check_seed_offset"] == CHECK_SEED_OFFSET and doc["cpu"] and "opencv_cpu_disable" in doc
    assert doc["git_revision"] and doc["created"].endswith("+00:00")
    seen = []
    real = regress_module.regress
    monkeypatch.setattr(regress_module, "regress", lambda *a, **k: seen.append(real(*a, **k)) or seen[-1])
    rc = main(["regress", "--quiet", "--suite", str(suite), "--baseline", str(base)])
    out, err = capsys.readouterr()
    assert rc == 0 and "regress: OK" in out, err + out
    (report, result), = seen
    seeds = result.seeds["vo/corridor"]["trial_seeds"]
    assert seeds == [CHECK_SEED_OFFSET + 1000 * k for k in range(4)]
    assert not set(seeds) & set(doc["seeds"]["vo/corridor"]["trial_seeds"])
    assert not any("reuse baseline seeds" in n for n in report.notes)
    for v in ("destripe", "clean"):
        assert result.rows[f"vo/corridor/{v}"]["trials"]["ate_rmse"] != doc["rows"][f"vo/corridor/{v}"]["trials"]["ate_rmse"][:4]
    assert report.ok, report.table()


@pytest.mark.slow
def test_worse_variant_is_caught(tiny_baseline, capsys):
    suite, base = tiny_baseline
    rc = main(["regress", "--suite", str(suite), "--baseline", str(base), "--worsen", "destripe", "--quiet"])
    out, err = capsys.readouterr()
    assert rc == 1
    assert "regressed" in err and "vo/corridor/destripe" in err
    assert "vo/corridor/clean" not in err  # the untouched variant still passes
    assert "REGRESSED" in out and "baseline" in out


@pytest.mark.slow
def test_a_weaker_denoiser_under_a_stronger_ones_row_is_caught(tiny_baseline, capsys):
    """The destriper posing as TIDY. On this short corridor their ATE trials overlap, so the ATE
    cannot be what tells them apart here; the baseline separates them in the flicker against the
    clean frames (the same in every trial: it reads the undithered frames), and the gate must report
    the row there, and leave the rows it did not touch alone. The default suite's rows, where the
    ATE does separate them, are test_swap_fails_on_ate_where_the_baseline_separates_the_two."""
    suite, base = tiny_baseline
    rows = load_baseline(base)["rows"]
    tidy, destripe = rows["vo/corridor/tidy"]["trials"], rows["vo/corridor/destripe"]["trials"]
    assert max(tidy["flicker"]) < 0.7 * min(destripe["flicker"])  # flicker: apart
    rc = main(["regress", "--suite", str(suite), "--baseline", str(base), "--swap", "tidy=destripe", "--quiet"])
    out, err = capsys.readouterr()
    assert rc == 1 and "vo/corridor/tidy: " in err and "flicker" in err, err
    assert "vo/corridor/destripe" not in err and "vo/corridor/clean" not in err


@pytest.mark.slow
def test_a_broken_odometry_is_caught(tiny_baseline, capsys):
    """PnP's inlier threshold three times too loose (outliers enter the poses and stay in the map):
    the ATE moves beyond its margin and the rank test finds it. The gyro prior dropped is not such a
    break here: on these 30 fps synthetic paths the constant-velocity prior serves as well."""
    suite, base = tiny_baseline
    rc = main(["regress", "--suite", str(suite), "--baseline", str(base), "--param", "odometry.pnp_reproj_px=6",
               "--quiet"])
    out, err = capsys.readouterr()
    assert rc == 1 and "regressed" in err and "ate_rmse" in err, err


@pytest.mark.slow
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


@pytest.mark.slow
def test_swap_fails_on_ate_where_the_baseline_separates_the_two():
    """The destriper posing as TIDY on the default suite's vo sequences where the committed
    baseline's ATE trials of the two differ by a two-sided rank test (p < 0.01): where the destriper
    is the worse one the row regresses on the ATE itself, where it is the better one the ATE does
    not regress. Only the tidy rows of those sequences run."""
    import copy

    from harness.eval.compare import rank_test
    from harness.regress import impersonate, load_suite
    from tidy import weights as W

    if not W.pretrained_path(W.DEFAULT_MODEL).is_file():
        missing_data("no shipped TIDY weights")
    suite = load_suite("default")
    base = load_baseline(suite.baseline_path())["rows"]
    vo = copy.deepcopy(next(r for r in suite.runs if r.pipeline == "vo"))
    worse, better = [], []
    for spec in vo.sequences:
        t = base[f"vo/{spec.key}/tidy"]["trials"]["ate_rmse"]
        d = base[f"vo/{spec.key}/destripe"]["trials"]["ate_rmse"]
        if rank_test(d, t).p < 0.01:
            (worse if rank_test(d, t, "greater").p < rank_test(d, t, "less").p else better).append(spec)
    assert worse, "the baseline separates tidy from destripe on no sequence"
    vo.sequences, vo.variants = worse + better, ["tidy"]
    one = copy.deepcopy(suite)
    one.runs = [vo]
    result = run_suite(impersonate(one, {"tidy": "destripe"}))
    tol = suite.all_tolerances()
    for spec in worse + better:
        key = f"vo/{spec.key}/tidy"
        r = compare_row(key, base[key], result.rows[key], tol, 1.0, suite.level, suite.success_margin,
                        suite.success_level)
        ate = next(d for d in r.diffs if d.metric == "ate_rmse")
        if spec in worse:
            assert ate.status == "regressed" and r.status == "regressed", (key, ate)
        else:
            assert ate.status != "regressed", (key, ate)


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
