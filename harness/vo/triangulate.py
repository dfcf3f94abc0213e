"""Two-view linear (DLT) triangulation with the checks both odometries apply to a new point."""

from __future__ import annotations

import math

import numpy as np


def triangulate_dlt(K: np.ndarray, uv0: np.ndarray, uv1: np.ndarray, T0_cw: np.ndarray, T1_cw: np.ndarray,
                    max_reproj_px: float, min_angle_deg: float, min_depth: float = 1e-6):
    """Linear (DLT) triangulation of ``N`` points and the mask of those passing all checks.

    ``uv0``/``uv1``: undistorted pixels ``[N, 2]`` (camera matrix ``K``, no skew); ``T0_cw``:
    ``[4, 4]`` or one per point ``[N, 4, 4]``; ``T1_cw``: ``[4, 4]`` (``T_cam_world``). Returns world
    points ``[N, 3]`` and ``good [N]``: deeper than ``min_depth`` in both cameras, reprojecting
    within ``max_reproj_px`` in both and seen under a ray angle of at least ``min_angle_deg``.
    """
    n = len(uv0)
    T0 = np.broadcast_to(np.asarray(T0_cw, np.float64), (n, 4, 4))
    T1 = np.broadcast_to(np.asarray(T1_cw, np.float64), (n, 4, 4))
    Kinv = np.linalg.inv(K)
    x0 = uv0 @ Kinv[:2, :2].T + Kinv[:2, 2]  # normalised coordinates
    x1 = uv1 @ Kinv[:2, :2].T + Kinv[:2, 2]
    P0, P1 = T0[:, :3], T1[:, :3]
    A = np.stack([
        x0[:, :1] * P0[:, 2] - P0[:, 0], x0[:, 1:] * P0[:, 2] - P0[:, 1],
        x1[:, :1] * P1[:, 2] - P1[:, 0], x1[:, 1:] * P1[:, 2] - P1[:, 1],
    ], axis=1)  # [N, 4, 4]
    Xh = np.linalg.svd(A)[2][:, -1]  # [N, 4]
    w = Xh[:, 3]
    ok = np.abs(w) > 1e-12
    X = Xh[:, :3] / np.where(ok, w, 1.0)[:, None]
    good = ok & np.all(np.isfinite(X), axis=1)
    for T, uv in ((T0, uv0), (T1, uv1)):
        Xc = np.einsum("nij,nj->ni", T[:, :3, :3], X) + T[:, :3, 3]
        z = Xc[:, 2]
        good &= z > min_depth
        proj = Xc[:, :2] / np.where(z > 1e-12, z, 1e-12)[:, None] @ K[:2, :2].T + K[:2, 2]
        good &= np.linalg.norm(proj - uv, axis=1) < max_reproj_px
    c0 = -np.einsum("nji,nj->ni", T0[:, :3, :3], T0[:, :3, 3])  # camera centres -R^T t
    c1 = -np.einsum("nji,nj->ni", T1[:, :3, :3], T1[:, :3, 3])
    r0, r1 = X - c0, X - c1
    cos = np.sum(r0 * r1, 1) / np.maximum(np.linalg.norm(r0, axis=1) * np.linalg.norm(r1, axis=1), 1e-12)
    good &= cos < math.cos(math.radians(min_angle_deg))
    return X, good
