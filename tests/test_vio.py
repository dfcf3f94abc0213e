"""The visual-inertial odometry (harness.vo.vio) observes metric scale and gravity, and uses its IMU.

One clean synthetic corridor (640x512, 300 frames, the simulated IMU with its noise and bias) is
tracked once; the estimators then run on the same track frames. "Small" is the same criterion for
every case: an unaligned ATE (first pose on the ground truth's position and heading, nothing
fitted) under ``UNALIGNED_OK``. The VIO meets it; the vision-only front-end cannot (its scale is
unobservable), and neither can the VIO without the accelerometer, with the accelerometer's sign
flipped (never initialises), with its gyro zeroed or flipped, or with the camera-IMU rotation 20
degrees off.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.core.sequence import ImuBatch
from harness.core.so3 import so3_exp
from harness.eval.gravity import GravityEstimate, concat_imu, estimate_gravity
from harness.eval.trajectory import evaluate_trajectory
from harness.vo.odometry import MonoOdometry, OdometryConfig

pytest.importorskip("gtsam")

from harness.vo.vio import Vio, VioConfig  # noqa: E402

UNALIGNED_OK = 0.1  # m


@pytest.fixture(scope="module")
def corridor():
    from harness.datasets.synthetic import sequence as synthetic
    from harness.vo.klt import KLTConfig, KLTTracker

    seq = synthetic.SyntheticSequence(scene="corridor", trajectory="circle", frames=300, noise="clean", seed=0)
    return seq, _tracked(seq, KLTTracker(KLTConfig(max_features=150), seq.T_imu_cam))


def _tracked(seq, tracker) -> list:
    """``(track frame, IMU batch)`` of every frame, tone-mapped as the tio pipeline does (first frame's range)."""
    from tidy.tonemap import fixed_range

    frames, lo, hi = [], None, None
    for fr in seq.frames():
        if lo is None:
            lo, hi = np.percentile(fr.image, [0.5, 99.5])
            lo, hi = lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo)
        frames.append((tracker.track(fixed_range(fr.image, lo, hi), seq.camera, fr.t_ns, fr.imu), fr.imu))
    return frames


def _run(corridor, config=None, T_imu_cam=None, imu_map=None, mono=False):
    seq, frames = corridor
    T = seq.T_imu_cam if T_imu_cam is None else T_imu_cam
    est = MonoOdometry(OdometryConfig(), seq.camera, T) if mono else Vio(config or VioConfig(), seq.camera, T)
    for tf, imu in frames:
        est.step(tf, imu if imu_map is None else imu_map(imu))
    res = est.result()
    gt = seq.ground_truth()
    gravity = None if mono else estimate_gravity(gt, seq.T_imu_cam, concat_imu(imu for _, imu in frames))
    return res, evaluate_trajectory(gt, res.trajectory, align="sim3" if mono else "4dof", gravity=gravity)


def _small(m) -> bool:
    return not m.failed and m.ate_unaligned_rmse < UNALIGNED_OK


@pytest.fixture(scope="module")
def vio_run(corridor):
    return _run(corridor)


@pytest.mark.slow
def test_vio_observes_scale_and_gravity_the_front_end_does_not(corridor, vio_run):
    res, m = vio_run
    assert res.reinitialisations == 0 and m.coverage > 0.95, m
    assert _small(m), m  # metric scale from the IMU
    # the bound lies between the smoother's output and the online output's, which misses it
    assert m.ate_alignment == "4dof" and m.ate_percent < 0.47, m
    assert m.ate_unaligned_rmse > m.ate_rmse, m  # nothing fitted: never below the 4-DoF optimum
    assert m.rpe_t_rel_pct < 3.0, m  # the relative error over 10-50 % of the path
    _, mono = _run(corridor, mono=True)
    assert not mono.failed and mono.ate_percent < 0.5, mono  # the front-end is good up to scale
    assert not _small(mono) and mono.ate_unaligned_rmse > 1.0, mono  # no metric scale: metres off


@pytest.mark.slow
def test_vio_without_accelerometer_fails(corridor):
    _, m = _run(corridor, VioConfig(use_accel=False))
    assert not _small(m), m  # the scale stays the front-end's unit baseline


@pytest.mark.slow
def test_vio_with_flipped_accelerometer_sign_fails(corridor):
    def flip(b):
        return None if b is None else ImuBatch(b.t_ns, b.gyro, -b.accel)

    res, m = _run(corridor, imu_map=flip)
    assert not _small(m), m  # the alignment's scale comes out negative: never initialises
    assert res.init_frame is None


@pytest.mark.slow
def test_measured_pixel_noise_weighs_clean_tracks_closer(corridor, vio_run):
    """``pixel_sigma_auto`` reads the tracks' noise off the initial adjustment (on clean frames well
    under the fixed 1 px) and weighs them by it against the IMU: the 4-DoF ATE falls under 0.3 % of
    the path, which the fixed 1 px misses."""
    _, fixed = vio_run
    seq, frames = corridor
    est = Vio(VioConfig(pixel_sigma_auto=True), seq.camera, seq.T_imu_cam)
    for tf, imu in frames:
        est.step(tf, imu)
    assert est.stats.pixel_sigma and 0.15 <= est.stats.pixel_sigma[0] < 0.3, est.stats.pixel_sigma
    gt = seq.ground_truth()
    gravity = estimate_gravity(gt, seq.T_imu_cam, concat_imu(imu for _, imu in frames))
    auto = evaluate_trajectory(gt, est.result().trajectory, align="4dof", gravity=gravity)
    assert not auto.failed and auto.ate_percent < 0.3, auto
    assert fixed.ate_percent > 0.3 and auto.ate_rmse < 0.7 * fixed.ate_rmse, (auto, fixed)


@pytest.mark.slow
@pytest.mark.parametrize("gyro", ["zeroed", "flipped"])
def test_vio_with_a_broken_gyro_fails(corridor, gyro):
    """The VIO uses its gyro: zeroed, the alignment finds no rotation to match the camera's; flipped,
    the rotations disagree. Either way it never initialises or ends far off."""
    def broken(b):
        if b is None:
            return None
        return ImuBatch(b.t_ns, np.zeros_like(b.gyro) if gyro == "zeroed" else -b.gyro, b.accel)

    res, m = _run(corridor, imu_map=broken)
    assert res.init_frame is None or not _small(m), (res.init_frame, m)


@pytest.mark.slow
def test_vio_with_wrong_extrinsic_rotation_fails(corridor):
    seq, _ = corridor
    T = seq.T_imu_cam.copy()
    T[:3, :3] = T[:3, :3] @ so3_exp(np.radians([20.0, 0.0, 0.0]))
    _, m = _run(corridor, T_imu_cam=T)
    assert not _small(m), m  # the gyro's rotations disagree with the camera's


@pytest.mark.slow
def test_time_offset_degrades_and_the_stated_offset_restores(corridor, vio_run):
    """IMU stamps 30 ms early (``t_stamp = t_true - 0.03``): a clearly larger ATE when the estimator
    is not told; told ``time_offset_s=-0.03`` it integrates the same samples at the same true times."""
    _, base = vio_run

    def early(b):
        return None if b is None else ImuBatch(b.t_ns - 30_000_000, b.gyro, b.accel)

    _, off = _run(corridor, imu_map=early)
    _, fixed = _run(corridor, VioConfig(time_offset_s=-0.03), imu_map=early)
    assert off.ate_rmse > 1.5 * base.ate_rmse, (off, base)  # the samples integrated at the wrong times
    assert math.isclose(fixed.ate_rmse, base.ate_rmse, rel_tol=0.05), (fixed, base)


def test_evaluate_4dof_and_unaligned_on_a_known_transform():
    """A ground truth moved by a yaw and a translation: the 4-DoF ATE and the unaligned ATE are
    zero; a 10-degree roll on top is removed by neither (both z-up conventions)."""
    from harness.core.sequence import Trajectory
    from harness.eval.alignment import apply_to_poses, rot_z

    t = np.arange(60) * 100_000_000 + 1_000_000_000
    a = np.linspace(0, 2 * np.pi, 60)
    T = np.tile(np.eye(4), (60, 1, 1))
    T[:, 0, 3], T[:, 1, 3], T[:, 2, 3] = 2 * np.cos(a), np.sin(2 * a), 0.3 * np.sin(a)
    for i, ai in enumerate(a):
        T[i, :3, :3] = rot_z(ai)
    gt = Trajectory.from_matrices(t, T)
    moved = Trajectory.from_matrices(t, apply_to_poses(T, rot_z(0.7), np.array([3.0, -1.0, 0.5])))
    z_up = GravityEstimate.stated()  # the world of this ground truth is z-up by construction
    m = evaluate_trajectory(gt, moved, align="4dof", gravity=z_up)
    assert m.ate_rmse < 1e-9 and m.ate_unaligned_rmse < 1e-9 and m.rpe_t_rel_pct < 1e-6, m
    rolled = Trajectory.from_matrices(t, apply_to_poses(T, so3_exp(np.radians([10.0, 0.0, 0.0])), np.zeros(3)))
    r = evaluate_trajectory(gt, rolled, align="4dof", gravity=z_up)
    assert r.ate_rmse > 0.02 and r.ate_unaligned_rmse > 0.02, r
    assert evaluate_trajectory(gt, rolled, align="se3").ate_rmse < 1e-9  # SE(3) removes it


def test_success_rate_is_the_share_of_trials_never_lost_too_long():
    from harness.stages.odometry_stage import OdometryStage, longest_run

    assert longest_run([9, 3, 4, 5, 10]) == 3 and longest_run([]) == 0 and longest_run([7]) == 1
    trials = [{"success": ok, "evaluated": False} for ok in (True, False, True, True)]
    out = OdometryStage.combine(trials)
    assert out["success_rate"] == 0.75 and out["success_trials"] == [True, False, True, True]


def test_so3_log_inverts_exp_up_to_a_half_turn():
    """One SO(3) module: ``so3_log(so3_exp(w)) == w`` for angles from 0 to just under pi, and at pi the
    axis is found (up to sign); the naive ``th / (2 sin th)`` form loses the axis there."""
    from harness.core.so3 import so3_angle_deg, so3_log

    rng = np.random.default_rng(3)
    for th in (0.0, 1e-6, 0.3, 2.0, math.pi - 1e-3, math.pi - 1e-6):
        k = rng.standard_normal(3)
        k /= np.linalg.norm(k)
        w = so3_log(so3_exp(th * k))
        np.testing.assert_allclose(w, th * k, atol=1e-5)
        assert so3_angle_deg(so3_exp(th * k)) == pytest.approx(math.degrees(th), abs=1e-4)
    w = so3_log(so3_exp(math.pi * np.array([0.0, 0.6, 0.8])))
    assert abs(abs(float(w @ [0.0, 0.6, 0.8])) - math.pi) < 1e-9


@pytest.mark.slow
def test_reset_starts_over_and_a_failed_alignment_is_counted_once(corridor):
    """``reset()`` forgets the sequence: the same frames again give the same trajectory to the last
    digit. With the accelerometer's sign flipped every attempt fails in the alignment, each counted
    once under its reason (init_failures) and never as a lost window."""
    from harness.vo.vi_init import VioFailure

    seq, frames = corridor
    est = Vio(VioConfig(), seq.camera, seq.T_imu_cam)
    first = []
    for run in range(2):
        for tf, imu in frames[:120]:
            est.step(tf, imu)
        first.append(est.result())
        est.reset()
    a, b = first
    assert a.init_frame == b.init_frame and len(a.trajectory) == len(b.trajectory) > 60
    np.testing.assert_array_equal(a.trajectory.positions, b.trajectory.positions)

    est.reset()
    for tf, imu in frames[:120]:
        est.step(tf, None if imu is None else ImuBatch(imu.t_ns, imu.gyro, -imu.accel))
    st = est.stats
    assert st.init_attempts > 0 and sum(st.init_failures.values()) == st.init_attempts, st
    assert set(st.init_failures) <= {VioFailure.SCALE.value, VioFailure.GRAVITY.value,
                                     VioFailure.SCALE_INCONSISTENT.value}, st.init_failures
    assert not st.lost and not est.warnings and est.result().init_frame is None


@pytest.fixture(scope="module")
def walk_rig():
    """A rig the back-end was never tuned on (bench/vio_matrix.py's obv_walk at 320x256): 20 fps, a
    100 Hz IMU, strong barrel distortion, the unrounded Kalibr rotation, IMU stamps carrying -0.0288 s
    (stated as the calibration), a 0.9 m/s forward walk down the corridor, clean frames."""
    from harness.datasets.synthetic import sequence as synthetic
    from harness.vo.klt import KLTConfig, KLTTracker

    seq = synthetic.SyntheticSequence(scene="corridor", trajectory="walk", frames=200, noise="clean", width=320,
                                      height=256, fps=20.0, imu_rate_hz=100.0, distortion=True, extrinsic="kalibr",
                                      imu_time_shift_s=-0.0288, speed_mps=0.9)
    return seq, _tracked(seq, KLTTracker(KLTConfig(max_features=150, min_distance=15.0), seq.T_imu_cam))


def _run_rig(rig, config=None, T_imu_cam=None, mono=False):
    seq, frames = rig
    half = OdometryConfig()  # the stages scale the pixel thresholds with the width (320 = half of 640)
    half.init_parallax_px, half.init_static_px, half.kf_parallax_px = (half.init_parallax_px / 2, half.init_static_px / 2,
                                                                       half.kf_parallax_px / 2)
    T = seq.T_imu_cam if T_imu_cam is None else T_imu_cam
    if mono:
        est = MonoOdometry(half, seq.camera, T)
    else:
        cfg = config or VioConfig()
        cfg.kf_parallax_px /= 2
        est = Vio(cfg, seq.camera, T, seq.imu_noise, half)
    for tf, imu in frames:
        est.step(tf, imu)
    gt = seq.ground_truth()
    gravity = estimate_gravity(gt, seq.T_imu_cam, concat_imu(imu for _, imu in frames))
    return evaluate_trajectory(gt, est.result().trajectory, align="sim3" if mono else "4dof",
                               gravity=None if mono else gravity)


@pytest.mark.slow
def test_vio_on_a_rig_it_was_not_tuned_on(walk_rig):
    """On the held-out walk rig the VIO stays under 0.6 % of the path with metres of scale observed
    (unaligned ATE under 0.2 m). Each simplest wrong alternative misses: the vision-only front-end has
    no scale, the VIO with the lever arm ignored is more than 15 % worse, and the VIO told that the
    stamps still carry the shift (a wrong sign of the calibration) more than 2x worse."""
    m = _run_rig(walk_rig)
    assert not m.failed and m.ate_percent < 0.6 and m.ate_unaligned_rmse < 0.2, m
    mono = _run_rig(walk_rig, mono=True)
    assert not mono.failed and mono.ate_unaligned_rmse > 5.0, mono
    seq, _ = walk_rig
    no_lever = seq.T_imu_cam.copy()
    no_lever[:3, 3] = 0.0
    lever = _run_rig(walk_rig, T_imu_cam=no_lever)
    assert lever.failed or lever.ate_rmse > 1.15 * m.ate_rmse, (lever, m)
    shifted = _run_rig(walk_rig, VioConfig(time_offset_s=0.0288))
    assert shifted.failed or shifted.ate_rmse > 2.0 * m.ate_rmse, (shifted, m)


@pytest.mark.slow
def test_save_and_load_go_on_in_the_same_world(corridor, tmp_path):
    """A robot restarting mid-run: the state saved after 150 frames and loaded into a new estimator
    keeps the trajectory so far and the last good pose; the new one initialises again, anchored there,
    and the whole trajectory stays in one world (4-DoF ATE within 2x of the uninterrupted run's, and
    the frames before the restart unchanged). A file that is not a saved state is refused in one line
    naming it."""
    from harness.errors import HarnessError

    seq, frames = corridor
    whole = Vio(VioConfig(), seq.camera, seq.T_imu_cam)
    first = Vio(VioConfig(), seq.camera, seq.T_imu_cam)
    for tf, imu in frames[:150]:
        whole.step(tf, imu)
        first.step(tf, imu)
    before = first.result()
    path = first.save(tmp_path / "vio_state.npz")
    second = Vio(VioConfig(), seq.camera, seq.T_imu_cam)
    second.load(path)
    for tf, imu in frames[150:]:
        whole.step(tf, imu)
        second.step(tf, imu)
    res = second.result()
    assert res.frames == len(frames) and res.reinitialisations == before.reinitialisations
    assert len(res.lost_frames) > 0 and res.init_frame == before.init_frame  # it initialised again after frame 150
    n = len(before.trajectory)
    np.testing.assert_array_equal(res.trajectory.t_ns[:n], before.trajectory.t_ns)
    gt = seq.ground_truth()
    gravity = estimate_gravity(gt, seq.T_imu_cam, concat_imu(imu for _, imu in frames))
    m_whole = evaluate_trajectory(gt, whole.result().trajectory, align="4dof", gravity=gravity)
    m_res = evaluate_trajectory(gt, res.trajectory, align="4dof", gravity=gravity)
    assert not m_res.failed and m_res.ate_rmse < 2.0 * m_whole.ate_rmse, (m_res, m_whole)
    bad = tmp_path / "not_a_state.npz"
    bad.write_bytes(b"garbage")
    with pytest.raises(HarnessError, match="not_a_state.npz: not a saved VIO state"):
        second.load(bad)
