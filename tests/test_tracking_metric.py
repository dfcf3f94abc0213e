"""tidy.tracking_metric: the tracking-aware validation score separates a denoiser that removes a fixed
column pattern from one that only smooths it, and the noise-free pair scores about zero."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import smooth_thermal_image
from tidy.classical import destripe, gaussian
from tidy.errors import TidyError
from tidy.tracking_metric import static_pair, static_tracks


def _pair(seed: int):
    import cv2

    rng = np.random.default_rng(seed)
    clean = smooth_thermal_image(seed=seed).astype(np.float32)
    clean += cv2.GaussianBlur(rng.normal(0, 12, clean.shape).astype(np.float32), (0, 0), 1.5)  # corners
    clean = np.clip(clean, 0, 255).astype(np.uint8)
    cols = rng.normal(0, 6, clean.shape[1])[None, :]
    noisy = np.clip(clean + cols + rng.normal(0, 3, clean.shape), 0, 255).astype(np.uint8)
    return clean, noisy


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_static_pattern_pulls_tracks_and_a_destriper_frees_them(seed):
    clean, noisy = _pair(seed)
    f0, f1 = static_pair(clean, noisy)
    none = static_tracks(f0, f1)
    blur = static_tracks(gaussian(f0, 1.5), gaussian(f1, 1.5))
    fixed = static_tracks(destripe(f0), destripe(f1))
    ideal = static_tracks(*static_pair(clean, clean))
    assert none["static_share"] > 0.5 and none["error_px"] > 2.0  # the pattern holds the tracks
    assert blur["error_px"] > 1.5  # a blur keeps the stripes, so the tracks still lag
    assert fixed["error_px"] < 0.4 and fixed["static_share"] < 0.02
    assert ideal["error_px"] < 0.05 and ideal["static_share"] == 0.0
    assert min(none["tracks"], fixed["tracks"], ideal["tracks"]) >= 40


def test_bad_input():
    with pytest.raises(TidyError, match="uint8"):
        static_pair(np.zeros((32, 32), np.float32), np.zeros((32, 32), np.uint8))
    with pytest.raises(TidyError, match="uint8"):
        static_tracks(np.zeros((32, 32), np.uint8), np.zeros((2, 32, 32), np.uint8))
    flat = np.full((64, 64), 100, np.uint8)
    r = static_tracks(flat, flat)
    assert r["tracks"] == 0 and np.isnan(r["static_share"])
