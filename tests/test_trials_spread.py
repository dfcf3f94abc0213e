"""Odometry numbers with their spread: the trials' ATE band (min-max) in the table,
the ground truth of the processed frames only, trials that perturb the tracker too (their own seeds
and input dither), the oracle's own tone range."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

import harness
from harness.datasets.synthetic.sequence import SyntheticSequence, camera_noise
from harness.eval.trajectory import TrajectoryMetrics
from harness.core.run_table import format_table
from harness.eval.trajectory import ate_spread


def _tm(ate: float | None) -> TrajectoryMetrics:
    return TrajectoryMetrics(failed=True, reason="x") if ate is None else TrajectoryMetrics(ate_rmse=ate, failed=False)


def test_ate_spread_is_the_min_max_of_the_working_trials():
    s = ate_spread([_tm(0.2), _tm(None), _tm(0.1), _tm(0.4)])
    assert s["ate_trials"] == [0.2, None, 0.1, 0.4]
    assert (s["ate_min"], s["ate_max"], s["ate_lo"], s["ate_hi"], s["ate_band"]) == (0.1, 0.4, 0.1, 0.4, "range")
    assert s["ate_spread_rel"] == pytest.approx(0.3 / 0.2)
    # five trials or more: still the min-max (an interquartile range of 5 would be 0.2-0.4 here and
    # would not hold another run's median often enough)
    s5 = ate_spread([_tm(a) for a in (0.1, 0.2, 0.3, 0.4, 1.0)])
    assert s5["ate_band"] == "range" and (s5["ate_lo"], s5["ate_hi"]) == (0.1, 1.0)
    assert ate_spread([_tm(None)]) == {"ate_trials": [None]}


def test_dither_moves_a_fixed_share_of_pixels_by_one_grey_level():
    from harness.stages.klt_stage import dither_u8

    img = np.full((100, 200), 128, np.uint8)
    img[0, :] = 0
    img[1, :] = 255
    out = dither_u8(img, 0.01, np.random.default_rng(3))
    d = out.astype(int) - img.astype(int)
    assert set(np.unique(d)) <= {-1, 0, 1} and 150 <= np.count_nonzero(d) <= 200  # 200 draws, with replacement
    assert out[0].min() == 0 and out[1].max() == 255  # clipped, never wrapped
    assert np.array_equal(dither_u8(img, 0.01, np.random.default_rng(3)), out)  # seeded
    assert dither_u8(img, 0.0, np.random.default_rng(3)) is img
    flat = np.full((100, 200), 77, np.uint8)
    assert dither_u8(flat, 0.01, np.random.default_rng(3)) is flat  # nothing to perturb
    with pytest.raises(harness.HarnessError, match="dither_fraction"):
        from harness.stages.klt_stage import KLTStageConfig

        KLTStageConfig(dither_fraction=0.9)


def _result(bands: dict[str, tuple | None]):
    variants = {}
    for name, b in bands.items():
        m = {"ate_rmse": math.nan, "failed": True, "ate_trials": [None, None]} if b is None else {
            "ate_rmse": (b[0] + b[1]) / 2, "failed": False, "ate_lo": b[0], "ate_hi": b[1], "ate_trials": [b[0], b[1]]}
        variants[name] = SimpleNamespace(metrics=m)
    return SimpleNamespace(pipeline="tio", dataset="d", sequence="s", n_frames=10, variants=variants, gt_length_m=5.0)


def test_table_shows_the_trials_band_and_the_failed_share():
    res = _result({"none": None, "tidy": (0.02, 0.05), "destripe": (0.04, 0.06), "median": (0.10, 0.20)})
    lines = format_table(res).splitlines()
    assert "ATE trials [m]" in lines[1] and lines[0].endswith("ground-truth path 5.00 m")
    row = {ln.split()[0]: ln for ln in lines[3:7]}
    assert "0.020-0.050" in row["tidy"] and row["tidy"].split()[2] == "0.020-0.050"
    assert "(0/2 ok)" in row["none"] and len(row["median"].split()) == len(row["none"].split()) - 2
    assert "ATE trials:" in lines[-1]  # no comparisons on the result: no verdict lines


@pytest.fixture(scope="module")
def corridor_run():
    seq = SyntheticSequence("corridor", "circle", frames=600, noise="indoor_severe", width=320, height=256)
    return seq, harness.run("tio", seq, variants=["destripe", "clean"], trials=2, max_frames=150, sinks=False)


@pytest.mark.slow
def test_gt_length_and_coverage_are_of_the_processed_frames(corridor_run):
    seq, res = corridor_run
    gt = seq.ground_truth()
    assert res.n_frames == 150
    assert res.gt_length_m == pytest.approx(gt.between(gt.t_ns[0], gt.t_ns[149]).length_m)
    assert res.gt_length_m < 0.3 * gt.length_m
    assert f"ground-truth path {res.gt_length_m:.2f} m" in res.table()
    assert res.metrics()["gt_length_m"] == res.gt_length_m
    clean = res.variants["clean"].metrics
    assert not clean["failed"] and clean["coverage"] > 0.9  # of the 150 frames, not of 600


@pytest.mark.slow
def test_each_trial_tracks_its_own_perturbed_frames(corridor_run):
    _, res = corridor_run
    t0, t1 = res.variants["destripe"].trials
    # the dither and the KLT's own seed reach the tracker: other tracks, not only other RANSAC samples
    assert t0["n_tracks"] != t1["n_tracks"] or t0["mean_track_length"] != t1["mean_track_length"]
    assert abs(t0["features_per_frame"] - t1["features_per_frame"]) < 3  # a perturbation, not another camera
    assert t0["ate_rmse"] != t1["ate_rmse"]
    m = res.variants["destripe"].metrics
    assert m["ate_trials"] == [t0["ate_rmse"], t1["ate_rmse"]]
    assert m["ate_lo"] <= m["ate_rmse"] <= m["ate_hi"]


@pytest.mark.slow
def test_without_dither_the_trials_differ_only_in_their_seeds():
    """``dither_fraction: 0`` and one trial reproduce the tracker exactly; the flicker metric reads
    the undithered frames, so it is the same with and without the dither."""
    from harness.pipeline import load_pipeline

    seq = SyntheticSequence("corridor", "circle", frames=40, noise="indoor_severe", width=320, height=256)
    cfg = load_pipeline("tio")
    runs = {}
    for d in (0.0, 0.01):
        cfg.stages[0].params = {**cfg.stages[0].params, "dither_fraction": d}
        runs[d] = harness.run(cfg, seq, variants=["destripe"], trials=1, sinks=False).variants["destripe"].metrics
    assert runs[0.0]["flicker"] == runs[0.01]["flicker"]
    assert runs[0.0]["n_tracks"] != runs[0.01]["n_tracks"] or runs[0.0]["mean_track_length"] != runs[0.01]["mean_track_length"]


def test_oracle_clean_frames_get_their_own_tone_range():
    """The noisy frames' range (sensor offset and drift included) clips the clean ones; the oracle
    maps its own, and on room/eight its frames keep the texture to track."""
    seq = SyntheticSequence("room", "eight", frames=40, noise="indoor_severe", width=320, height=256, seed=2)
    res = harness.run("tio", seq, variants=["clean"], trials=1, sinks=False)
    m = res.variants["clean"].metrics
    assert m["features_per_frame"] > 80, m["features_per_frame"]  # a shared range clips enough to fall far below


def test_pattern_gain_scales_the_column_pattern():
    base, strong = camera_noise("indoor_severe"), camera_noise("indoor_severe", 3.0)
    assert strong.col_offset_sigma == 3 * base.col_offset_sigma and strong.netd_mk == base.netd_mk
    a = next(iter(SyntheticSequence("corridor", "static", frames=1, width=64, height=48).frames()))
    b = next(iter(SyntheticSequence("corridor", "static", frames=1, width=64, height=48, pattern_gain=3).frames()))
    cols = lambda f: np.std(np.mean(f.image.astype(float) - f.clean, axis=0))  # noqa: E731
    assert cols(b) > 2 * cols(a)
    with pytest.raises(harness.HarnessError, match="pattern_gain"):
        SyntheticSequence("corridor", "circle", frames=1, pattern_gain=-1)


def test_temporal_gain_scales_the_temporal_noise_only():
    base, quiet = camera_noise("indoor_severe"), camera_noise("indoor_severe", 3.0, 0.25)
    assert quiet.netd_mk == 0.25 * base.netd_mk and quiet.row_temporal_sigma == 0.25 * base.row_temporal_sigma
    assert quiet.col_offset_sigma == 3 * base.col_offset_sigma
    # two frames of a still camera differ by the temporal noise alone
    diff = lambda **kw: np.std(np.subtract(*[f.image.astype(float) for f in SyntheticSequence(  # noqa: E731
        "corridor", "static", frames=2, width=64, height=48, **kw).frames()]))
    d1, d4 = diff(), diff(temporal_gain=0.25)
    assert 0.15 < d4 / d1 < 0.4, (d1, d4)
    with pytest.raises(harness.HarnessError, match="temporal_gain applies to tidy.noise presets only"):
        SyntheticSequence("corridor", "circle", frames=1, noise="indep_v1", temporal_gain=0.5)
