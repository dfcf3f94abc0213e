"""tidy.defects (the dead/hot pixel fill after the network) and tidy.line_offsets (narrow column and
row offsets): what they remove, what of the scene they keep, and how the Denoiser takes them."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import smooth_thermal_image
from tidy.defects import BlobFilterConfig, fill_blobs
from tidy.errors import TidyError
from tidy.line_offsets import LineOffsetConfig, line_profile, remove_line_offsets


def _with_defects(img: np.ndarray, seed: int = 0):
    rng = np.random.default_rng(seed)
    out = img.astype(np.float32).copy()
    h, w = img.shape
    where = []
    for k in range(30):
        y, x = int(rng.integers(8, h - 8)), int(rng.integers(8, w - 8))
        v = 255.0 if k % 2 else 0.0  # hot, dead
        out[y, x] = v
        if k % 3 == 0:  # a pair
            out[y, x + 1] = v
        where.append((y, x))
    return out, where


def test_dead_and_hot_pixels_are_filled_and_the_scene_kept():
    img = smooth_thermal_image()
    bad, where = _with_defects(img)
    filled, mask = fill_blobs(bad)
    err = np.abs(filled - img.astype(np.float32))
    assert max(err[y, x] for y, x in where) < 3.0  # back to the scene around them
    assert not mask[np.abs(bad - img) == 0].any() or mask.mean() < 0.01
    # the scene alone: a 3x3 warm spot and a one-pixel line survive
    scene = img.astype(np.float32).copy()
    scene[100:103, 50:53] += 60.0
    scene[30, 20:200] += 60.0
    out, m = fill_blobs(scene)
    assert np.abs(out - scene).max() < 1e-4 and not m.any()


def test_a_median_filter_would_not_pass_the_scene_test():
    """The simplest alternative, a 3x3 median everywhere, removes the defects and the line too."""
    import cv2

    scene = smooth_thermal_image().copy()
    scene[30, 20:200] = 250
    med = cv2.medianBlur(scene, 3)
    assert np.abs(med[30, 20:200].astype(int) - 250).max() > 100
    out, _ = fill_blobs(scene.astype(np.float32))
    assert np.abs(out[30, 20:200] - 250).max() < 1e-4


def test_blob_filter_config_errors():
    with pytest.raises(TidyError, match="size"):
        BlobFilterConfig(size=1)
    with pytest.raises(TidyError, match=r"\[H, W\]"):
        fill_blobs(np.zeros((2, 8, 8), np.float32))


def _column_pattern(w: int, lo: float, hi: float, seed: int = 1) -> np.ndarray:
    from scipy.ndimage import gaussian_filter1d

    n = np.random.default_rng(seed).standard_normal(w)
    b = gaussian_filter1d(n, lo / 2.0, mode="wrap") - gaussian_filter1d(n, hi / 2.0, mode="wrap")
    return (4.0 * b / b.std()).astype(np.float32)


def test_narrow_column_offsets_are_removed_and_shading_kept():
    img = smooth_thermal_image().astype(np.float32)
    p = _column_pattern(img.shape[1], 2, 8)
    out = remove_line_offsets(img + p[None, :], LineOffsetConfig(scale=8.0, rows=False))
    left = (out - img).mean(axis=0)
    assert np.dot(left, p) / np.dot(p, p) < 0.1  # under a tenth of the pattern left
    ramp = np.tile(np.linspace(0, 80, img.shape[1], dtype=np.float32), (img.shape[0], 1))
    assert np.abs(line_profile(ramp, 8.0)).max() < 0.5  # a smooth gradient is no offset


def test_denoiser_takes_the_filters(tmp_path):
    import torch

    from tidy.denoiser import Denoiser

    class Identity(torch.nn.Module):
        in_channels = 1

        def forward(self, x):
            return x

    img = smooth_thermal_image()
    bad = np.clip(_with_defects(img)[0], 0, 255).astype(np.uint8)
    plain = Denoiser(Identity())(bad)
    assert np.array_equal(plain, bad)  # off by default on a bare model
    filled = Denoiser(Identity(), blob_filter=True)(bad)
    assert np.abs(filled.astype(int) - img.astype(int)).max() < 4
    assert np.array_equal(Denoiser(Identity(), blob_filter={"size": 3})(bad), filled)
    p = _column_pattern(img.shape[1], 2, 8)
    striped = np.clip(np.rint(img + p[None, :]), 0, 255).astype(np.uint8)
    for where in (True, False):  # before the network or after it: the identity network cannot tell
        out = Denoiser(Identity(), line_filter={"before": where, "scale": 8.0, "rows": False})(striped)
        left = (out.astype(np.float64) - img).mean(axis=0)
        assert np.dot(left, p) / np.dot(p, p) < 0.15
    with pytest.raises(TidyError, match="blob_filter"):
        Denoiser(Identity(), blob_filter="yes")
    with pytest.raises(TidyError, match="line_filter"):
        Denoiser(Identity(), line_filter=3)
    with pytest.raises(TidyError, match=r"blob_filter has no field\(s\) \['sise'\]; valid: floor, k, local_k, ring, size"):
        Denoiser(Identity(), blob_filter={"sise": 3})
