"""The independent camera noise family (tidy.noise.independent) and its synthetic wiring.

Small frames and few calls keep the file fast.
"""

from __future__ import annotations

import numpy as np
import pytest

from harness.errors import HarnessError
from tidy.errors import TidyError
from tidy.noise.independent import INDEP_PRESETS, IndepCameraConfig, IndependentCamera

H, W = 48, 160


def _clean(seed: int = 0, h: int = H, w: int = W) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return (3000 + rng.integers(0, 300, (h, w))).astype(np.uint16)


def _colmeans(cam: IndependentCamera, clean: np.ndarray, t: float) -> np.ndarray:
    return (cam.apply(clean, t).astype(np.float64) - clean).mean(axis=0)


def _corr(a, b) -> float:
    return float(np.corrcoef(a, b)[0, 1])


def test_presets_and_config_by_name():
    assert set(INDEP_PRESETS) == {"indep_v1", "indep_v1_nuc"}
    assert INDEP_PRESETS["indep_v1"].nuc_times_s == ()
    assert INDEP_PRESETS["indep_v1_nuc"].nuc_times_s == (4.0, 8.0)
    c = INDEP_PRESETS["indep_v1"]
    assert 15 <= c.col_offset_std <= 25 and 5 <= c.temporal_std <= 8
    cam = IndependentCamera(H, W, seed=1, config="indep_v1_nuc")
    assert cam.config is INDEP_PRESETS["indep_v1_nuc"]
    with pytest.raises(TidyError, match="unknown preset 'nope'"):
        IndependentCamera(H, W, config="nope")
    with pytest.raises(TidyError, match="nuc_times_s"):
        IndepCameraConfig(nuc_times_s=(5.0, 4.0))
    with pytest.raises(TidyError, match="fpa_knots_s"):
        IndepCameraConfig(fpa_knots_s=(0.0, 1.0), fpa_knots_k=(0.0,))


def test_deterministic_in_seed_and_calls():
    clean = _clean()
    times = (1.0, 1.033, 1.5, 3.0)
    a = IndependentCamera(H, W, seed=7)
    b = IndependentCamera(H, W, seed=7)
    other = IndependentCamera(H, W, seed=8)
    for t in times:
        ya, yb, yo = a.apply(clean, t), b.apply(clean, t), other.apply(clean, t)
        np.testing.assert_array_equal(ya, yb)
        assert not np.array_equal(ya, yo)
    assert abs(_corr(a.column_offsets, other.column_offsets)) < 0.5
    assert not np.array_equal(a.dead_mask | a.hot_mask, other.dead_mask | other.hot_mask)


def test_output_shape_dtype_and_input_checks():
    cam = IndependentCamera(H, W, seed=0)
    y = cam.apply(_clean(), 1.0)
    assert y.shape == (H, W) and y.dtype == np.uint16
    for bad in (np.zeros((H, W + 1), np.uint16), np.zeros((H, W), np.float32), [[0] * W] * H):
        with pytest.raises(TidyError, match=r"needs a uint16 \[48, 160\] frame") as ei:
            cam.apply(bad, 2.0)
        assert "\n" not in str(ei.value)
    with pytest.raises(TidyError, match="backwards"):
        cam.apply(_clean(), 0.5)
    cam.apply(_clean(), 1.0)  # equal times are fine


def test_values_stay_in_range_without_wraparound():
    cam = IndependentCamera(H, W, seed=0)
    lo = cam.apply(np.zeros((H, W), np.uint16), 1.0)
    hi = cam.apply(np.full((H, W), 65535, np.uint16), 1.1)
    assert lo.dtype == hi.dtype == np.uint16
    assert np.median(lo) < 100 and (lo == 0).mean() > 0.2  # clipped at 0, not wrapped to ~65535
    assert hi[~cam.dead_mask].min() > 50000 and (hi == 65535).mean() > 0.2  # (gain errors act on 62535 counts above ref)
    cam14 = IndependentCamera(H, W, seed=0, config=IndepCameraConfig(adc_max_counts=16383))
    assert cam14.apply(np.full((H, W), 20000, np.uint16), 1.0).max() == 16383


def test_column_pattern_static_between_nucs_and_jumps_at_one():
    clean = _clean(1)
    cam = IndependentCamera(H, W, seed=0, config=IndepCameraConfig(nuc_times_s=(2.0,)))
    early, late, after, much_later = (_colmeans(cam, clean, t) for t in (0.2, 1.9, 2.1, 3.9))
    assert cam.nucs_done == 1
    within = min(_corr(early, late), _corr(after, much_later))
    across = _corr(late, after)
    assert within > 0.9
    assert across < 0.85 and across < within - 0.15
    # the column stripes are strong: comparable to a severe indoor camera
    assert late.std() > 15


def _quiet(**kw) -> IndepCameraConfig:
    """No temporal noise, gain errors or defects: noisy - clean = b(t) + s(t) * O (+ rounding)."""
    return IndepCameraConfig(temporal_std=0.0, row_flicker_std=0.0, flicker_global_std=0.0, flicker_col_std=0.0,
                             pixel_gain_std=0.0, col_gain_std=0.0, vignette_gain=0.0, defect_fraction=0.0, **kw)  # fmt: skip


def _law(c: IndepCameraConfig, t: float, t_nuc: float) -> tuple[float, float]:
    """The documented drift law, written out again: (global offset b, pattern scale s)."""

    def T(x):
        return np.interp(x, c.fpa_knots_s, c.fpa_knots_k) + c.fpa_sine_amp_k * np.sin(
            2 * np.pi * x / c.fpa_sine_period_s + c.fpa_sine_phase_rad)

    d = T(t) - T(t_nuc)
    return c.drift_global_counts_per_k * d, max(0.0, 1.0 + c.drift_pattern_per_k * d)


def test_drift_follows_the_documented_law():
    cfg = _quiet(nuc_times_s=(4.0,))
    cam = IndependentCamera(H, W, seed=5, config=cfg)
    clean = np.full((H, W), int(cfg.gain_ref_counts), np.uint16)
    seen = {}
    for t, t_nuc in ((1.0, 0.0), (3.0, 0.0), (5.5, 4.0), (9.0, 4.0)):
        y = cam.apply(clean, t).astype(np.float64) - clean
        O = cam.offset_pattern  # the pattern in force at t (the NUC at 4 s re-drew part of it)
        b, s = _law(cfg, t, t_nuc)
        assert b == pytest.approx(cam.global_offset(t)) and s == pytest.approx(cam.pattern_scale(t))
        assert y.mean() == pytest.approx(b, abs=0.05)  # O has mean 0; rounding averages out
        slope = float(((y - y.mean()) * O).sum() / (O * O).sum())
        assert slope == pytest.approx(s, rel=1e-3)
        assert np.abs(y - b - s * O).max() <= 0.5 + 1e-3
        seen[t] = b
    assert seen[3.0] != pytest.approx(seen[1.0], abs=1.0)  # the ramp moves the offset ...
    assert abs(_law(cfg, 4.0, 4.0)[0]) < 1e-9  # ... and a NUC re-references it to 0
    assert cam.nucs_done == 1


def test_defects_are_clustered_and_stuck():
    cfg = IndepCameraConfig(defect_fraction=5e-3)
    cam = IndependentCamera(64, 64, seed=2, config=cfg)
    bad = cam.dead_mask | cam.hot_mask
    assert not (cam.dead_mask & cam.hot_mask).any()
    assert 0.5 * 5e-3 * 64 * 64 <= bad.sum() <= 2 * 5e-3 * 64 * 64
    # clustered: many defect pixels have a defect 8-neighbour
    pad = np.pad(bad, 1)
    nb = sum(np.roll(np.roll(pad, dy, 0), dx, 1) for dy in (-1, 0, 1) for dx in (-1, 0, 1) if dy or dx)[1:-1, 1:-1]
    assert (nb[bad] > 0).mean() > 0.3
    a = cam.apply(_clean(0, 64, 64), 1.0)
    b = cam.apply(_clean(1, 64, 64), 2.0)
    np.testing.assert_array_equal(a[cam.dead_mask], b[cam.dead_mask])


# -- SyntheticSequence wiring -----------------------------------------------------------------------


def test_synthetic_sequence_with_indep_noise():
    from harness.datasets.synthetic.sequence import SyntheticSequence

    kw = dict(scene="corridor", trajectory="circle", frames=3, width=80, height=64, seed=0)
    noisy = list(SyntheticSequence(noise="indep_v1", stereo=True, **kw).frames())
    ref = list(SyntheticSequence(noise="clean", stereo=True, **kw).frames())
    assert len(noisy) == 3
    for f, g in zip(noisy, ref):
        assert f.image.dtype == np.uint16 and f.image.shape == (64, 80)
        assert not np.array_equal(f.image, f.clean)
        np.testing.assert_array_equal(f.clean, g.clean)  # clean is untouched by the camera
        np.testing.assert_array_equal(f.clean_right, g.clean_right)
    dl = noisy[0].image.astype(float) - noisy[0].clean
    dr = noisy[0].right.astype(float) - noisy[0].clean_right
    assert abs(_corr(dl.mean(0), dr.mean(0))) < 0.6  # left and right cameras have their own pattern


def test_synthetic_noise_errors_list_both_families():
    from harness.datasets.synthetic.sequence import SyntheticConfig

    with pytest.raises(HarnessError) as ei:
        SyntheticConfig(noise="awful")
    msg = str(ei.value)
    assert "indoor_severe" in msg and "indep_v1" in msg and "indep_v1_nuc" in msg and "\n" not in msg
    with pytest.raises(HarnessError, match="pattern_gain applies to tidy.noise presets only"):
        SyntheticConfig(noise="indep_v1", pattern_gain=3.0)
    assert SyntheticConfig(noise="indep_v1_nuc").noise == "indep_v1_nuc"
    assert SyntheticConfig(noise="indoor_severe", pattern_gain=3.0).pattern_gain == 3.0  # tidy presets still scale


def test_synth_command_accepts_indep_noise(tmp_path):
    from harness.cli import main

    rc = main(["synth", "--scene", "room", "--trajectory", "linear", "--frames", "2", "--width", "64", "--height", "48",
               "--noise", "indep_v1", "--format", "vivid", "--out", str(tmp_path), "--no-progress"])  # fmt: skip
    assert rc == 0
    assert len(sorted((tmp_path / "room_linear" / "Thermal").glob("*.png"))) == 2


def test_registry_declares_the_indep_sequences():
    from harness.datasets import load_registry

    seqs = load_registry().datasets["synthetic"].sequences
    assert seqs["corridor_circle_indep"].params == {"scene": "corridor", "trajectory": "circle", "noise": "indep_v1",
                                                    "frames": 300, "seed": 0}  # fmt: skip
    p = seqs["atrium_eight_indep_320"].params
    assert (p["scene"], p["trajectory"], p["noise"], p["frames"], p["seed"], p["width"], p["height"]) == (
        "atrium", "eight", "indep_v1_nuc", 300, 3, 320, 256)
