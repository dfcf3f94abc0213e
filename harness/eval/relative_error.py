"""Relative error over sub-trajectories of fixed length, as KITTI and rpg_trajectory_evaluation report it.

For each length ``L`` (a fraction of the ground-truth path length) and each start frame ``i``, the
end ``j`` is the first frame at least ``L`` metres further along the ground truth; the error of
the pair is ``E = (T_gt_i^-1 T_gt_j)^-1 (T_est_i^-1 T_est_j)``. Reported over all pairs of all
lengths: the mean translation error as a percentage of ``L`` (``rpe_t_rel_pct``) and the mean
rotation angle of ``E`` per metre (``rpe_r_rel_deg_per_m``). The estimate must be metric (a VIO),
or scaled first (vision-only: the Sim(3) alignment's scale). Poses are ``T_world_cam`` ``[N, 4, 4]``,
associated frame by frame.
"""

from __future__ import annotations

import numpy as np

from harness.core.so3 import so3_angle_deg

from harness.errors import HarnessError

FRACTIONS = (0.1, 0.2, 0.3, 0.4, 0.5)
"""Sub-trajectory lengths as fractions of the ground-truth path (the rpg default spans 10-50 %)."""


def _inv(T: np.ndarray) -> np.ndarray:
    R, t = T[:3, :3], T[:3, 3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ t
    return out


def relative_errors(gt: np.ndarray, est: np.ndarray, fractions: tuple[float, ...] = FRACTIONS) -> dict[str, float]:
    """``{"rpe_t_rel_pct", "rpe_r_rel_deg_per_m", "rpe_rel_pairs"}`` over the sub-trajectories."""
    gt = np.asarray(gt, dtype=np.float64)
    est = np.asarray(est, dtype=np.float64)
    if gt.shape != est.shape or gt.ndim != 3 or gt.shape[1:] != (4, 4):
        raise HarnessError(f"relative error: poses must be associated [N, 4, 4] arrays, got {gt.shape} and {est.shape}")
    steps = np.linalg.norm(np.diff(gt[:, :3, 3], axis=0), axis=1)
    dist = np.concatenate([[0.0], np.cumsum(steps)])
    total = float(dist[-1])
    if len(gt) < 2 or total <= 0.0:
        raise HarnessError("relative error: the ground truth does not move")
    t_pct, r_per_m = [], []
    for f in fractions:
        L = f * total
        for i in range(len(gt)):
            j = int(np.searchsorted(dist, dist[i] + L - 1e-9 * total, side="left"))  # rounding of the sums
            if j >= len(gt):
                break
            E = _inv(_inv(gt[i]) @ gt[j]) @ (_inv(est[i]) @ est[j])
            t_pct.append(100.0 * float(np.linalg.norm(E[:3, 3])) / L)
            r_per_m.append(so3_angle_deg(E[:3, :3]) / L)
    if not t_pct:
        raise HarnessError("relative error: no sub-trajectory of the requested lengths fits the path")
    return {"rpe_t_rel_pct": float(np.mean(t_pct)), "rpe_r_rel_deg_per_m": float(np.mean(r_per_m)),
            "rpe_rel_pairs": len(t_pct)}
