"""tidy.noise.heldout: the held-out (never trained on) noise families for the quality benchmark."""

from __future__ import annotations

import numpy as np
import pytest

from tidy.noise.heldout import FAMILIES, heldout_noisy, heldout_pair


def _scene(h: int = 64, w: int = 80) -> np.ndarray:
    """Smooth gradients plus a warm rectangle and a cool disc, like a small thermal frame."""
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    img = 40.0 + 150.0 * xx / w + 30.0 * yy / h
    img[h // 6 : h // 6 + h // 4, w // 5 : w // 5 + w // 4] += 50.0
    img[(yy - 0.7 * h) ** 2 + (xx - 0.7 * w) ** 2 < (0.15 * h) ** 2] -= 30.0
    return np.clip(img, 0, 255).astype(np.uint8)


def _psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = float(np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2))
    return 10.0 * np.log10(255.0**2 / max(mse, 1e-12))


def test_families():
    assert FAMILIES == ("readout", "lowcontrast")


@pytest.mark.parametrize("family", FAMILIES)
def test_dtype_shape_and_determinism(family):
    img = _scene()
    noisy = heldout_noisy(img, family, "frame_0001.png")
    assert noisy.dtype == np.uint8 and noisy.shape == img.shape
    assert np.array_equal(noisy, heldout_noisy(img, family, "frame_0001.png"))
    assert not np.array_equal(noisy, heldout_noisy(img, family, "frame_0002.png"))
    assert np.array_equal(heldout_noisy(img, family, 7), heldout_noisy(img, family, 7))
    assert not np.array_equal(heldout_noisy(img, family, 7), heldout_noisy(img, family, 8))
    target, noisy2 = heldout_pair(img, family, "frame_0001.png")
    assert np.array_equal(noisy2, noisy)
    assert target.dtype == np.uint8 and target.shape == img.shape
    # odd shape and a flat image work too
    odd = heldout_noisy(_scene(33, 47), family, 3)
    assert odd.shape == (33, 47) and odd.dtype == np.uint8
    flat = heldout_noisy(np.full((16, 20), 120, np.uint8), family, 3)
    assert flat.shape == (16, 20) and flat.std() > 0


def test_families_differ_for_the_same_seed():
    img = _scene()
    assert not np.array_equal(heldout_noisy(img, "readout", 1), heldout_noisy(img, "lowcontrast", 1))


def test_input_not_modified_and_readout_target_is_input():
    img = _scene()
    before = img.copy()
    target, _ = heldout_pair(img, "readout", 5)
    heldout_pair(img, "lowcontrast", 5)
    assert np.array_equal(img, before)
    assert np.array_equal(target, img)


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros((8, 8, 3), np.uint8),
        np.zeros(64, np.uint8),
        np.zeros((16, 16), np.float32),
        np.zeros((16, 16), np.uint16),
    ],
)
def test_bad_input_raises(bad):
    with pytest.raises(ValueError):
        heldout_noisy(bad, "readout", 0)


def test_unknown_family_raises():
    with pytest.raises(ValueError, match="unknown held-out noise family"):
        heldout_pair(_scene(), "gaussian", 0)


def test_readout_has_column_structure_and_expected_amplitude():
    img = _scene()
    grey = float(np.percentile(img, 99.5) - np.percentile(img, 0.5))
    ratios, amps = [], []
    for seed in range(8):
        d = heldout_noisy(img, "readout", seed).astype(np.float64) - img
        ratios.append(d.mean(axis=0).std() / d.mean(axis=1).std())
        amps.append(d.std() / grey)
    assert min(ratios) > 2.0, ratios
    assert np.median(ratios) > 3.0, ratios
    assert 0.04 < np.mean(amps) < 0.16, amps
    assert min(amps) > 0.03 and max(amps) < 0.25, amps


def test_lowcontrast_is_harder_than_readout():
    img = _scene()
    seeds = range(8)
    p_read = [_psnr(*heldout_pair(img, "readout", s)) for s in seeds]
    p_low = [_psnr(*heldout_pair(img, "lowcontrast", s)) for s in seeds]
    assert np.mean(p_low) < np.mean(p_read) - 5.0, (p_low, p_read)
    assert np.median(p_low) < np.median(p_read)
    # the AGC stretches the noisy frame to (nearly) the full 8-bit range
    for s in seeds:
        _, noisy = heldout_pair(img, "lowcontrast", s)
        assert np.percentile(noisy, 99) - np.percentile(noisy, 1) > 200
