"""Synthetic world: geometric and inertial ground truth is exact, noise is the camera model's only.

Small frames (160x128, fx = 105) keep the file fast; one test renders a full 640x512 frame.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from harness.core.sequence import Trajectory
from harness.datasets.synthetic.sequence import SyntheticConfig, SyntheticSequence, synthetic_camera
from tidy.sim.trajectories import GRAVITY_W, TRAJECTORIES, make_path
from harness.errors import HarnessError

W, H = 160, 128


def _project(K, dist, Xc):
    import cv2

    if dist is None or not np.any(dist):
        uv = (K @ (Xc / Xc[:, 2:3]).T).T[:, :2]
        return uv
    uv, _ = cv2.projectPoints(Xc.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, dist)
    return uv.reshape(-1, 2)


def _backproject(seq, R, p, uv, depth):
    """World points [N, 3] of pixels ``uv`` [N, 2] with z-depths [N] in camera pose (R, p)."""
    import cv2

    K = seq.camera.K
    if seq.camera.is_distorted:
        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
        xy = cv2.undistortPoints(uv.reshape(-1, 1, 2), K, seq.camera.dist, R=None, P=None, criteria=crit).reshape(-1, 2)
    else:
        xy = (uv - K[:2, 2]) / np.diag(K)[:2]
    Xc = np.column_stack([xy * depth[:, None], depth])
    return Xc @ R.T + p


@pytest.mark.parametrize(
    "scene,trajectory,distortion", [("corridor", "circle", False), ("room", "eight", False), ("atrium", "linear", True)]
)
def test_gt_reprojection_is_subpixel(scene, trajectory, distortion):
    """Frame i pixel + depth -> world -> frame j; the ray cast there hits the same point."""
    seq = SyntheticSequence(scene, trajectory, frames=40, noise="clean", width=W, height=H, distortion=distortion)
    t = seq.frame_times_ns()
    (Ri, Rj), (pi, pj) = seq.poses_at(t[[0, 20]])
    rng = np.random.default_rng(0)
    uv_i = np.column_stack([rng.uniform(2, W - 3, 400), rng.uniform(2, H - 3, 400)])
    rend = seq.renderer
    z_i = rend.depth_at(Ri, pi, uv_i)
    X = _backproject(seq, Ri, pi, uv_i, z_i)
    Xc_j = (X - pj) @ Rj
    uv_j = _project(seq.camera.K, seq.camera.dist, Xc_j)
    inside = (Xc_j[:, 2] > 0.1) & np.all((uv_j > 1) & (uv_j < [W - 2, H - 2]), axis=1)
    z_j = rend.depth_at(Rj, pj, uv_j[inside])
    visible = np.abs(z_j - Xc_j[inside, 2]) < 0.01 * Xc_j[inside, 2]
    assert inside.sum() > 0.3 * len(uv_i) and visible.mean() > 0.8, (inside.sum(), visible.mean())
    # Back from frame j to frame i through frame j's own ray cast: the round trip closes.
    uvj = uv_j[inside][visible]
    X2 = _backproject(seq, Rj, pj, uvj, z_j[visible])
    uv_back = _project(seq.camera.K, seq.camera.dist, (X2 - pi) @ Ri)
    err = np.linalg.norm(uv_back - uv_i[inside][visible], axis=1)
    assert np.median(err) < 0.02 and err.max() < 0.5, (np.median(err), err.max())
    # Rendered depth maps agree too: at the nearest pixel of frame j, where the surface is smooth.
    _, depth_j = seq.render_clean(Rj, pj)
    iu, iv = np.rint(uvj).astype(int).T
    rel = np.abs(depth_j[iv, iu] - Xc_j[inside][visible][:, 2]) / Xc_j[inside][visible][:, 2]
    assert np.median(rel) < 0.01


def test_photometric_consistency_between_frames():
    """The clean frame j sampled at the reprojected points matches frame i (textures are fixed to the world)."""
    import cv2

    seq = SyntheticSequence("corridor", "linear", frames=20, noise="clean", width=W, height=H)
    t = seq.frame_times_ns()
    (Ri, Rj), (pi, pj) = seq.poses_at(t[[0, 12]])
    img_i, dep_i = seq.render_clean(Ri, pi)
    img_j, dep_j = seq.render_clean(Rj, pj)
    vv, uu = np.mgrid[4 : H - 4 : 2, 4 : W - 4 : 2]
    uv = np.column_stack([uu.ravel(), vv.ravel()]).astype(np.float64)
    X = _backproject(seq, Ri, pi, uv, dep_i[vv.ravel(), uu.ravel()].astype(np.float64))
    Xc = (X - pj) @ Rj
    uvj = _project(seq.camera.K, None, Xc).astype(np.float32)
    ok = np.all((uvj > 2) & (uvj < [W - 3, H - 3]), axis=1)
    dj = cv2.remap(dep_j, uvj[None, :, 0], uvj[None, :, 1], cv2.INTER_NEAREST)[0]
    ok &= np.abs(dj - Xc[:, 2]) < 0.01 * Xc[:, 2]
    sampled = cv2.remap(img_j.astype(np.float32), uvj[None, :, 0], uvj[None, :, 1], cv2.INTER_LINEAR)[0]
    diff = np.abs(sampled[ok] - img_i[vv.ravel(), uu.ravel()][ok])
    # A wrong correspondence (3 px off) gives a much larger difference: the test can fail.
    wrong = cv2.remap(img_j.astype(np.float32), uvj[None, :, 0] + 3, uvj[None, :, 1], cv2.INTER_LINEAR)[0]
    diff_wrong = np.abs(wrong[ok] - img_i[vv.ravel(), uu.ravel()][ok])
    assert ok.sum() > 1000
    assert np.median(diff) < 2.0, np.median(diff)
    assert np.mean(diff) < 0.5 * np.mean(diff_wrong)


def _integrate(batches, R, v, p):
    """Integrate gyro + accel from the IMU state (R_world_imu, v, p) over the samples."""
    t = np.concatenate([b.t_ns for b in batches]) * 1e-9
    g = np.concatenate([b.gyro for b in batches])
    a = np.concatenate([b.accel for b in batches])
    for k in range(len(t) - 1):
        dt = t[k + 1] - t[k]
        R_next = R @ Rotation.from_rotvec(0.5 * (g[k] + g[k + 1]) * dt).as_matrix()
        acc0 = R @ a[k] + GRAVITY_W
        acc1 = R_next @ a[k + 1] + GRAVITY_W
        v_next = v + 0.5 * (acc0 + acc1) * dt
        p = p + 0.5 * (v + v_next) * dt + (acc0 - acc1) * dt * dt / 12.0
        v, R = v_next, R_next
    return R, v, p, t


@pytest.mark.parametrize(
    "imu_noise,rot_tol_deg,pos_tol_m", [(False, 0.01, 0.001), (True, 1.0, 0.10)]
)
def test_imu_integration_reproduces_gt(imu_noise, rot_tol_deg, pos_tol_m):
    """Integrating 1 s of IMU from the true initial state lands on the GT camera pose.

    Noise off: rotation < 0.01 deg, position < 1 mm (discretisation only, far inside both). Noise on
    (OBV-like densities, bias ~0.003 rad/s and ~0.03 m/s^2 per axis): rotation < 1 deg, position
    < 10 cm, bounds with room for what a second of that bias (mostly the gyro's) adds.
    """
    seq = SyntheticSequence("corridor", "eight", frames=32, noise="clean", width=32, height=24, imu_noise=imu_noise)
    # Only the IMU is needed: use the sequence's own per-frame batches without rendering.
    ft = seq.frame_times_ns()
    rngs = [np.random.default_rng([0, 31337, i]) for i in range(len(ft))]
    batches = [seq.imu_between(int(ft[i - 1]), int(ft[i]), rngs[i]) for i in range(1, len(ft))]
    t0 = batches[0].t_ns[0]
    ts = np.concatenate([b.t_ns for b in batches])
    assert np.all(np.diff(ts) == 5_000_000)
    p_i, v_i, R_wi = seq.imu_model.imu_state(seq.path_time([t0]))
    R, v, p, t = _integrate(batches, R_wi[0], v_i[0], p_i[0])
    assert t[-1] - t[0] >= 1.0
    T_ic = seq.T_imu_cam
    R_wc = R @ T_ic[:3, :3]
    p_wc = p + R @ T_ic[:3, 3]
    R_gt, p_gt = seq.poses_at([ts[-1]])
    rot_err = np.degrees(Rotation.from_matrix(R_gt[0].T @ R_wc).magnitude())
    pos_err = np.linalg.norm(p_gt[0] - p_wc)
    assert rot_err < rot_tol_deg, rot_err
    assert pos_err < pos_tol_m, pos_err


def _integration_error(seq, seconds: float = 3.0) -> float:
    """Position error (m) of the IMU body after integrating ``seconds`` of ideal IMU from its true state."""
    ft = seq.frame_times_ns()
    n = int(seconds * seq.config.fps) + 1
    batches = [seq.imu_between(int(ft[i - 1]), int(ft[i]), np.random.default_rng(i)) for i in range(1, n)]
    ts = np.concatenate([b.t_ns for b in batches])
    p_i, v_i, R_wi = seq.imu_model.imu_state(seq.path_time(ts[:1]))
    _R, _v, p, _t = _integrate(batches, R_wi[0], v_i[0], p_i[0])
    p_true, _, _ = seq.imu_model.imu_state(seq.path_time(ts[-1:]))
    return float(np.linalg.norm(p - p_true[0]))


RIGS = {
    "walk_kalibr_shifted": dict(trajectory="walk", extrinsic="kalibr", imu_time_shift_s=-0.0288, speed_mps=0.9),
    "circle_lever10_400hz": dict(trajectory="circle", extrinsic="kalibr", lever_arm_m=0.10, imu_rate_hz=400.0),
    "eight_identity_no_lever": dict(trajectory="eight", extrinsic="identity", lever_arm_m=0.0),
}


@pytest.mark.parametrize("rig", sorted(RIGS))
def test_rig_imu_integrates_to_the_trajectory(rig, monkeypatch):
    """Every rig of the matrix (extrinsic, lever arm, rate, time shift as data): 3 s of its ideal IMU
    (1 kHz, so the discretisation stays sub-millimetre) integrated from the true IMU state land on the
    IMU's true position within 0.5 mm, a check written apart from the estimator (no gtsam, no
    ImuBuffer). With the lever arm's terms left out of the specific force, the rigs with a lever arm
    miss by more than 5 mm: the check sees a generator that ignores the lever arm."""
    params = dict(frames=200, noise="clean", width=32, height=24, imu_noise=False, fps=20.0, imu_rate_hz=1000.0)
    params.update(RIGS[rig])
    seq = SyntheticSequence(scene="corridor", **params)
    assert seq.imu_time_offset_s == pytest.approx(RIGS[rig].get("imu_time_shift_s", 0.0))
    err = _integration_error(seq)
    assert err < 5e-4, err
    lever = np.linalg.norm(seq.T_imu_cam[:3, 3])
    if lever > 0:
        from harness.datasets.synthetic import imu_sim

        def no_lever(self, t):
            s = self.path.state(t)
            R_wi = s.R @ self.R_ic.T
            return s.omega_cam @ self.R_ic.T, np.einsum("nji,nj->ni", R_wi, s.a - GRAVITY_W[None, :])

        monkeypatch.setattr(imu_sim.ImuModel, "ideal", no_lever)
        assert _integration_error(seq) > 0.005


def test_rig_time_shift_stamps_the_imu_clock_and_survives_the_bag(tmp_path):
    """A rig whose IMU stamps carry a time shift: the IMU samples on its own clock's grid (camera-clock
    stamps + shift are multiples of 1/rate), the values are the true ones at the camera-clock stamps,
    and the OBV bag written from it states the shift and reads back the same camera-clock stamps."""
    from harness.datasets.obv.bag import ObvBagSequence
    from harness.datasets.obv.calibration import load_calibration
    from harness.datasets.obv.topics import ObvTopics
    from harness.datasets.obv.writer import write_obv_bag

    shift = -0.0288
    seq = SyntheticSequence("corridor", "walk", frames=6, noise="clean", width=32, height=24, imu_noise=False,
                            fps=20.0, imu_rate_hz=100.0, imu_time_shift_s=shift)
    frames = list(seq.frames())
    t = np.concatenate([f.imu.t_ns for f in frames])
    on_imu_clock = t + int(round(shift * 1e9)) - 1_000_000_000
    assert np.all(on_imu_clock % 10_000_000 == 0), on_imu_clock[:4]
    gyro, accel = seq.imu_model.ideal(seq.path_time(t))
    np.testing.assert_allclose(np.concatenate([f.imu.accel for f in frames]), accel, atol=1e-12)
    bag = write_obv_bag(seq, tmp_path / "rig.bag")
    cal = load_calibration(bag, None, None, None)
    assert cal.imu_time_offset_s == pytest.approx(shift)
    back = ObvBagSequence(bag, cal, ObvTopics(), T_body_cam=None, gt_frame="camera")
    t_back = np.concatenate([f.imu.t_ns for f in back.frames() if f.imu is not None])
    np.testing.assert_array_equal(np.sort(np.unique(t_back)), np.sort(np.unique(t[t <= frames[-1].t_ns])))


def test_imu_batches_partition_time_and_static_imu_reads_gravity():
    seq = SyntheticSequence("room", "static", frames=6, noise="clean", width=32, height=24, imu_noise=False)
    frames = list(seq.frames())
    prev = frames[0].t_ns - round(1e9 / 30)
    stamps = []
    for fr in frames:
        assert np.all(fr.imu.t_ns > prev) and np.all(fr.imu.t_ns <= fr.t_ns)
        stamps.append(fr.imu.t_ns)
        prev = fr.t_ns
    stamps = np.concatenate(stamps)
    assert np.all(np.diff(stamps) == 5_000_000)
    acc = np.concatenate([f.imu.accel for f in frames])
    gyro = np.concatenate([f.imu.gyro for f in frames])
    np.testing.assert_allclose(np.linalg.norm(acc, axis=1), 9.81, atol=1e-9)
    np.testing.assert_allclose(gyro, 0.0, atol=1e-12)
    # Gravity reaction points up in the world: R_world_imu @ accel = +z * 9.81.
    _, _, R_wi = seq.imu_model.imu_state(seq.path_time([frames[0].t_ns]))
    np.testing.assert_allclose(R_wi[0] @ acc[0], [0, 0, 9.81], atol=1e-9)


def test_deterministic_by_seed():
    # The room paints fastest; every new (scene, seed) pays for painting its textures.
    a = [f.image for f in SyntheticSequence("room", frames=3, width=W, height=H, seed=3).frames()]
    b = [f.image for f in SyntheticSequence("room", frames=3, width=W, height=H, seed=3).frames()]
    c = [f.image for f in SyntheticSequence("room", frames=3, width=W, height=H, seed=4).frames()]
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0], c[0])
    # Re-iterating one sequence streams the same frames again.
    seq = SyntheticSequence("room", frames=2, width=W, height=H, seed=3, stereo=True)
    f1, f2 = list(seq.frames()), list(seq.frames())
    np.testing.assert_array_equal(f1[1].image, f2[1].image)
    np.testing.assert_array_equal(f1[1].right, f2[1].right)
    np.testing.assert_array_equal(f1[0].imu.accel, f2[0].imu.accel)


def test_clean_and_noisy_differ_only_by_the_noise_model():
    from tidy.noise import SimulatedCamera

    clean_seq = SyntheticSequence(frames=3, width=W, height=H, noise="clean")
    for fr in clean_seq.frames():
        np.testing.assert_array_equal(fr.image, fr.clean)
    seq = SyntheticSequence(frames=3, width=W, height=H, noise="indoor_severe")
    cam = SimulatedCamera("indoor_severe", H, W, seed=seq._cam_seeds[0])
    for fr, cfr in zip(seq.frames(), clean_seq.frames()):
        np.testing.assert_array_equal(fr.clean, cfr.clean)  # the noise does not touch the scene
        np.testing.assert_array_equal(fr.image, cam.apply(fr.clean, fr.t_ns * 1e-9))
        assert np.abs(fr.image.astype(float) - fr.clean).mean() > 5.0


def test_fixed_pattern_constant_on_a_static_camera():
    seq = SyntheticSequence("room", "static", frames=10, width=W, height=H, noise="indoor_severe")
    frames = list(seq.frames())
    np.testing.assert_array_equal(frames[0].clean, frames[-1].clean)  # static camera: same scene
    import cv2

    def highpass(fr):  # the pixel/column pattern; vignetting (same shape in every camera) removed
        r = fr.image.astype(np.float32) - fr.clean
        return (r - cv2.GaussianBlur(r, (0, 0), 4.0)).ravel()

    res = [highpass(f) for f in frames]
    corr_same = np.corrcoef(res[0], res[-1])[0, 1]
    other = next(SyntheticSequence("room", "static", frames=1, width=W, height=H, seed=4).frames())
    corr_other = np.corrcoef(res[0], highpass(other))[0, 1]
    assert corr_same > 0.9, corr_same
    assert abs(corr_other) < 0.2, corr_other


def test_stereo_right_camera_geometry():
    """Right pixel = left pixel shifted by fx * baseline / depth (rectified, +x baseline)."""
    seq = SyntheticSequence("room", "circle", frames=1, noise="clean", width=W, height=H, stereo=True)
    assert seq.stereo is not None and seq.stereo.baseline == pytest.approx(0.2)
    fr = next(seq.frames())
    assert fr.right.shape == (H, W) and fr.clean_right is not None
    R, p = (a[0] for a in seq.poses_at([fr.t_ns]))
    rng = np.random.default_rng(1)
    uv = np.column_stack([rng.uniform(40, W - 3, 200), rng.uniform(2, H - 3, 200)])
    z = seq.renderer.depth_at(R, p, uv)
    uv_r = uv - np.column_stack([seq.camera.fx * 0.2 / z, np.zeros_like(z)])
    z_r = seq.renderer.depth_at(R, p + R @ np.array([0.2, 0, 0]), uv_r)
    vis = np.abs(z_r - z) < 0.01 * z
    assert vis.mean() > 0.7
    np.testing.assert_allclose(z_r[vis], z[vis], rtol=1e-3)


def test_enough_texture_for_klt_on_a_clean_corridor_frame():
    import cv2

    seq = SyntheticSequence("corridor", "circle", frames=1, noise="clean")
    fr = next(seq.frames())
    assert fr.image.shape == (512, 640) and fr.image.dtype == np.uint16
    from tidy.tonemap import percentile

    img8 = percentile(fr.clean, 1.0, 99.0)
    pts = cv2.goodFeaturesToTrack(img8, maxCorners=500, qualityLevel=0.01, minDistance=10)
    assert pts is not None and len(pts) > 100, 0 if pts is None else len(pts)
    # Indoor contrast: the walls span a few degrees (1st-90th percentile under ~6 C).
    from tidy.radiometry import raw_to_celsius

    c = raw_to_celsius(np.percentile(fr.clean, [1, 90]))
    assert 0.5 < c[1] - c[0] < 6.0, c


def test_sequence_contract_and_errors():
    seq = SyntheticSequence("atrium", "eight", frames=7, width=W, height=H, fps=15.0)
    assert seq.name == "atrium_eight" and seq.dataset == "synthetic" and len(seq) == 7
    gt = seq.ground_truth()
    assert isinstance(gt, Trajectory) and len(gt) == 7
    assert np.all(np.diff(gt.t_ns) > 0)
    np.testing.assert_allclose(np.linalg.norm(gt.quats_wxyz, axis=1), 1.0)
    fr = list(seq.frames(max_frames=2))
    assert len(fr) == 2 and fr[1].t_ns == gt.t_ns[1]
    np.testing.assert_allclose(fr[1].gt_pose.matrix(), gt.matrices()[1], atol=1e-9)
    assert fr[0].gt_depth.dtype == np.float32 and fr[0].gt_depth.min() > 0.1
    info = seq.info()
    assert info.frames == 7 and info.has_depth and info.imu_rate_hz == 200.0
    cam = synthetic_camera(640, 512)
    assert (cam.fx, cam.cx, cam.cy) == (420.0, 320.0, 256.0) and not cam.is_distorted
    assert synthetic_camera(640, 512, distortion=True).is_distorted
    for bad in ({"scene": "moon"}, {"trajectory": "spiral"}, {"noise": "awful"}, {"frames": 0}):
        with pytest.raises(HarnessError):
            SyntheticConfig(**bad)
    # Every named path stays inside its scene's walkable region and moves at walking speed.
    for name in TRAJECTORIES[:3]:
        seq = SyntheticSequence("corridor", name, frames=600, width=16, height=16)
        st = seq.path.state(np.linspace(0, 20, 400))
        r = seq.scene.region
        assert np.all(np.abs(st.p[:, 0] - r.cx) <= r.ax + 0.05) and np.all(np.abs(st.p[:, 1] - r.cy) <= r.ay + 0.05)
        speed = np.linalg.norm(st.v, axis=1).mean()
        assert 0.5 < speed < 1.0
        rate = np.degrees(np.linalg.norm(st.omega_cam, axis=1))
        assert 2.0 < rate.mean() < 30.0 and rate.max() < 60.0


def test_angular_velocity_matches_finite_differences():
    """The analytic derivatives (velocity, acceleration, omega) agree with finite differences."""
    path = make_path("eight", SyntheticSequence("room", frames=1, width=16, height=16).scene.region)
    t = np.array([0.7, 3.1, 8.4])
    h = 1e-5
    s, sp, sm = path.state(t), path.state(t + h), path.state(t - h)
    np.testing.assert_allclose(s.v, (sp.p - sm.p) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(s.a, (sp.v - sm.v) / (2 * h), atol=1e-5)
    np.testing.assert_allclose(s.Rdd, (sp.Rd - sm.Rd) / (2 * h), atol=1e-5)
    w_fd = np.array([Rotation.from_matrix(a.T @ b).as_rotvec() / (2 * h) for a, b in zip(sm.R, sp.R)])
    np.testing.assert_allclose(s.omega_cam, w_fd, atol=1e-6)


def test_synth_command_writes_a_sequence(tmp_path):
    from harness.cli import main

    rc = main(["synth", "--scene", "room", "--trajectory", "linear", "--frames", "4", "--width", "64", "--height", "48",
               "--format", "vivid", "--out", str(tmp_path), "--seed", "2", "--no-progress"])  # fmt: skip
    assert rc == 0
    out = tmp_path / "room_linear"
    assert len(sorted((out / "Thermal").glob("*.png"))) == 4
    poses = np.loadtxt(out / "poses_T.txt").reshape(-1, 12)
    assert poses.shape == (4, 12)
    assert main(["synth", "--format", "vivid", "--out", str(tmp_path), "--noise", "awful", "--no-progress"]) == 1


@pytest.mark.parametrize("scene", ["corridor", "room"])
def test_box_culling_changes_nothing(scene):
    """Testing each box only inside its projected rectangle gives the brute-force nearest hits."""
    seq = SyntheticSequence(scene, "circle", frames=200, noise="clean", width=W, height=H)
    R, p = seq.poses_at(seq.frame_times_ns()[::40])
    r = seq.renderer
    for Ri, pi in zip(R, p):
        t1, f1, _ = r.cast(Ri, pi, r.rays)
        t2, f2, _ = r.cast(Ri, pi, r.rays, cull=False)
        np.testing.assert_array_equal(t1, t2)
        np.testing.assert_array_equal(f1, f2)


def test_undistort_points_inverts_the_distortion_in_the_corners():
    """Undistorted pixels re-distorted land on the pixels they came from, corners included, to 1e-6 px;
    OpenCV's default five fixed-point steps miss there by a fraction of a pixel (a radial bias the VIO
    reads as scale)."""
    import cv2

    cam = synthetic_camera(640, 512, distortion=True)
    u, v = np.meshgrid(np.linspace(0, 639, 33), np.linspace(0, 511, 27))
    pts = np.column_stack([u.ravel(), v.ravel()])

    def redistort(und):
        xy = (und - cam.K[:2, 2]) / np.diag(cam.K)[:2]
        out, _ = cv2.projectPoints(np.column_stack([xy, np.ones(len(xy))]).reshape(-1, 1, 3), np.zeros(3),
                                   np.zeros(3), cam.K, cam.dist)
        return out.reshape(-1, 2)

    assert np.abs(redistort(cam.undistort_points(pts)) - pts).max() < 1e-6
    naive = cv2.undistortPoints(pts.reshape(-1, 1, 2), cam.K, cam.dist, P=cam.K).reshape(-1, 2)
    assert np.linalg.norm(redistort(naive) - pts, axis=1).max() > 0.1
