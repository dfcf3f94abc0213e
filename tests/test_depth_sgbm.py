"""stereo-sgbm: the disparity range formula, rectification checks, and depth on stereo pairs of known depth."""

from __future__ import annotations

import numpy as np
import pytest

from harness.core.sequence import CameraModel, StereoExtrinsics
from harness.depth.base import make_estimator
from harness.depth.stereo_sgbm import (
    StereoSGBM,
    StereoSGBMConfig,
    check_rectified,
    disparity_to_depth,
    num_disparities_for,
)
from harness.errors import HarnessError
from harness.eval.depth import depth_metrics

F, B = 100.0, 0.2


def _camera(h, w, f=F):
    return CameraModel(w, h, np.array([[f, 0, w / 2], [0, f, h / 2], [0, 0, 1.0]]))


def _stereo(b=B):
    return StereoExtrinsics(np.eye(3), np.array([-b, 0.0, 0.0]))


@pytest.mark.parametrize(
    "f, b, zmin, expected",
    [
        (420.0, 0.2, 0.8, 112),  # 105 px -> next multiple of 16
        (420.0, 0.2, 1.05, 80),  # exactly 80 px stays 80
        (420.0, 0.2, 0.5, 176),  # 168 -> 176
        (420.0, 0.2, 0.2, 432),  # near objects need many more than a fixed 64
        (100.0, 0.1, 10.0, 16),  # 1 px -> the minimum 16
        (640.0, 0.3, 2.0, 96),  # 96 exactly
    ],
)
def test_num_disparities_formula(f, b, zmin, expected):
    assert num_disparities_for(f, b, zmin) == expected


def test_num_disparities_rejects_nonsense():
    with pytest.raises(HarnessError, match="must be positive"):
        num_disparities_for(420.0, 0.0, 1.0)


def test_disparity_to_depth():
    d = np.array([[10.0, 0.0, -1.0, np.nan, 4.0]], np.float32)
    z = disparity_to_depth(d, F, B)
    np.testing.assert_allclose(z, [[2.0, 0.0, 0.0, 0.0, 5.0]], rtol=1e-6)
    assert z.dtype == np.float32


def test_rectification_checks():
    assert check_rectified(_stereo(0.25)) == pytest.approx(0.25)
    with pytest.raises(HarnessError, match="no stereo calibration"):
        check_rectified(None)
    with pytest.raises(HarnessError, match=r"right camera on \+x"):
        check_rectified(StereoExtrinsics(np.eye(3), np.array([0.2, 0.0, 0.0])))  # right camera on -x
    with pytest.raises(HarnessError, match="horizontal pair"):
        check_rectified(StereoExtrinsics(np.eye(3), np.array([-0.2, 0.15, 0.0])))
    with pytest.raises(HarnessError, match="baseline is zero"):
        check_rectified(StereoExtrinsics(np.eye(3), np.zeros(3)))


def _texture(rng, h, w):
    import cv2

    # Blobby, low-contrast "thermal" texture (smooth noise) plus a gentle gradient.
    t = cv2.GaussianBlur(rng.normal(0, 1, (h, w)).astype(np.float32), (0, 0), 1.5)
    t = (t - t.min()) / (t.max() - t.min())
    g = np.linspace(0, 0.3, w, dtype=np.float32)[None, :]
    return np.clip(255 * (0.2 + 0.6 * t + g), 0, 255).astype(np.float32)


def _stereo_pair(rng, h=96, w=160):
    """A slanted plane: depth varies by row from 1.5 m (top) to 3 m (bottom); right(x) = left(x + d)."""
    import cv2

    z = np.linspace(1.5, 3.0, h, dtype=np.float32)[:, None].repeat(w, axis=1)
    disp = F * B / z  # 13.3 .. 6.7 px
    right = _texture(rng, h, w)  # the scene as the right camera sees it
    xs, ys = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    left = cv2.remap(right, xs - disp, ys, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)  # x_r = x_l - d
    return left.round().astype(np.uint8), right.round().astype(np.uint8), z


def test_sgbm_recovers_a_slanted_plane(rng):
    left, right, z = _stereo_pair(rng)
    est = StereoSGBM(StereoSGBMConfig(min_depth=1.0))
    depth = est.estimate(left, right, _camera(*left.shape), _stereo())
    assert est.last_num_disparities == 32  # 20 px at 1 m
    assert depth.shape == left.shape and depth.dtype == np.float32
    assert np.all(depth[:, :32] == 0)  # SGBM cannot match the left border strip
    m = depth_metrics(depth, z, max_depth=10.0)
    assert m.abs_rel < 0.03 and m.a1 > 0.99  # sub-pixel disparity error at 7-13 px: within 3 %
    assert m.density > 0.6


def test_sgbm_on_a_clean_synthetic_stereo_frame():
    """A rendered corridor frame (noise-free, 320x256): metric depth with AbsRel < 0.05, delta1 > 0.97."""
    from harness.datasets.synthetic.sequence import SyntheticSequence
    from tidy.tonemap import fixed_range

    seq = SyntheticSequence(frames=1, noise="clean", stereo=True, width=320, height=256)
    fr = next(iter(seq.frames()))
    lo, hi = np.percentile(fr.clean, [0.5, 99.5])
    left, right = fixed_range(fr.clean, lo, hi), fixed_range(fr.clean_right, lo, hi)
    est = make_estimator("stereo-sgbm", {"min_depth": 0.8})
    depth = est.estimate(left, right, seq.camera, seq.stereo)
    assert est.last_num_disparities == 64  # f 210 px, B 0.2 m, 0.8 m -> 52.5 px
    m = depth_metrics(depth, fr.gt_depth, max_depth=10.0)
    assert m.abs_rel < 0.05 and m.a1 > 0.97 and m.density > 0.6  # noise-free; low-texture holes


def test_sgbm_input_errors(rng):
    left, right, _ = _stereo_pair(rng, 32, 64)
    est = StereoSGBM(StereoSGBMConfig(min_depth=1.0))
    cam = _camera(32, 64)
    with pytest.raises(HarnessError, match="no right image"):
        est.estimate(left, None, cam, _stereo())
    with pytest.raises(HarnessError, match="uint8"):
        est.estimate(left.astype(np.uint16), right, cam, _stereo())
    with pytest.raises(HarnessError, match="do not fit a 64 px wide image; raise min_depth"):
        StereoSGBM(StereoSGBMConfig(min_depth=0.2)).estimate(left, right, cam, _stereo())


def test_sgbm_config_is_validated():
    with pytest.raises(HarnessError, match="multiple of 16"):
        make_estimator("stereo-sgbm", {"num_disparities": 40})
    with pytest.raises(HarnessError, match="odd"):
        make_estimator("stereo-sgbm", {"block_size": 6})
    with pytest.raises(HarnessError, match="valid keys: .*block_size"):
        make_estimator("stereo-sgbm", {"blocksize": 7})
    est = make_estimator("stereo-sgbm", {"num_disparities": 48})
    assert est.num_disparities(_camera(10, 10), 0.2) == 48 and est.is_metric
