"""Trajectory alignments in closed form, for the estimators whose gauge freedom they remove.

A visual-inertial estimator observes gravity and metric scale, so its unobservable part is a
rotation about gravity (yaw) and a translation: it is aligned to the ground truth by the 4-DoF
:func:`align_position_yaw` (the convention of OpenVINS's ov_eval and rpg_trajectory_evaluation).
A vision-only estimator also leaves scale and roll/pitch free and takes a Sim(3) (evo's Umeyama).
Both frames must be z-up (gravity along -z) for the 4-DoF alignment to mean anything: the
evaluation levels a ground truth that is not by the gravity its IMU gives
(:mod:`harness.eval.gravity`) and refuses the 4-DoF ATE when none can be told.

Least squares over the associated positions ``p_gt ~ R_z(yaw) p_est + t``: with both sets centred
(``a`` the estimate, ``b`` the ground truth), ``sum b . R_z a`` is
``cos(yaw) sum(a_x b_x + a_y b_y) + sin(yaw) sum(a_x b_y - a_y b_x)`` (``z`` does not depend on
the yaw), so ``yaw = atan2(sum(a_x b_y - a_y b_x), sum(a_x b_x + a_y b_y))`` and
``t = mean(p_gt) - R_z(yaw) mean(p_est)``.
"""

from __future__ import annotations

import numpy as np

from harness.errors import HarnessError


def rot_z(yaw: float) -> np.ndarray:
    """The rotation by ``yaw`` radians about +z."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def align_position_yaw(est_xyz: np.ndarray, gt_xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(R, t)`` with ``R`` a rotation about z, minimising ``sum |gt - (R est + t)|^2``.

    ``est_xyz`` and ``gt_xyz`` are associated positions ``[N, 3]`` (N >= 2, the estimate not all at
    one point in x-y).
    """
    a = np.asarray(est_xyz, dtype=np.float64).reshape(-1, 3)
    b = np.asarray(gt_xyz, dtype=np.float64).reshape(-1, 3)
    if len(a) != len(b) or len(a) < 2:
        raise HarnessError(f"4-DoF alignment needs two or more associated positions, got {len(a)} and {len(b)}")
    ma, mb = a.mean(axis=0), b.mean(axis=0)
    ac, bc = a - ma, b - mb
    dot = float(np.sum(ac[:, 0] * bc[:, 0] + ac[:, 1] * bc[:, 1]))
    cross = float(np.sum(ac[:, 0] * bc[:, 1] - ac[:, 1] * bc[:, 0]))
    if abs(dot) < 1e-12 and abs(cross) < 1e-12:
        raise HarnessError("4-DoF alignment: the estimate does not move in x-y; the yaw is undetermined")
    R = rot_z(float(np.arctan2(cross, dot)))
    return R, mb - R @ ma


def apply_to_poses(poses: np.ndarray, R: np.ndarray, t: np.ndarray, s: float = 1.0) -> np.ndarray:
    """``T' = [s R | t] T`` for poses ``[N, 4, 4]`` (``T_world_cam``): positions ``s R p + t``,
    orientations ``R R_wc``."""
    out = np.array(poses, dtype=np.float64, copy=True)
    out[:, :3, :3] = R @ out[:, :3, :3]
    out[:, :3, 3] = s * out[:, :3, 3] @ R.T + t
    return out
