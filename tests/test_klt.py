"""KLT tracker and track statistics on rendered scenes with known motion (tests/scenes.py)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

import scenes
from harness.core.sequence import CameraModel, ImuBatch, Pose
from harness.errors import HarnessError
from harness.eval.track_stats import TrackStatsAccumulator, TrackStatsConfig
from harness.core.so3 import gyro_rotation
from harness.core.tracks import NEW, OUTLIER, PERSISTENT
from harness.vo.klt import KLTConfig, KLTTracker


@pytest.fixture(scope="module")
def tex():
    return scenes.textures(seed=0)


@pytest.fixture(scope="module")
def cam():
    return scenes.camera()


def _shift(img: np.ndarray, dx: float, dy: float) -> np.ndarray:
    # reflect at the border: a black strip would be a strong edge that only one image has
    return cv2.warpAffine(img, np.float32([[1, 0, dx], [0, 1, dy]]), (img.shape[1], img.shape[0]),
                          flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT101)


def _flow(a, b) -> np.ndarray:
    """Displacements [M, 2] of features PERSISTENT in b, matched by id to a."""
    pa = {int(i): p for i, p in zip(a.ids, a.pts)}
    m = b.status == PERSISTENT
    return np.array([p - pa[int(i)] for i, p in zip(b.ids[m], b.pts[m])])


def test_known_shift_recovered(tex, cam):
    img = scenes.to_u8(scenes.render(scenes.pose([0, 0, 0]), cam, tex)[0])
    tr = KLTTracker(KLTConfig(min_distance=20))
    a = tr.track(img, cam, 0)
    b = tr.track(_shift(img, 3.5, -2.0), cam, 33_333_333)
    assert len(a) >= 80 and np.all(a.status == NEW) and np.all(a.track_len == 1)
    fl = _flow(a, b)
    assert len(fl) >= 0.85 * len(a)
    err = np.linalg.norm(fl - [3.5, -2.0], axis=1)
    assert np.median(err) < 0.1
    assert np.all(b.track_len[b.status == PERSISTENT] == 2)
    assert b.count(OUTLIER) <= 2  # a pure shift is consistent with one F


def test_frame_structure(tex, cam):
    img = scenes.to_u8(scenes.render(scenes.pose([0, 0, 0]), cam, tex)[0])
    tr = KLTTracker(KLTConfig(max_features=40, min_distance=25))
    frames = [tr.track(_shift(img, 1.0 * k, 0.5 * k), cam, k * 33_000_000) for k in range(4)]
    for f in frames:
        assert f.ids.dtype == np.int64 and f.pts.shape == (len(f), 2) and f.pts_undist.shape == (len(f), 2)
        live = f.live
        assert live.sum() <= 40 and len(np.unique(f.ids)) == len(f)
        d = np.linalg.norm(f.pts[live][:, None] - f.pts[live][None], axis=2) + np.eye(int(live.sum())) * 1e9
        assert d.min() >= 25 - 1.5  # thinning keeps circles of min_distance (rounded to pixels)
        np.testing.assert_array_equal(f.pts, f.pts_undist)  # undistorted camera
    # ids persist and never repeat after a feature is lost
    seen_new = np.concatenate([f.ids[f.status == NEW] for f in frames])
    assert len(np.unique(seen_new)) == len(seen_new)
    assert set(frames[1].ids[frames[1].status == PERSISTENT]) <= set(frames[0].ids)


def test_fundamental_ransac_marks_outliers(tex, cam, rng):
    # a real 3-D motion in the box (several planes, so F is unique; a pure image shift would be a
    # homography, which leaves F two degrees of freedom to absorb outliers)
    img = scenes.to_u8(scenes.render(scenes.pose([0, 0, 0]), cam, tex)[0])
    img1 = scenes.to_u8(scenes.render(scenes.pose([0.06, 0.03, 0.08], yaw_deg=1.0), cam, tex)[0])
    tr = KLTTracker(KLTConfig(min_distance=20, max_features=200))
    a = tr.track(img, cam, 0)
    moved = img1.copy()
    # a few features move on their own by 5-7 px in random directions
    far = []
    for k in rng.permutation(len(a)):
        x, y = a.pts[k]
        if 40 < x < cam.width - 40 and 40 < y < cam.height - 40 and all(
            np.abs(a.pts[k] - a.pts[j]).max() > 40 for j in far
        ):
            far.append(k)
        if len(far) == 10:
            break
    for k in far:
        x, y = np.round(a.pts[k]).astype(int)
        ang, mag = rng.uniform(0, 2 * np.pi), rng.uniform(5, 7)
        local = _shift(img1, mag * np.cos(ang), mag * np.sin(ang))
        moved[y - 18 : y + 19, x - 18 : x + 19] = local[y - 18 : y + 19, x - 18 : x + 19]
    b = tr.track(moved, cam, 33_000_000)
    bad_ids = set(int(a.ids[k]) for k in far)
    is_bad = np.array([int(i) in bad_ids for i in b.ids])
    tracked = b.status != NEW
    assert (is_bad & tracked).sum() >= 7
    assert np.mean(b.status[is_bad & tracked] == OUTLIER) >= 0.8
    assert np.mean(b.status[~is_bad & tracked] == PERSISTENT) > 0.9  # a few sit beside a pasted patch
    c = tr.track(moved, cam, 66_000_000)
    assert not set(c.ids) & set(b.ids[b.status == OUTLIER])  # outliers are dropped


def test_gyro_prediction_pure_rotation(tex, cam):
    T0 = scenes.pose([0, 0, 0.5])
    T1 = scenes.pose([0, 0, 0.5], yaw_deg=9.0, pitch_deg=2.0)  # ~40 px of flow at f = 250
    i0 = scenes.to_u8(scenes.render(T0, cam, tex)[0])
    i1 = scenes.to_u8(scenes.render(T1, cam, tex)[0])
    imu = scenes.gyro_between(T0, T1, 0, 33_333_333)
    R = gyro_rotation(imu, 0, 33_333_333)
    np.testing.assert_allclose(R, T0[:3, :3].T @ T1[:3, :3], atol=1e-9)
    # expected positions: the infinite homography of the true rotation
    Hinf = cam.K @ R.T @ np.linalg.inv(cam.K)

    def run(use_gyro: bool):
        tr = KLTTracker(KLTConfig(min_distance=20, pyr_levels=1, use_gyro_prediction=use_gyro))
        a = tr.track(i0, cam, 0)
        b = tr.track(i1, cam, 33_333_333, imu)
        pa = {int(i): p for i, p in zip(a.ids, a.pts)}
        m = b.status == PERSISTENT
        p0 = np.array([pa[int(i)] for i in b.ids[m]]).reshape(-1, 2)
        h = np.column_stack([p0, np.ones(len(p0))]) @ Hinf.T
        err = np.linalg.norm(b.pts[m] - h[:, :2] / h[:, 2:], axis=1)
        return b, len(a), err

    b, n0, err = run(True)
    assert b.gyro_used
    # LK's translational window model is slightly biased under a 9 deg homography: a bound above zero
    assert len(err) >= 0.6 * n0 and np.median(err) < 0.3
    b_no, _, err_no = run(False)
    assert not b_no.gyro_used
    assert len(err_no) < 0.5 * len(err)  # a 1-level pyramid cannot follow 40 px without the prediction


def test_gyro_rotation_uses_extrinsics():
    Rz = cv2.Rodrigues(np.array([0.0, 0.0, 0.3]))[0]
    T_imu_cam = np.eye(4)
    T_imu_cam[:3, :3] = cv2.Rodrigues(np.array([0.0, math.pi / 2, 0.0]))[0]
    imu = ImuBatch(np.array([10, 20], np.int64) * 1_000_000, np.array([[0, 0, 10.0], [0, 0, 10.0]]), np.zeros((2, 3)))
    R = gyro_rotation(imu, 0, 30_000_000)  # 10 rad/s for 30 ms (last rate held to t1)
    np.testing.assert_allclose(R, Rz, atol=1e-12)
    Rc = gyro_rotation(imu, 0, 30_000_000, T_imu_cam)
    np.testing.assert_allclose(Rc, T_imu_cam[:3, :3].T @ Rz @ T_imu_cam[:3, :3], atol=1e-12)
    assert gyro_rotation(ImuBatch.empty(), 0, 10) is None


def test_undistorted_points_with_distortion(tex):
    cam = scenes.camera(dist=[-0.3, 0.1, 0.0, 0.0, 0.0])
    img = scenes.to_u8(scenes.render(scenes.pose([0, 0, 0]), scenes.camera(), tex)[0])
    f = KLTTracker(KLTConfig(min_distance=20)).track(img, cam, 0)
    np.testing.assert_allclose(f.pts_undist, cam.undistort_points(f.pts))
    assert np.abs(f.pts_undist - f.pts).max() > 5


def test_bad_input_raises(cam):
    tr = KLTTracker()
    with pytest.raises(HarnessError, match="uint8"):
        tr.track(np.zeros((256, 320), np.uint16), cam, 0)
    with pytest.raises(HarnessError, match="camera is 320x256"):
        tr.track(np.zeros((100, 100), np.uint8), cam, 0)


def _run_stats(frames_u8, Ts, cam, use_gt=True, gyro=False):
    tr = KLTTracker(KLTConfig(min_distance=20))
    acc = TrackStatsAccumulator(TrackStatsConfig())
    ts = scenes.stamps(len(Ts))
    for k, img in enumerate(frames_u8):
        imu = scenes.gyro_between(Ts[k - 1], Ts[k], ts[k - 1], ts[k]) if (k and gyro) else None
        f = tr.track(img, cam, int(ts[k]), imu)
        pose = Pose(int(ts[k]), Ts[k][:3, 3], np.zeros(4)) if use_gt else None
        if use_gt:
            from scipy.spatial.transform import Rotation

            q = Rotation.from_matrix(Ts[k][:3, :3]).as_quat()
            pose = Pose(int(ts[k]), Ts[k][:3, 3], q[[3, 0, 1, 2]])
        acc.update(f, gt_pose=pose, imu=imu)
    return acc.result()


@pytest.fixture(scope="module")
def moving(tex, cam):
    Ts = scenes.orbit(n=40, radius=0.4)
    return Ts, [scenes.render(T, cam, tex)[0] for T in Ts]


def test_static_ratio_low_for_clean_moving_camera(moving, cam):
    Ts, imgs = moving
    for use_gt in (True, False):
        st = _run_stats([scenes.to_u8(i) for i in imgs], Ts, cam, use_gt=use_gt)
        assert st.motion_source == ("gt" if use_gt else "flow")
        assert st.n_tracks_counted >= 30
        assert st.static_ratio < 0.05
        assert st.inlier_ratio > 0.95 and st.features_per_frame > 60 and st.mean_track_length > 4  # 10-15 px/frame: edge features leave fast


def test_static_ratio_high_with_fixed_pattern(moving, cam):
    Ts, imgs = moving
    pat = scenes.fixed_pattern()
    # weak scene contrast plus a strong pattern fixed on the sensor: features lock onto it
    noisy = [scenes.to_u8(128 + 0.25 * (i - 128) + pat) for i in imgs]
    for use_gt, gyro in ((True, False), (False, False), (False, True)):
        st = _run_stats(noisy, Ts, cam, use_gt=use_gt, gyro=gyro)
        assert st.motion_source == ("gt" if use_gt else "gyro" if gyro else "flow")
        assert st.n_tracks_counted >= 20
        assert st.static_ratio > 0.6, st


def test_static_camera_does_not_count(tex, cam):
    img = scenes.to_u8(scenes.render(scenes.pose([0, 0, 0]), cam, tex)[0])
    Ts = np.array([scenes.pose([0, 0, 0])] * 8)
    st = _run_stats([img] * 8, Ts, cam)
    assert st.n_tracks_counted == 0 and math.isnan(st.static_ratio)
    assert st.mean_track_length == pytest.approx(8.0, abs=0.5)
