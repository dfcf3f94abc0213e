"""evaluate_trajectory / median_of_trials: known Sim(3) recovered, degenerate input fails cleanly."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from harness.core.sequence import Trajectory
from harness.errors import HarnessError
from harness.eval.trajectory import TrajectoryMetrics, evaluate_trajectory, median_of_trials


def _circle(n: int = 120, fps: float = 30.0, radius: float = 2.0) -> Trajectory:
    t = np.arange(n) / fps
    a = 2 * np.pi * t / (n / fps)
    pos = np.column_stack([radius * np.cos(a), 0.3 * np.sin(3 * a), radius * np.sin(a)])
    R = Rotation.from_euler("y", -a.reshape(-1, 1))
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = R.as_matrix()
    T[:, :3, 3] = pos
    return Trajectory.from_matrices(np.round(t * 1e9).astype(np.int64), T)


def _apply_sim3(traj: Trajectory, s: float, R: np.ndarray, t: np.ndarray) -> Trajectory:
    """World change x' = s R x + t applied to T_world_cam (rotation part R @ R_wc)."""
    T = traj.matrices()
    out = T.copy()
    out[:, :3, :3] = R @ T[:, :3, :3]
    out[:, :3, 3] = s * (T[:, :3, 3] @ R.T) + t
    return Trajectory.from_matrices(traj.t_ns, out)


def test_sim3_alignment_recovers_known_transform():
    gt = _circle()
    R = Rotation.from_euler("xyz", [20, -35, 70], degrees=True).as_matrix()
    est = _apply_sim3(gt, 0.37, R, np.array([1.0, -2.0, 5.0]))
    before = est.positions.copy()
    m = evaluate_trajectory(gt, est)
    assert not m.failed, m.reason
    assert m.ate_rmse < 1e-9
    assert m.rpe_trans_rmse < 1e-9 and m.rpe_rot_deg < 1e-6
    assert m.scale == pytest.approx(1 / 0.37, rel=1e-9)
    assert m.n_matched == len(gt) and m.coverage == 1.0
    assert m.rpe_delta_frames == 30  # about 1 s at 30 fps
    assert m.gt_length_m == pytest.approx(gt.length_m)
    np.testing.assert_array_equal(est.positions, before)  # input untouched


def test_se3_alignment_does_not_fix_scale():
    gt = _circle()
    est = _apply_sim3(gt, 0.5, np.eye(3), np.zeros(3))
    assert evaluate_trajectory(gt, est, align="se3").ate_rmse > 0.3
    assert evaluate_trajectory(gt, est, align="sim3").ate_rmse < 1e-9


def test_known_noise_gives_known_ate(rng):
    gt = _circle(n=300)
    noise = rng.normal(0, 0.01, size=gt.positions.shape)
    est = Trajectory(gt.t_ns, gt.positions + noise, gt.quats_wxyz)
    m = evaluate_trajectory(gt, est)
    # isotropic 1 cm noise per axis -> ATE RMSE about sqrt(3) cm (alignment absorbs a little)
    assert m.ate_rmse == pytest.approx(0.01 * math.sqrt(3), rel=0.1)  # statistical; the exact pin is below
    assert m.ate_percent == pytest.approx(100 * m.ate_rmse / m.gt_length_m)


def test_ate_is_the_rmse_of_the_position_errors_on_a_hand_made_case():
    """Without alignment the errors are exactly the offsets put in: four poses in five off by 1 cm,
    every fifth by 5 cm (along x, y or z in turn). RMSE sqrt((4 * 0.01^2 + 0.05^2) / 5) = 0.0240832;
    the mean (0.018) or the median (0.010) of the same errors must not pass."""
    gt = _circle(n=100)
    mags = np.where(np.arange(100) % 5 == 4, 0.05, 0.01)
    axes = np.eye(3)[np.arange(100) % 3]
    est = Trajectory(gt.t_ns, gt.positions + mags[:, None] * axes, gt.quats_wxyz)
    m = evaluate_trajectory(gt, est, align="none")
    rmse = math.sqrt((4 * 0.01**2 + 0.05**2) / 5)
    assert rmse == pytest.approx(0.0240832, abs=1e-7)
    assert m.ate_rmse == pytest.approx(rmse, rel=1e-9)
    assert m.ate_mean == pytest.approx(0.018, rel=1e-9) and m.ate_median == pytest.approx(0.01, rel=1e-9)
    assert abs(m.ate_mean - rmse) > 1e-3 and abs(m.ate_median - rmse) > 1e-3  # the pin tells them apart
    assert m.scale == 1.0 and m.coverage == 1.0


def test_partial_estimate_coverage_and_time_association():
    gt = _circle()
    sub = Trajectory(gt.t_ns[30:90] + 2_000_000, gt.positions[30:90], gt.quats_wxyz[30:90])  # +2 ms
    m = evaluate_trajectory(gt, sub, max_diff_s=0.01)
    assert not m.failed and m.n_matched == 60
    assert m.coverage == pytest.approx(0.5)
    assert evaluate_trajectory(gt, sub, max_diff_s=0.001).failed  # nothing within 1 ms
    sliver = Trajectory(gt.t_ns[-10:], gt.positions[-10:], gt.quats_wxyz[-10:])
    m = evaluate_trajectory(gt, sliver)  # e.g. initialised in the last frames: not a success
    assert m.failed and "coverage 0.08" in m.reason
    assert not evaluate_trajectory(gt, sliver, min_coverage=0.0).failed


def test_degenerate_inputs_fail_cleanly():
    gt = _circle()
    assert evaluate_trajectory(gt, None).failed
    m = evaluate_trajectory(gt, Trajectory(gt.t_ns[:2], gt.positions[:2], gt.quats_wxyz[:2]))
    assert m.failed and "2 estimated poses" in m.reason and m.label() == "Fail"
    static = Trajectory(gt.t_ns, np.zeros((len(gt), 3)), gt.quats_wxyz)
    m = evaluate_trajectory(gt, static)
    assert m.failed and "do not move" in m.reason and math.isnan(m.ate_rmse)
    with pytest.raises(HarnessError, match="unknown align"):
        evaluate_trajectory(gt, gt, align="umeyama")
    with pytest.raises(HarnessError, match="ground truth"):
        evaluate_trajectory(Trajectory(gt.t_ns[:1], gt.positions[:1], gt.quats_wxyz[:1]), gt)


def test_median_of_trials():
    ok = [TrajectoryMetrics(ate_rmse=a, scale=1.0, failed=False, n_matched=10) for a in (0.3, 0.1, 0.2)]
    fail = TrajectoryMetrics(failed=True, reason="no estimate (never initialised)")
    m = median_of_trials(ok)
    assert not m.failed and m.ate_rmse == pytest.approx(0.2) and m.n_trials == 3
    m = median_of_trials([ok[0], ok[1], fail])  # one failure of three: median of the two that worked
    assert not m.failed and m.ate_rmse == pytest.approx(0.2) and m.n_failed == 1
    m = median_of_trials([ok[0], fail, fail])  # majority failed -> Fail
    assert m.failed and "2 of 3" in m.reason and m.label() == "Fail"
    with pytest.raises(HarnessError):
        median_of_trials([])


def test_representative_trial_is_the_non_failed_one_nearest_the_median():
    from harness.stages.odometry_stage import OdometryStage

    def s(ate, failed=False):
        return {"evaluated": True, "failed": failed, "ate_rmse": math.nan if failed else ate}

    # trial 0 failed: its (empty) trajectory must not stand for the variant
    assert OdometryStage.representative_trial([s(0, True), s(0.05), s(0.03), s(0.036)]) == 3
    assert OdometryStage.representative_trial([s(0.09), s(0.02), s(0.04), s(0, True), s(0.05)]) == 2
    assert OdometryStage.representative_trial([s(0, True), s(0, True)]) == 0
    assert OdometryStage.representative_trial([{"evaluated": False}]) == 0
