"""``harness sweep``: a bad request fails before any worker starts, parallel units give the
sequential numbers, resume skips finished units, a failing unit is a row of the table, and the
tables aggregate across sequences."""

from __future__ import annotations

import json

import pytest

from harness.sweep import SweepConfig, run_sweep, run_units
from harness.sweep.executor import UnitFailure

VARIANTS = ["none", "destripe"]


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    from harness.cli import main

    d = tmp_path_factory.mktemp("bags")
    for scene in ("corridor", "room"):
        assert main(["synth", "--scene", scene, "--trajectory", "circle", "--frames", "40", "--width", "160",
                     "--height", "128", "--format", "obv", "--out", str(d), "--no-progress"]) == 0
    return [str(d / "corridor_circle.bag"), str(d / "room_circle.bag")]


def _metrics(res):
    """Every metric but the timings (denoise_ms_mean/median, ...), which differ run to run."""
    return {k: {v: {m: x for m, x in vm.items() if "_ms" not in m and m != "wall_s"}
                for v, vm in u["metrics"]["variants"].items()} for k, u in res.units.items()}


def test_executor_keeps_order_and_reports_a_failure_in_its_place():
    import math

    for workers in (1, 2):
        out = run_units(math.sqrt, [4.0, 9.0, -1.0, 16.0], workers=workers)
        assert out[:2] == [2.0, 3.0] and out[3] == 4.0
        assert isinstance(out[2], UnitFailure) and out[2].message == "ValueError: math domain error"


@pytest.mark.slow
def test_two_workers_give_the_sequential_numbers_and_resume_skips_finished_units(bags, tmp_path):
    seq = run_sweep(SweepConfig(pipeline="tio", sequences=bags, out=str(tmp_path / "one"), variants=VARIANTS,
                                trials=2, workers=1))  # fmt: skip
    par = run_sweep(SweepConfig(pipeline="tio", sequences=bags, out=str(tmp_path / "two"), variants=VARIANTS,
                                trials=2, workers=2))  # fmt: skip
    assert not seq.failed() and not par.failed()
    assert json.dumps(_metrics(seq), sort_keys=True) == json.dumps(_metrics(par), sort_keys=True)
    pids = {u["pid"] for u in par.units.values()}
    assert len(pids) == 2  # really two processes
    # resume: delete one unit's record, run again: only that unit runs
    (tmp_path / "two" / "units").joinpath(next(iter(par.units)).strip("/").replace("/", "__"), "unit.json").unlink()
    again = run_sweep(SweepConfig(pipeline="tio", sequences=bags, out=str(tmp_path / "two"), variants=VARIANTS,
                                  trials=2, workers=2))  # fmt: skip
    assert again.skipped == [bags[1]]
    assert json.dumps(_metrics(again), sort_keys=True) == json.dumps(_metrics(par), sort_keys=True)
    md = (tmp_path / "two" / "sweep.md").read_text()
    assert "1 unit(s) reused" in md and "| obv/corridor_circle |" in md and "mean (where not Fail)" in md
    for f in ("sweep.csv", "sweep.json", "sweep.png"):
        assert (tmp_path / "two" / f).stat().st_size > 100
    # a different request (other trials) is not "finished"
    other = run_sweep(SweepConfig(pipeline="tio", sequences=bags[:1], out=str(tmp_path / "two"), variants=VARIANTS,
                                  trials=1, workers=1))  # fmt: skip
    assert other.skipped == []


@pytest.mark.slow
def test_a_failing_unit_is_a_row_not_the_end_of_the_sweep(bags, tmp_path, capsys):
    from harness.cli import main

    broken = tmp_path / "broken.bag"  # a name that passes the up-front check; its reader fails in the worker
    broken.write_bytes(b"not a bag")
    rc = main(["sweep", "--pipeline", "tio", "--seqs", f"{bags[0]},{broken}", "--variants", "none",
               "--trials", "1", "--out", str(tmp_path / "sw"), "--workers", "2"])
    assert rc == 1  # something failed
    md = (tmp_path / "sw" / "sweep.md").read_text()
    assert "| obv/corridor_circle |" in md and "error: " in md and "cannot open bag" in md and "1 failed" in md
    assert not (tmp_path / "sw" / "units" / str(broken).strip("/").replace("/", "__") / "unit.json").exists()


@pytest.fixture
def no_workers(monkeypatch):
    """Fail the test if the sweep hands anything to the executor."""
    import harness.sweep.sweep as sweep_mod

    def refuse(*a, **k):
        raise AssertionError("a worker was started")

    monkeypatch.setattr(sweep_mod, "run_units", refuse)


def _refused(argv, tmp_path, capsys) -> str:
    from harness.cli import main

    out = tmp_path / "sw"
    rc = main(["sweep", *argv, "--out", str(out), "--workers", "2"])
    err = capsys.readouterr().err.strip()
    assert rc == 1
    assert len(err.splitlines()) == 1, err  # one line, nothing printed before it
    assert not out.exists()  # no folder, no tables, no unit started
    return err


@pytest.mark.parametrize("argv, bad, valid", [
    (["--pipeline", "tio", "--seqs", "synthetic/corridor_circle", "--variants", "none,tydi"],
     "'tydi'", ["none", "tidy", "destripe"]),
    (["--pipeline", "toi", "--seqs", "synthetic/corridor_circle"], "'toi'", ["tio", "depth"]),
    (["--pipeline", "tio", "--seqs", "synthetic/corridor_circle,synthetic/corridr", "--variants", "none"],
     "'synthetic/corridr'", ["synthetic/corridor_circle", "synthetic/room_eight"]),
])  # fmt: skip
def test_a_bad_request_is_one_line_before_any_worker_starts(argv, bad, valid, tmp_path, capsys, no_workers):
    err = _refused(argv, tmp_path, capsys)
    assert bad in err and "valid: " in err, err
    listed = err.split("valid: ", 1)[1].split(" (")[0]
    assert set(valid) <= set(listed.split(", ")), err


def test_a_missing_path_is_refused_and_the_library_checks_too(tmp_path, capsys, no_workers):
    missing = str(tmp_path / "nowhere" / "x.bag")
    err = _refused(["--pipeline", "tio", "--seqs", missing, "--variants", "none"], tmp_path, capsys)
    assert repr(missing) in err and "no such path" in err and "synthetic/corridor_circle" in err
    from harness.errors import HarnessError

    # run_sweep itself (a library caller, no CLI) refuses before the executor and writes nothing
    for bad in (dict(variants=["none", "nope"]), dict(pipeline="nope"), dict(sequences=["synthetic/nope"])):
        kw = dict(pipeline="tio", sequences=["synthetic/corridor_circle"], out=str(tmp_path / "lib"), variants=["none"])
        with pytest.raises(HarnessError, match="nope"):
            run_sweep(SweepConfig(**{**kw, **bad}))
        assert not (tmp_path / "lib").exists()


def test_tables_aggregate_across_sequences():
    from harness.sweep.sweep import SweepResult
    from harness.sweep.tables import table_rows

    units = {
        "a": {"metrics": {"dataset": "d", "sequence": "a", "variants": {
            "none": {"ate_rmse": 0.3, "failed": False}, "tidy": {"ate_rmse": 0.1, "failed": False,
                                                                 "ate_trials": [0.1, 0.2], "ate_lo": 0.1, "ate_hi": 0.2}}}},
        "b": {"metrics": {"dataset": "d", "sequence": "b", "variants": {
            "none": {"ate_rmse": float("nan"), "failed": True}, "tidy": {"ate_rmse": 0.3, "failed": False}}}},
        "c": {"error": "boom"},
    }
    header, rows = table_rows(units, "ate_rmse", 3)
    assert header == ["sequence", "none", "tidy"]
    assert rows[0] == ["d/a", "0.300", "0.100 (0.100-0.200)"]
    assert rows[1] == ["d/b", "Fail", "0.300"]
    assert rows[2][:2] == ["c", "error: boom"]
    assert rows[3] == ["mean (where not Fail)", "0.300", "0.200"]
    assert rows[4] == ["median", "0.300", "0.200"]
    assert rows[5] == ["Fail", "1/2", "0/2"]
    assert SweepResult(config=None, units=units).failed() == ["c"]


def test_a_rerun_of_some_variants_replaces_them_and_recomputes_the_comparisons():
    from harness.sweep.sweep import SweepResult, replace_variants

    def unit(variants, request="r"):
        return {"key": "s", "request": request, "run_dir": "x", "metrics": {"variants": {
            v: {"ate_rmse": t[3], "ate_trials": t} for v, t in variants.items()}, "comparisons": []}}

    low, high = [0.10, 0.11, 0.12, 0.13, 0.14, 0.15, 0.16], [0.30, 0.31, 0.32, 0.33, 0.34, 0.35, 0.36]
    base = SweepResult(config=None, units={"s": unit({"none": high, "tidy": high}), "t": {"error": "boom"}})
    new = SweepResult(config=None, units={"s": unit({"tidy": low}, "n"), "t": unit({"tidy": low})})
    out = replace_variants(base, new, ["tidy"], ("none", "tidy"), 0.05, 1.11)
    m = out.units["s"]["metrics"]
    assert list(m["variants"]) == ["none", "tidy"] and m["variants"]["tidy"]["ate_trials"] == low
    assert m["variants"]["none"]["ate_trials"] == high  # kept
    (c,) = m["comparisons"]
    assert (c["a"], c["b"]) == ("tidy", "none") and c["verdict"] == "a better"  # over the combined trials
    assert out.units["s"]["rerun"]["variants"] == ["tidy"]
    assert out.units["t"] == {"error": "boom"}  # a unit that failed before keeps its error
    assert base.units["s"]["metrics"]["variants"]["tidy"]["ate_trials"] == high  # base untouched


@pytest.mark.slow
def test_ray_local_mode_gives_the_same_results():
    import math

    pytest.importorskip("ray")  # an optional extra: the test runs where it is installed
    out = run_units(math.sqrt, [4.0, 9.0, -1.0], ray_address="")
    assert out[:2] == [2.0, 3.0] and isinstance(out[2], UnitFailure) and "math domain error" in out[2].message


@pytest.mark.slow
def test_regress_rows_do_not_depend_on_the_number_of_workers():
    from harness.regress import parse_suite, run_suite

    seqs = [{"synthetic": {"scene": sc, "trajectory": "circle", "noise": "indoor_severe", "frames": 40, "width": 160,
                           "height": 128, "seed": k}, "label": sc} for k, sc in enumerate(("corridor", "room"))]
    suite = parse_suite({"name": "two", "runs": [{"pipeline": "tio", "variants": ["none", "destripe"], "trials": 2,
                                                  "sequences": seqs}]})  # fmt: skip
    one, two = run_suite(suite, workers=1), run_suite(suite, workers=2)
    assert sorted(one.rows) == sorted(two.rows) and len(one.rows) == 4
    assert json.dumps(one.rows, sort_keys=True) == json.dumps(two.rows, sort_keys=True)


@pytest.mark.slow
def test_a_sweep_on_local_ray_gives_the_pool_numbers(bags, tmp_path):
    pytest.importorskip("ray")
    kw = dict(pipeline="tio", sequences=bags[:1], variants=VARIANTS, trials=2)
    pool = run_sweep(SweepConfig(out=str(tmp_path / "pool"), workers=1, **kw))
    ray = run_sweep(SweepConfig(out=str(tmp_path / "ray"), ray="", **kw))
    assert not ray.failed(), ray.units
    assert json.dumps(_metrics(pool), sort_keys=True) == json.dumps(_metrics(ray), sort_keys=True)
