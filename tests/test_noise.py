"""Microbolometer noise model: fixed pattern per camera, drift statistics, NETD, NUC, stripes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import missing_data

from tidy.errors import TidyError
from tidy.noise import (
    NOISE_PRESETS,
    STRIPE_KINDS,
    NoiseConfig,
    SimulatedCamera,
    drift_std_since_nuc,
    drift_step,
    random_noise_config,
    stripe_noise_8bit,
)
from tidy.radiometry import celsius_to_raw, counts_per_kelvin

H, W = 48, 64


def flat(celsius: float = 27.0, h: int = H, w: int = W) -> np.ndarray:
    return np.round(celsius_to_raw(np.full((h, w), celsius))).astype(np.uint16)


def scene(h: int = H, w: int = W) -> np.ndarray:
    yy, xx = np.mgrid[0:h, 0:w]
    return np.round(celsius_to_raw(22.0 + 4.0 * xx / w + 2.0 * np.sin(yy / 5.0))).astype(np.uint16)


# Fixed pattern only: no temporal noise, no drift.
FPN_ONLY = dataclasses.replace(
    NOISE_PRESETS["indoor_severe"], netd_mk=0.0, row_temporal_sigma=0.0, drift_global=0.0, drift_column=0.0,
    drift_lowfreq=0.0, drift_rate=0.0, drift_rate_col=0.0,
)  # fmt: skip


@pytest.mark.parametrize("preset", sorted(NOISE_PRESETS))
def test_every_preset_runs(preset):
    cam = SimulatedCamera(preset, H, W, seed=3)
    out = cam.apply(scene(), 0.0)
    assert out.shape == (H, W) and out.dtype == np.uint16
    out2 = cam.apply(scene(), 1 / 30)
    assert out2.shape == (H, W)


def test_clean_preset_is_identity():
    x = scene()
    np.testing.assert_array_equal(SimulatedCamera("clean", H, W, seed=0).apply(x, 5.0), x)


def test_fixed_pattern_identical_across_frames():
    cam = SimulatedCamera(FPN_ONLY, H, W, seed=7)
    x = scene()
    a, b, c = cam.apply(x, 0.0), cam.apply(x, 10.0), cam.apply(x, 3600.0)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, c)
    assert np.abs(a.astype(float) - x).mean() > 5  # and it is a real pattern, not the identity


def test_fixed_pattern_same_seed_same_camera_different_seed_different():
    x = scene()
    a = SimulatedCamera("indoor_severe", H, W, seed=1)
    b = SimulatedCamera("indoor_severe", H, W, seed=1)
    c = SimulatedCamera("indoor_severe", H, W, seed=2)
    np.testing.assert_array_equal(a.apply(x, 0.0), b.apply(x, 0.0))
    np.testing.assert_array_equal(a.col_offset, b.col_offset)
    # Different seeds: uncorrelated column patterns and offsets.
    assert abs(np.corrcoef(a.col_offset, c.col_offset)[0, 1]) < 0.4
    assert abs(np.corrcoef(a.offset.ravel(), c.offset.ravel())[0, 1]) < 0.1
    assert not np.array_equal(a.apply(x, 1.0), c.apply(x, 0.0))


def test_fixed_pattern_strengths_match_config():
    cfg = FPN_ONLY
    cam = SimulatedCamera(cfg, 400, 500, seed=0)
    assert cam.col_offset.std() == pytest.approx(cfg.col_offset_sigma, rel=0.1)
    assert cam.row_offset.std() == pytest.approx(cfg.row_offset_sigma, rel=0.1)
    ok = ~cam.hot_mask
    assert cam.offset[ok].std() == pytest.approx(cfg.offset_sigma, rel=0.05)
    g = cam.gain[~cam.dead_mask]
    assert g.std() == pytest.approx(np.hypot(cfg.gain_sigma, cfg.col_gain_sigma), rel=0.1)


def test_frames_of_one_camera_share_the_pattern():
    # Full indoor_severe: two frames a second apart differ only by temporal noise and tiny drift;
    # the fixed pattern (much larger) is common to both.
    cam = SimulatedCamera("indoor_severe", H, W, seed=4)
    x = scene()
    a, b = cam.apply(x, 0.0).astype(float), cam.apply(x, 1.0).astype(float)
    pattern = (a - x).std()
    assert pattern > 20
    assert (a - b).std() < 0.25 * pattern


def test_temporal_std_from_netd_on_flat_scene():
    cfg = NoiseConfig(netd_mk=50.0)
    cam = SimulatedCamera(cfg, 256, 320, seed=0)
    x = flat(27.0, 256, 320)
    a, b = cam.apply(x, 0.0).astype(float), cam.apply(x, 0.1).astype(float)
    measured = (a - b).std() / np.sqrt(2)
    expected = 0.050 * counts_per_kelvin(27.0)  # 2.64 counts
    assert expected == pytest.approx(2.64, abs=0.01)
    # Integer rounding adds 1/12 count^2 of variance (0.6 % of the std here); the 5 % tolerance
    # leaves room for it and for the sampling error of the std.
    assert measured == pytest.approx(expected, rel=0.05)
    # Hotter scenes have more counts per kelvin, so more noise in counts for the same NETD.
    hot = flat(80.0, 256, 320)
    cam2 = SimulatedCamera(cfg, 256, 320, seed=1)
    h1, h2 = cam2.apply(hot, 0.0).astype(float), cam2.apply(hot, 0.1).astype(float)
    assert (h1 - h2).std() / np.sqrt(2) == pytest.approx(0.05 * counts_per_kelvin(80.0), rel=0.05)


def test_gauss_markov_stationary_variance_and_correlation():
    rng = np.random.default_rng(0)
    sigma, tau, dt = 3.0, 50.0, 5.0
    z = np.zeros(20000)
    for _ in range(100):  # 500 s = 10 tau: stationary
        z = drift_step(z, dt, sigma, "gauss_markov", tau, rng)
    assert z.std() == pytest.approx(sigma, rel=0.03)
    z2 = drift_step(z, 25.0, sigma, "gauss_markov", tau, rng)
    assert np.corrcoef(z, z2)[0, 1] == pytest.approx(np.exp(-25.0 / tau), abs=0.02)


def test_gauss_markov_variance_growth_after_reset():
    rng = np.random.default_rng(1)
    sigma, tau = 2.0, 100.0
    z = np.zeros(20000)
    t = 0.0
    for dt in (10.0, 10.0, 30.0):
        z = drift_step(z, dt, sigma, "gauss_markov", tau, rng)
        t += dt
        assert z.std() == pytest.approx(float(drift_std_since_nuc(t, sigma, "gauss_markov", tau)), rel=0.03)


def test_random_walk_variance_grows_linearly():
    rng = np.random.default_rng(2)
    sigma = 0.5  # counts / sqrt(s)
    z = np.zeros(20000)
    for _ in range(40):
        z = drift_step(z, 2.5, sigma, "random_walk", 1.0, rng)
    assert z.std() == pytest.approx(sigma * np.sqrt(100.0), rel=0.03)  # 5 counts after 100 s
    assert float(drift_std_since_nuc(100.0, sigma, "random_walk", 1.0)) == pytest.approx(5.0)


def test_drift_cannot_run_backwards():
    with pytest.raises(TidyError, match="backwards"):
        drift_step(np.zeros(3), -1.0, 1.0, "gauss_markov", 10.0, np.random.default_rng(0))
    cam = SimulatedCamera("mild", H, W, seed=0)
    cam.apply(scene(), 10.0)
    cam.apply(scene(), 10.0)  # equal times are fine (stereo pairs, clean + noisy)
    with pytest.raises(TidyError, match="backwards"):
        cam.apply(scene(), 9.0)


def test_camera_column_drift_matches_parameters():
    # One camera's per-column drift states are independent processes: their spread at the first
    # frame equals the analytic std since the last NUC.
    cfg = NoiseConfig(netd_mk=0.0, drift_column=6.0, drift_tau_s=3600.0, initial_time_since_nuc_s=1800.0)
    cam = SimulatedCamera(cfg, 4, 20000, seed=0)
    cam.apply(flat(27.0, 4, 20000), 0.0)
    expected = float(drift_std_since_nuc(1800.0, 6.0, "gauss_markov", 3600.0))
    assert cam.z_column.std() == pytest.approx(expected, rel=0.03)
    d = cam.drift_field()
    np.testing.assert_allclose(d[0], d[3], atol=1e-4)  # column-structured: same down each column


def test_linear_drift_term():
    cfg = NoiseConfig(netd_mk=0.0, drift_rate=0.02, initial_time_since_nuc_s=100.0)
    cam = SimulatedCamera(cfg, H, W, seed=0)
    cam.apply(flat(), 0.0)
    assert cam.drift_field().mean() == pytest.approx(0.02 * 100.0, abs=1e-4)
    cam.apply(flat(), 50.0)
    assert cam.drift_field().mean() == pytest.approx(0.02 * 150.0, abs=1e-4)


def test_nuc_resets_drift():
    cam = SimulatedCamera("indoor_severe", H, W, seed=5)
    x = scene()
    cam.apply(x, 0.0)
    before = cam.drift_field()
    assert np.abs(before).max() > 50  # two hours without NUC
    cam.nuc(10.0)
    np.testing.assert_array_equal(cam.drift_field(), 0.0)
    cam.apply(x, 11.0)  # one second after the NUC: drift has barely started again
    assert np.abs(cam.drift_field()).max() < 0.1 * np.abs(before).max()
    # The fixed pattern survives the NUC: FPN-only frames are unchanged by it.
    fpn = SimulatedCamera(FPN_ONLY, H, W, seed=5)
    a = fpn.apply(x, 0.0)
    fpn.nuc(1.0)
    np.testing.assert_array_equal(fpn.apply(x, 2.0), a)
    with pytest.raises(TidyError, match="before"):
        cam.nuc(5.0)


def test_periodic_nuc():
    cfg = NoiseConfig(netd_mk=0.0, drift_rate=1.0, nuc_period_s=10.0, initial_time_since_nuc_s=3.0)
    cam = SimulatedCamera(cfg, H, W, seed=0)
    cam.apply(flat(), 100.0)
    assert cam.drift_field().mean() == pytest.approx(3.0, abs=1e-4)
    cam.apply(flat(), 105.0)  # NUC at 107 not reached yet: 8 s of drift
    assert cam.drift_field().mean() == pytest.approx(8.0, abs=1e-4)
    cam.apply(flat(), 125.0)  # NUCs at 107 and 117: 8 s since the last one
    assert cam.t_nuc == pytest.approx(117.0)
    assert cam.drift_field().mean() == pytest.approx(8.0, abs=1e-4)


def test_dead_and_hot_pixels():
    cfg = NoiseConfig(netd_mk=0.0, dead_fraction=0.01, hot_fraction=0.01, bit_depth=14)
    cam = SimulatedCamera(cfg, 100, 100, seed=0)
    assert 50 < cam.dead_mask.sum() < 150 and 50 < cam.hot_mask.sum() < 150
    a, b = cam.apply(flat(20.0, 100, 100), 0.0), cam.apply(flat(40.0, 100, 100), 1.0)
    np.testing.assert_array_equal(a[cam.dead_mask], b[cam.dead_mask])  # dead: no response
    assert np.all(a[cam.hot_mask].astype(int) - int(celsius_to_raw(20.0)) >= 299)
    assert a.max() <= 2**14 - 1


def test_output_clips_to_bit_depth():
    cfg = NoiseConfig(netd_mk=0.0, bit_depth=14)
    out = SimulatedCamera(cfg, 4, 4, seed=0).apply(np.full((4, 4), 60000, np.uint16), 0.0)
    assert np.all(out == 2**14 - 1)


def test_errors():
    with pytest.raises(TidyError, match="indoor_severe"):
        SimulatedCamera("no_such_preset", H, W)
    cam = SimulatedCamera("mild", H, W)
    with pytest.raises(TidyError, match="shape"):
        cam.apply(np.zeros((H + 1, W), np.uint16), 0.0)
    with pytest.raises(TidyError, match="drift_model"):
        NoiseConfig(drift_model="brownian")
    with pytest.raises(TidyError, match="offset_sigma"):
        NoiseConfig(offset_sigma=-1.0)


def test_random_noise_config_is_seeded_and_usable():
    a = random_noise_config(np.random.default_rng(3))
    b = random_noise_config(np.random.default_rng(3))
    assert a == b
    cfgs = [random_noise_config(np.random.default_rng(s)) for s in range(30)]
    assert len({c.col_offset_sigma for c in cfgs}) > 20
    assert {c.drift_model for c in cfgs} == {"gauss_markov", "random_walk"}
    assert all(30.0 <= c.netd_mk <= 80.0 for c in cfgs)
    out = SimulatedCamera(cfgs[0], H, W, seed=0).apply(scene(), 0.0)
    assert out.dtype == np.uint16


def test_random_noise_config_draws_dense_defects_for_training():
    from tidy.noise import DEFECT_TRAIN_DENSITY

    lo, hi = DEFECT_TRAIN_DENSITY
    dense = [random_noise_config(np.random.default_rng(s), defect_probability=1.0) for s in range(20)]
    dens = np.array([c.dead_fraction + c.hot_fraction for c in dense])
    assert np.all((dens >= lo * 0.999) & (dens <= hi * 1.001)) and dens.std() > 0
    assert all(c.dead_fraction > 0 and c.hot_fraction > 0 for c in dense)
    plain = [random_noise_config(np.random.default_rng(s), defect_probability=0.0) for s in range(20)]
    assert max(c.dead_fraction + c.hot_fraction for c in plain) <= 3e-4  # the presets' own densities
    cam = SimulatedCamera(dense[0], 256, 256, seed=1)
    n = int((cam.dead_mask | cam.hot_mask).sum())
    assert 0.5 * dens[0] * 256 * 256 <= n <= 1.5 * dens[0] * 256 * 256
    mixed = [random_noise_config(np.random.default_rng(s)) for s in range(200)]
    share = np.mean([c.dead_fraction + c.hot_fraction >= lo * 0.999 for c in mixed])
    assert 0.4 <= share <= 0.6


# ------------------------------------------------------------------------------ 8-bit stripes


@pytest.mark.parametrize("kind", STRIPE_KINDS)
def test_stripe_kinds_shape_range_and_column_structure(kind, rng):
    x = np.full((64, 96), 0.5, np.float32)
    y = stripe_noise_8bit(x, kind, rng)
    assert y.shape == x.shape and y.dtype == np.float32
    assert y.min() >= 0.0 and y.max() <= 1.0
    d = y - x
    col = d.mean(axis=0)
    assert col.std() > 0.005  # visible column stripes
    if kind != "mixed":
        np.testing.assert_allclose(d, np.broadcast_to(col, d.shape), atol=1e-6)  # identical rows
    else:
        assert (d - col).std() > 0.015  # plus pixel noise


def test_stripe_periodic_repeats(rng):
    y = stripe_noise_8bit(np.full((8, 240), 0.5, np.float32), "periodic", rng)[0]
    errs = {p: np.abs(y[p:] - y[:-p]).mean() for p in range(2, 12)}
    best = min(errs, key=errs.get)
    assert 6 <= best <= 8
    assert errs[best] < 0.3 * np.median(list(errs.values()))


def test_stripe_gain_depends_on_intensity():
    x = np.tile(np.linspace(0.05, 0.95, 64, dtype=np.float32)[:, None], (1, 50))
    y = stripe_noise_8bit(x, "column_gain_offset", np.random.default_rng(0))
    d = y - x
    # The column response changes with the scene level: rows of different intensity differ.
    assert np.abs(d[-1] - d[0]).mean() > 0.01


def test_stripe_errors(rng):
    with pytest.raises(TidyError, match="kind"):
        stripe_noise_8bit(np.zeros((4, 4)), "rain", rng)
    with pytest.raises(TidyError, match="2-D"):
        stripe_noise_8bit(np.zeros((1, 4, 4)), "mixed", rng)


# ---------------------------------------------------------------------- calibration (real data)


@pytest.mark.data
def test_indoor_severe_metrics_inside_real_noisy_range(shared_thermal):
    """Median WE/WDSI of simulated indoor_severe frames lie inside the real NUC-less images' range."""
    import cv2

    from tidy.metrics import wavelet_entropy, wdsi
    from tidy.tonemap import fieldscale, percentile

    real_files = sorted((shared_thermal / "real_noisy" / "dls_nuc").glob("*.png"))
    clean_files = sorted((shared_thermal / "clean" / "roadscene").glob("*.png"))[::40][:5]
    if not real_files or not clean_files:
        missing_data("real_noisy/dls_nuc or clean/roadscene missing")
    real = np.array([(wavelet_entropy(im), wdsi(im)) for im in (cv2.imread(str(f), 0) for f in real_files)])
    for tm in (fieldscale, percentile):
        sim = []
        for i, f in enumerate(clean_files):
            u8 = cv2.imread(str(f), 0).astype(np.float64)
            a, b = np.percentile(u8, [1, 99])
            raw = np.round(celsius_to_raw(20.0 + 8.0 * (u8 - a) / max(b - a, 1.0))).astype(np.uint16)
            out = tm(SimulatedCamera("indoor_severe", *raw.shape, seed=i).apply(raw, 0.0))
            sim.append((wavelet_entropy(out), wdsi(out)))
        med = np.median(np.array(sim), axis=0)
        assert real[:, 0].min() <= med[0] <= real[:, 0].max()
        assert real[:, 1].min() <= med[1] <= real[:, 1].max()
        # and clearly noisier than the clean input
        assert med[1] > 0.35
