"""PSNR, SSIM, Wavelet Entropy and WDSI on numpy images: known answers, monotonicity, edge cases."""

from __future__ import annotations

import math

import numpy as np
import pytest
import pywt
import torch
from skimage.metrics import structural_similarity

from tidy.errors import TidyError
from tidy.metrics import (
    haar_wavedec2,
    measure,
    min_size_for_levels,
    psnr,
    ssim,
    wavelet_entropy,
    wdsi,
)
from tidy.wavelets import wavedec2

SIGMAS = [0, 2, 5, 10, 20, 40]  # Gaussian noise on the 0..255 scale
AMPLITUDES = [0, 1, 2, 4, 8, 16]  # column/row stripe std on the 0..255 scale


def _u8(x: np.ndarray) -> np.ndarray:
    return np.clip(np.round(x), 0, 255).astype(np.uint8)


def _noisy(img: np.ndarray, sigma: float, seed: int = 1234) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return _u8(img.astype(np.float64) + rng.normal(0.0, sigma, img.shape))


def _column_striped(img: np.ndarray, amp: float, seed: int = 1234) -> np.ndarray:
    cols = np.random.default_rng(seed).normal(0.0, 1.0, img.shape[1])
    return _u8(img.astype(np.float64) + amp * cols[None, :])


def _row_striped(img: np.ndarray, amp: float, seed: int = 1234) -> np.ndarray:
    rows = np.random.default_rng(seed).normal(0.0, 1.0, img.shape[0])
    return _u8(img.astype(np.float64) + amp * rows[:, None])


# ------------------------------------------------------------------------------------ transform


@pytest.mark.parametrize("shape", [(64, 64), (37, 50), (33, 17)])
@pytest.mark.parametrize("levels", [1, 2, 3])
def test_numpy_haar_matches_tidy_wavelets_and_pywt(shape, levels, rng):
    x = rng.random(shape)
    cA, ours = haar_wavedec2(x, levels)
    tA, theirs = wavedec2(torch.from_numpy(x), levels)
    ref = pywt.wavedec2(x, "haar", level=levels)
    assert np.abs(cA - tA.numpy()).max() < 1e-12
    assert np.abs(cA - ref[0]).max() < 1e-12
    for o, t, r in zip(ours, theirs, ref[1:]):
        for ob, tb, rb in zip(o, t, r):
            assert ob.shape == rb.shape
            assert np.abs(ob - tb.numpy()).max() < 1e-12
            assert np.abs(ob - rb).max() < 1e-12


# ----------------------------------------------------------------------------------------- PSNR


@pytest.mark.parametrize("dtype,peak", [(np.uint8, 255.0), (np.uint16, 65535.0), (np.float64, 1.0)])
def test_psnr_of_known_mse(dtype, peak, rng):
    # +d or -d on every pixel (kept inside the dtype's range): MSE = d^2 exactly
    d = 3 if dtype != np.float64 else 0.01
    ref = (0.1 * peak + rng.random((40, 50)) * 0.5 * peak).astype(dtype)
    sign = np.where(rng.random(ref.shape) < 0.5, 1, -1)
    x = (ref.astype(np.float64) + d * sign).astype(dtype)
    expected = 10 * math.log10(peak**2 / d**2)
    assert psnr(x, ref) == pytest.approx(expected, abs=1e-9)
    assert psnr(x, ref, data_range=2 * peak) == pytest.approx(expected + 20 * math.log10(2), abs=1e-9)


def test_psnr_values_and_identical_images():
    ref = np.zeros((16, 16), np.uint8)
    x = np.full((16, 16), 10, np.uint8)
    assert psnr(x, ref) == pytest.approx(28.1308036, abs=1e-6)  # 20 log10(255/10)
    assert math.isinf(psnr(ref, ref))
    with pytest.raises(TidyError, match="does not match"):
        psnr(x, np.zeros((16, 17), np.uint8))


# ----------------------------------------------------------------------------------------- SSIM


@pytest.mark.parametrize("dtype,peak", [(np.uint8, 255), (np.uint16, 65535), (np.float64, 1.0)])
@pytest.mark.parametrize("shape", [(64, 80), (11, 11), (37, 50)])
def test_ssim_matches_skimage(dtype, peak, shape, rng):
    ref = (rng.random(shape) * peak).astype(dtype)
    x = np.clip(ref + rng.normal(0, 0.1 * peak, shape), 0, peak).astype(dtype)
    ours = ssim(x, ref)
    theirs = structural_similarity(x, ref, data_range=peak, gaussian_weights=True, sigma=1.5,
                                   use_sample_covariance=False)
    assert abs(ours - theirs) < 1e-4
    assert ssim(ref, ref) == pytest.approx(1.0, abs=1e-12)


def test_ssim_matches_skimage_on_real_image(real_clean_image):
    noisy = _noisy(real_clean_image, 10)
    ours = ssim(noisy, real_clean_image)
    theirs = structural_similarity(noisy, real_clean_image, data_range=255, gaussian_weights=True,
                                   sigma=1.5, use_sample_covariance=False)
    assert abs(ours - theirs) < 1e-4
    assert 0.3 < ours < 0.9


def test_ssim_too_small():
    with pytest.raises(TidyError, match="too small for SSIM"):
        ssim(np.zeros((10, 40)), np.zeros((10, 40)))


# ------------------------------------------------------------------------------ Wavelet Entropy


@pytest.mark.parametrize("fixture", ["real_clean_image", "synthetic_image"])
def test_we_rises_monotonically_with_gaussian_sigma(fixture, request):
    img = request.getfixturevalue(fixture)
    we = [wavelet_entropy(_noisy(img, s)) for s in SIGMAS]
    assert all(b > a for a, b in zip(we, we[1:])), we
    assert we[-1] > 0.99
    assert we[-1] - we[0] > 0.05


def test_we_of_white_noise_is_near_one(rng):
    assert wavelet_entropy(rng.normal(size=(512, 640))) > 0.9999
    assert wavelet_entropy(_u8(128 + 30 * rng.normal(size=(256, 256)))) > 0.999


def test_we_known_distribution():
    """Level-1 bands with L1 masses 1:2:1 give WE = H(1/4, 1/2, 1/4) / log 3."""
    r = np.random.default_rng(7)
    sign = lambda: np.where(r.random((32, 32)) < 0.5, -1.0, 1.0)  # noqa: E731
    img = pywt.idwt2((np.zeros((32, 32)), (1.0 * sign(), 2.0 * sign(), 1.0 * sign())), "haar")
    expected = -(0.25 * math.log(0.25) * 2 + 0.5 * math.log(0.5)) / math.log(3)
    assert wavelet_entropy(img, levels=1) == pytest.approx(expected, abs=1e-12)
    assert wavelet_entropy(img, levels=1, gamma=2.0) == pytest.approx(expected**2, abs=1e-12)


def test_we_gamma_is_a_power(synthetic_image):
    base = wavelet_entropy(synthetic_image)
    assert wavelet_entropy(synthetic_image, gamma=3.0) == pytest.approx(base**3, rel=1e-12)
    assert 0.7 < base < 0.9  # smooth synthetic frame: clearly below the white-noise value


# ----------------------------------------------------------------------------------------- WDSI


@pytest.mark.parametrize("fixture", ["real_clean_image", "synthetic_image"])
def test_wdsi_rises_monotonically_with_column_stripe_amplitude(fixture, request):
    img = request.getfixturevalue(fixture)
    values = [wdsi(_column_striped(img, a)) for a in AMPLITUDES]
    assert all(b > a for a, b in zip(values, values[1:])), values
    assert values[-1] - values[0] > 0.25


@pytest.mark.parametrize("fixture", ["real_clean_image", "synthetic_image"])
def test_wdsi_rises_monotonically_with_row_stripe_amplitude(fixture, request):
    img = request.getfixturevalue(fixture)
    values = [wdsi(_row_striped(img, a)) for a in AMPLITUDES]
    assert all(b > a for a, b in zip(values, values[1:])), values
    assert values[-1] - values[0] > 0.2


def test_wdsi_known_answers(rng):
    """Pure column stripes: cH = 0 and cV constant down each column -> 0.5 per level; rows
    likewise; both together -> 1; white noise -> about (1/sqrt(h_j) + 1/sqrt(w_j)) / 2."""
    flat = np.zeros((64, 96))
    cols, rows = rng.normal(size=96), rng.normal(size=64)
    assert wdsi(flat + cols[None, :]) == pytest.approx(0.5, abs=1e-12)
    assert wdsi(flat + rows[:, None]) == pytest.approx(0.5, abs=1e-12)
    assert wdsi(flat + rows[:, None] + cols[None, :]) == pytest.approx(1.0, abs=1e-12)
    noise = rng.normal(size=(512, 640))
    expected = np.mean([0.5 * (1 / math.sqrt(512 / 2**j) + 1 / math.sqrt(640 / 2**j)) for j in (1, 2, 3)])
    assert wdsi(noise) == pytest.approx(expected, rel=0.15)


def test_wdsi_separates_row_and_column_stripes():
    """Column stripes must show in the cV (column-mean) term, row stripes in the cH (row-mean) term:
    stripes of one orientation leave the other term at its noise-only value."""
    r = np.random.default_rng(3)
    noise = r.normal(size=(256, 256))
    base = wdsi(noise, levels=1)
    cols = wdsi(noise + 3 * r.normal(size=256)[None, :], levels=1)
    rows = wdsi(noise + 3 * r.normal(size=256)[:, None], levels=1)
    # each orientation alone moves WDSI from ~0.09 to ~0.5 (one of the two ratios goes to ~1)
    assert base < 0.12
    assert 0.45 < cols < 0.55
    assert 0.45 < rows < 0.55


# ----------------------------------------------------------------------------- inputs and edges


def test_scale_invariance_across_dtypes(synthetic_image):
    u8 = synthetic_image
    u16 = u8.astype(np.uint16) * 257
    f = u8.astype(np.float32) / 255.0
    for fn in (wavelet_entropy, wdsi):
        ref = fn(u8)
        assert fn(u16) == pytest.approx(ref, abs=1e-12)
        assert fn(f) == pytest.approx(ref, abs=1e-6)


@pytest.mark.parametrize("img", [np.full((64, 64), 7, np.uint8), np.full((64, 64), 40000, np.uint16),
                                 np.full((64, 64), 0.3), np.zeros((64, 64), np.float32)])
def test_flat_images_give_zero_not_nan(img):
    assert wavelet_entropy(img) == 0.0
    assert wdsi(img) == 0.0
    assert measure(img).we == 0.0


def test_tiny_images_raise_clear_error():
    assert min_size_for_levels(3) == 16
    wdsi(np.random.default_rng(0).random((16, 16)), levels=3)  # the smallest accepted size
    for fn in (wavelet_entropy, wdsi):
        with pytest.raises(TidyError, match=r"15x40 is too small for 3 wavelet levels \(need at least 16x16\)"):
            fn(np.zeros((15, 40)), levels=3)
        with pytest.raises(TidyError, match="levels must be an integer >= 1"):
            fn(np.zeros((64, 64)), levels=0)


def test_bad_inputs_raise():
    with pytest.raises(TidyError, match=r"expected a 2-D \[H, W\] image, got shape \(32, 32, 3\)"):
        wavelet_entropy(np.zeros((32, 32, 3)))
    bad = np.zeros((32, 32))
    bad[3, 3] = np.nan
    with pytest.raises(TidyError, match="NaN"):
        wdsi(bad)


def test_measure_collects_everything(real_clean_image):
    noisy = _noisy(real_clean_image, 5)
    m = measure(noisy, real_clean_image)
    assert m.we == wavelet_entropy(noisy)
    assert m.wdsi == wdsi(noisy)
    assert m.psnr == psnr(noisy, real_clean_image)
    assert m.ssim == ssim(noisy, real_clean_image)
    assert 33.0 < m.psnr < 35.5  # sigma 5 on 0..255 is ~34.2 dB before clipping/rounding
    assert measure(noisy).psnr is None
