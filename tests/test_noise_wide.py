"""The wide training family (tidy.noise.wide): deterministic, and as wide as it says."""

from __future__ import annotations

import numpy as np
import pytest

from tidy.errors import TidyError
from tidy.noise.wide import COLUMN_SPECTRA, WideNoiseConfig, column_profile, synth_wide8


def _scene(h=96, w=128) -> np.ndarray:
    yy, xx = np.mgrid[0:h, 0:w]
    return np.clip(110 + 50 * np.sin(xx / 7.0) * np.cos(yy / 11.0) + 0.3 * xx, 0, 255).astype(np.uint8)


def test_same_generator_state_same_pair_and_shapes():
    a = synth_wide8(_scene(), np.random.default_rng([3, 7]))
    b = synth_wide8(_scene(), np.random.default_rng([3, 7]))
    c = synth_wide8(_scene(), np.random.default_rng([3, 8]))
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    assert a[0].dtype == a[1].dtype == np.uint8 and a[1].shape == (96, 128)
    assert not np.array_equal(a[1], c[1])


def test_pattern_strength_spans_faint_to_larger_than_the_scene():
    """Error std over scene std, over 300 draws: some near 1 %, some above the scene itself."""
    ratios, low = [], 0
    for i in range(300):
        clean, noisy = synth_wide8(_scene(), np.random.default_rng(i))
        e = noisy.astype(float) - clean
        ratios.append(e.std() / max(clean.std(), 1.0))
    ratios = np.array(ratios)
    assert np.quantile(ratios, 0.05) < 0.06
    assert np.quantile(ratios, 0.95) > 1.0


def test_column_structure_is_present_in_many_draws():
    """The column means of the error vary far more than the row means in a good share of draws."""
    col_dominant = 0
    for i in range(200):
        clean, noisy = synth_wide8(_scene(), np.random.default_rng(1000 + i))
        e = noisy.astype(float) - clean
        if e.mean(axis=0).std() > 3 * e.mean(axis=1).std():
            col_dominant += 1
    assert col_dominant >= 40


@pytest.mark.parametrize("spectrum", COLUMN_SPECTRA)
def test_column_profiles_are_zero_mean_unit_std(spectrum):
    v = column_profile(640, spectrum, np.random.default_rng(0))
    assert abs(v.mean()) < 1e-9 and abs(v.std() - 1) < 1e-9


def test_low_contrast_pairs_share_one_stretch():
    """With every draw low-contrast, clean and noisy go through one affine map: the clean target
    fills most of the grey range too (not left squeezed) and the pair stays aligned."""
    cfg = WideNoiseConfig(low_contrast_p=1.0, strength=(0.05, 0.05), temporal_sigma=(1 / 255, 1 / 255))
    clean, noisy = synth_wide8(_scene(), np.random.default_rng(0), cfg)
    assert np.percentile(clean, 99) - np.percentile(clean, 1) > 150
    assert np.corrcoef(clean.ravel(), noisy.ravel())[0, 1] > 0.9


def test_bad_input_and_config_are_refused():
    with pytest.raises(TidyError, match="uint8"):
        synth_wide8(np.zeros((8, 8), np.uint16), np.random.default_rng(0))
    with pytest.raises(TidyError, match="strength"):
        WideNoiseConfig(strength=(0.5, 0.1))
    with pytest.raises(TidyError, match="spectrum"):
        column_profile(10, "pink", np.random.default_rng(0))


def test_wide8_is_a_training_kind_and_a_validation_preset():
    from tidy.data import NOISE_KINDS, VALIDATION_PRESETS, benchmark_pair

    assert "wide8" in NOISE_KINDS and {"wide8", "gaussian2"} <= set(VALIDATION_PRESETS)
    a = benchmark_pair(_scene(), "wide8", "f.png")
    b = benchmark_pair(_scene(), "wide8", "f.png")
    np.testing.assert_array_equal(a[1], b[1])


def test_config_overrides_from_plain_data_reach_the_training_stream():
    """``data.wide8`` in a train config (stage 3: ``strength: [0.01, 4.0]``) changes what the stream draws."""
    from tidy.data import PairSource, TrainingPairs
    from tidy.noise.wide import wide_noise_config

    assert wide_noise_config({"strength": [0.5, 4.0]}).strength == (0.5, 4.0)
    with pytest.raises(TidyError, match="unknown wide8 option.*strenght"):
        wide_noise_config({"strenght": [0.1, 1.0]})
    with pytest.raises(TidyError, match="strength"):
        wide_noise_config({"strength": [4.0, 0.5]})

    def error_ratio(wide8):
        ds = TrainingPairs(PairSource([_scene(128, 128)], ["s"]), crop=64, noise_mix={"wide8": 1.0}, wide8=wide8)
        r = []
        for i in range(60):
            clean, noisy, kind = ds.sample(i)
            assert kind == "wide8"
            r.append((noisy.astype(float) - clean).std() / max(clean.std(), 1.0))
        return float(np.median(r))

    faint, strong = error_ratio({"strength": [0.01, 0.02], "temporal_sigma": [0.001, 0.002]}), error_ratio(
        {"strength": [3.0, 4.0], "temporal_sigma": [0.001, 0.002]})
    assert faint < 0.1 and strong > 1.0, (faint, strong)  # faint: quantisation, defects; strong: above the scene


def test_train_config_names_a_bad_wide8_option():
    from tidy.train import TrainConfig

    cfg = TrainConfig()
    cfg.data.wide8 = {"strength": [0.1]}
    with pytest.raises(TidyError, match="data.wide8"):
        cfg.validate()
