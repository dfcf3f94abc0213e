"""The 4-DoF (position + yaw) alignment and the relative error per distance, on hand-made cases."""

import numpy as np
import pytest

from harness.errors import HarnessError
from harness.eval.alignment import align_position_yaw, apply_to_poses, rot_z
from harness.eval.relative_error import relative_errors


def rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def helix(n=200):
    u = np.linspace(0.0, 4.0 * np.pi, n)
    return np.column_stack([2.0 * np.cos(u), 1.5 * np.sin(u), 0.3 * u])


def poses(positions, rotations=None):
    T = np.tile(np.eye(4), (len(positions), 1, 1))
    T[:, :3, 3] = positions
    if rotations is not None:
        T[:, :3, :3] = rotations
    return T


def test_position_yaw_alignment_is_exact_on_a_known_yaw_and_translation():
    est = helix()
    R0, t0 = rot_z(0.7), np.array([3.0, -1.0, 0.5])
    gt = est @ R0.T + t0
    R, t = align_position_yaw(est, gt)
    np.testing.assert_allclose(R, R0, atol=1e-12)
    np.testing.assert_allclose(t, t0, atol=1e-12)
    np.testing.assert_allclose(est @ R.T + t, gt, atol=1e-12)
    # the simplest alternative, translation alone, leaves the yaw error in place
    t_only = gt.mean(axis=0) - est.mean(axis=0)
    assert np.sqrt(np.mean(np.sum((est + t_only - gt) ** 2, axis=1))) > 0.5


def test_position_yaw_alignment_cannot_remove_a_roll_error():
    from evo.core.geometry import umeyama_alignment

    est = helix()
    gt = (est @ rot_x(np.radians(5.0)).T) @ rot_z(0.3).T + np.array([1.0, 2.0, 0.0])
    R, t = align_position_yaw(est, gt)
    assert R[2, 2] == 1.0 and R[0, 2] == 0.0  # a rotation about z only
    rms_4dof = np.sqrt(np.mean(np.sum((est @ R.T + t - gt) ** 2, axis=1)))
    R3, t3, s3 = umeyama_alignment(est.T, gt.T, with_scale=True)
    rms_sim3 = np.sqrt(np.mean(np.sum((s3 * est @ R3.T + t3 - gt) ** 2, axis=1)))
    assert rms_sim3 < 1e-9  # Sim(3) absorbs the roll
    assert rms_4dof > 0.05  # 4-DoF cannot: the roll stays an error


def test_position_yaw_alignment_refuses_an_estimate_that_does_not_move():
    with pytest.raises(HarnessError, match="does not move in x-y"):
        align_position_yaw(np.zeros((5, 3)), helix(5))


def test_apply_to_poses_moves_positions_and_orientations():
    T = poses(helix(10), np.tile(rot_x(0.2), (10, 1, 1)))
    R, t = rot_z(0.5), np.array([1.0, 0.0, -2.0])
    out = apply_to_poses(T, R, t, s=2.0)
    np.testing.assert_allclose(out[:, :3, 3], 2.0 * helix(10) @ R.T + t)
    np.testing.assert_allclose(out[3, :3, :3], R @ rot_x(0.2))


def test_relative_error_is_zero_on_the_ground_truth_and_the_scale_error_in_percent():
    line = np.column_stack([np.linspace(0.0, 10.0, 101), np.zeros(101), np.zeros(101)])  # 0.1 m steps
    gt = poses(line)
    zero = relative_errors(gt, gt)
    assert zero["rpe_t_rel_pct"] == pytest.approx(0.0, abs=1e-12) and zero["rpe_r_rel_deg_per_m"] == pytest.approx(0.0, abs=1e-6)
    scaled = relative_errors(gt, poses(1.02 * line))
    assert scaled["rpe_t_rel_pct"] == pytest.approx(2.0, abs=1e-9)
    # lengths 1..5 m on a 10 m path with 0.1 m steps: 91 + 81 + 71 + 61 + 51 pairs
    assert scaled["rpe_rel_pairs"] == 91 + 81 + 71 + 61 + 51


def test_relative_error_reports_a_heading_drift_per_metre():
    z = np.linspace(0.0, 10.0, 101)
    line = np.column_stack([np.zeros(101), np.zeros(101), z])  # along z: a yaw drift leaves positions alone
    drift = np.radians(0.5)  # 0.5 degrees a metre
    est = poses(line, np.stack([rot_z(drift * d) for d in z]))
    r = relative_errors(poses(line), est)
    assert r["rpe_r_rel_deg_per_m"] == pytest.approx(0.5, rel=1e-6)
    assert r["rpe_t_rel_pct"] == pytest.approx(0.0, abs=1e-9)


def test_relative_error_refuses_unassociated_poses():
    with pytest.raises(HarnessError, match="associated"):
        relative_errors(poses(helix(5)), poses(helix(6)))
