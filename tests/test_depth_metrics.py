"""Depth metrics (MS2/ViViD protocol) with known answers: exact, scaled, median-scaled, masked, filled."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.errors import HarnessError
from harness.eval.depth import (
    DepthAccumulator,
    default_max_depth,
    depth_metrics,
    fill_holes,
)


@pytest.fixture
def gt(rng):
    return rng.uniform(0.5, 9.0, size=(24, 32)).astype(np.float32)


def test_perfect_prediction(gt):
    m = depth_metrics(gt.copy(), gt, max_depth=10.0)
    assert m.abs_rel == 0.0 and m.sq_rel == 0.0 and m.rmse == 0.0 and m.rmse_log == 0.0
    assert m.a1 == m.a2 == m.a3 == 1.0
    assert m.density == 1.0 and m.n_pixels == gt.size and m.scale == 1.0


def test_ten_percent_too_far(gt):
    g = gt.astype(np.float64)
    m = depth_metrics(1.1 * gt, gt, max_depth=100.0)
    assert m.abs_rel == pytest.approx(0.1, abs=1e-6)
    assert m.sq_rel == pytest.approx(np.mean(0.01 * g), rel=1e-5)
    assert m.rmse == pytest.approx(0.1 * np.sqrt(np.mean(g**2)), rel=1e-5)
    assert m.rmse_log == pytest.approx(math.log(1.1), rel=1e-5)
    assert m.a1 == 1.0  # 1.1 < 1.25


def test_delta_thresholds(gt):
    m = depth_metrics(1.3 * gt, gt, max_depth=100.0)  # 1.25 < 1.3 < 1.5625
    assert (m.a1, m.a2, m.a3) == (0.0, 1.0, 1.0)
    m = depth_metrics(gt / 1.7, gt, max_depth=100.0)  # 1.5625 < 1.7 < 1.953
    assert (m.a1, m.a2, m.a3) == (0.0, 0.0, 1.0)


def test_median_scaling_undoes_a_global_scale(gt):
    m = depth_metrics(0.37 * gt, gt, max_depth=10.0, median_scaling=True)
    assert m.abs_rel == pytest.approx(0.0, abs=1e-6) and m.a1 == 1.0
    assert m.scale == pytest.approx(1 / 0.37, rel=1e-5)
    # without it, a relative prediction scores badly
    assert depth_metrics(0.37 * gt, gt, max_depth=10.0).abs_rel == pytest.approx(0.63, abs=1e-5)


def test_ground_truth_mask_and_cap():
    gt = np.array([[0.0, 1e-4, 2.0, 12.0]], np.float32)  # invalid, below min, valid, beyond the 10 m cap
    pred = np.array([[5.0, 5.0, 2.2, 1.0]], np.float32)
    m = depth_metrics(pred, gt, max_depth=10.0)
    assert m.n_pixels == 1 and m.abs_rel == pytest.approx(0.1, abs=1e-6)


def test_predictions_are_clamped_to_the_cap():
    gt = np.full((2, 2), 8.0, np.float32)
    m = depth_metrics(np.full((2, 2), 1000.0, np.float32), gt, max_depth=10.0)
    assert m.abs_rel == pytest.approx(0.25)  # 1000 -> 10


def test_holes_masked_with_density():
    gt = np.full((4, 5), 2.0, np.float32)
    pred = gt.copy()
    pred[:, :2] = 0.0  # stereo holes
    pred[0, 4] = np.nan
    m = depth_metrics(pred, gt, max_depth=10.0)
    assert m.abs_rel == 0.0 and m.n_pixels == 11
    assert m.density == pytest.approx(11 / 20)


def test_holes_filled_with_background():
    row = np.array([[0.0, 2.0, 0.0, 0.0, 5.0, 0.0], [0, 0, 0, 0, 0, 0]], np.float64)
    f = fill_holes(row, fill_value=80.0)
    np.testing.assert_array_equal(f[0], [2, 2, 5, 5, 5, 5])
    np.testing.assert_array_equal(f[1], [80] * 6)
    gt = np.full((1, 6), 4.0, np.float32)
    m = depth_metrics(np.array([[0.0, 4.0, 0.0, 0.0, 4.0, 0.0]]), gt, max_depth=10.0, holes="fill")
    assert m.n_pixels == 6 and m.abs_rel == 0.0 and m.density == pytest.approx(2 / 6)


def test_fill_does_not_reward_sparse_output():
    gt = np.tile(np.linspace(1.0, 5.0, 40, dtype=np.float32), (8, 1))
    sparse = np.zeros_like(gt)
    sparse[:, ::10] = gt[:, ::10]  # exact where present, 10 % dense
    assert depth_metrics(sparse, gt, max_depth=10.0).abs_rel == 0.0
    assert depth_metrics(sparse, gt, max_depth=10.0, holes="fill").abs_rel > 0.1


def test_nothing_to_evaluate_gives_nan():
    gt = np.zeros((3, 3), np.float32)
    m = depth_metrics(np.ones((3, 3)), gt, max_depth=10.0)
    assert m.n_pixels == 0 and math.isnan(m.abs_rel) and math.isnan(m.density)
    m = depth_metrics(np.zeros((3, 3)), np.ones((3, 3)), max_depth=10.0)
    assert m.n_pixels == 0 and m.density == 0.0


def test_average_over_images_not_pixels():
    acc = DepthAccumulator()
    acc.add(depth_metrics(np.full((2, 2), 1.1), np.ones((2, 2)), max_depth=10.0))  # 4 px, AbsRel 0.1
    acc.add(depth_metrics(np.full((10, 10), 1.3), np.ones((10, 10)), max_depth=10.0))  # 100 px, AbsRel 0.3
    acc.add(depth_metrics(np.zeros((3, 3)), np.ones((3, 3)), max_depth=10.0))  # all holes: density 0, skipped
    r = acc.result()
    assert r.abs_rel == pytest.approx(0.2)  # pixel pooling would give 0.292
    assert acc.n_skipped == 1 and r.density == pytest.approx(2 / 3)
    assert r.a1 == pytest.approx(0.5)


def test_bad_input_raises():
    with pytest.raises(HarnessError, match=r"prediction is 3x2 but ground truth is 2x2"):
        depth_metrics(np.ones((2, 3)), np.ones((2, 2)), max_depth=10.0)
    with pytest.raises(HarnessError, match=r"\[H, W\]"):
        depth_metrics(np.ones((1, 2, 2)), np.ones((1, 2, 2)), max_depth=10.0)
    with pytest.raises(HarnessError, match="holes must be one of mask, fill"):
        depth_metrics(np.ones((2, 2)), np.ones((2, 2)), max_depth=10.0, holes="zero")
    with pytest.raises(HarnessError, match="max_depth > min_depth"):
        depth_metrics(np.ones((2, 2)), np.ones((2, 2)), max_depth=0.0)


def test_dataset_caps():
    assert default_max_depth("ms2") == 80.0
    assert default_max_depth("synthetic", "corridor_circle") == 10.0
    assert default_max_depth("vivid", "indoor_robust_dark") == 10.0
    assert default_max_depth("vivid", "outdoor_robust_day1") == 80.0
    assert default_max_depth("somewhere_new") == 80.0
