"""SO(3): the exponential and logarithm, the smallest rotation between two directions, the nearest
rotation to a matrix, and rotations from a gyro (the camera rotation between two frames and the image
motion it makes). Every module of the harness takes its rotation maths from here."""

from __future__ import annotations

import numpy as np

from harness.core.sequence import ImuBatch


def so3_exp(w: np.ndarray) -> np.ndarray:
    """Rodrigues: rotation vector ``[3]`` (rad) -> ``[3, 3]``."""
    th = float(np.linalg.norm(w))
    if th < 1e-12:
        return np.eye(3)
    k = w / th
    Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(th) * Kx + (1 - np.cos(th)) * Kx @ Kx


def so3_log(R: np.ndarray) -> np.ndarray:
    """Rotation matrix ``[3, 3]`` -> rotation vector ``[3]`` (rad), also near and at a half turn."""
    R = np.asarray(R, dtype=np.float64)
    c = float(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))
    th = float(np.arccos(c))
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if th < 1e-9:
        return 0.5 * w
    if th < np.pi - 1e-4:
        return th / (2.0 * np.sin(th)) * w
    # near pi: the axis is the column of R + I of largest norm (R + I = 2 k k^T at pi), signed by w
    B = R + np.eye(3)
    k = B[:, int(np.argmax(np.linalg.norm(B, axis=0)))]
    k = k / np.linalg.norm(k)
    if float(np.dot(k, w)) < 0:
        k = -k
    return th * k


def so3_angle_deg(R: np.ndarray) -> float:
    """The rotation angle of ``R`` in degrees."""
    R = np.asarray(R, dtype=np.float64)
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))))


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit vector ``a`` to unit vector ``b``."""
    v = np.cross(a, b)
    c = float(np.dot(a, b))
    s = float(np.linalg.norm(v))
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        axis = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        return so3_exp(np.pi * axis / np.linalg.norm(axis))
    return so3_exp(v / s * np.arctan2(s, c))


def gyro_rotation(imu: ImuBatch | None, t0_ns: int, t1_ns: int, T_imu_cam: np.ndarray | None = None) -> np.ndarray | None:
    """Rotation of the camera from ``t0`` to ``t1`` integrated from the gyro.

    Returns ``R_c0_c1`` ``[3, 3]`` (maps points in the camera frame at ``t1`` into the frame at
    ``t0``; a point seen at ``x0`` moves to ``x1 ~ K R_c0_c1^T K^-1 x0`` under pure rotation), or
    ``None`` without samples. Each sample's rate holds over the interval ending at its stamp (the
    batch holds samples in ``(t0, t1]``); the last sample's rate is held up to ``t1``.
    ``T_imu_cam`` (camera -> IMU) defaults to identity.
    """
    if imu is None or len(imu) == 0 or t1_ns <= t0_ns:
        return None
    t = np.asarray(imu.t_ns, dtype=np.int64)
    g = np.asarray(imu.gyro, dtype=np.float64).reshape(-1, 3)
    keep = (t > t0_ns) & (t <= t1_ns)
    t, g = t[keep], g[keep]
    if len(t) == 0:
        return None
    edges = np.concatenate([[t0_ns], t, [t1_ns]]).astype(np.float64) * 1e-9
    rates = np.vstack([g, g[-1:]])
    R = np.eye(3)
    for w, dt in zip(rates, np.diff(edges)):
        if dt > 0:
            R = R @ so3_exp(w * dt)  # R_i0_i(k+1) = R_i0_ik exp(w dt)
    if T_imu_cam is not None:
        R_ic = np.asarray(T_imu_cam, dtype=np.float64)[:3, :3]
        R = R_ic.T @ R @ R_ic
    return R


def so3_project(R: np.ndarray) -> np.ndarray:
    """The rotation nearest ``R`` ``[3, 3]`` (Frobenius norm, via the SVD, det +1).

    Products of many rotations drift off SO(3) by rounding; re-basing a window of them by a drifted
    one (``R0^T R``) compounds the drift until it overflows. Projecting after each composition keeps
    them rotations. A non-finite ``R`` is returned unchanged (the caller decides what to do).
    """
    R = np.asarray(R, dtype=np.float64)
    if not np.all(np.isfinite(R)):
        return R
    U, _, Vt = np.linalg.svd(R)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt)) or 1.0])
    return U @ D @ Vt


def rotation_flow_px(R: np.ndarray | None, fx: float, fy: float, width: int, height: int) -> float | None:
    """How far (px) the camera rotation ``R`` moves the image, at most: the pan/tilt angles times
    the focal length, plus the roll times the half diagonal; ``None`` for ``R`` None."""
    if R is None:
        return None
    R = np.asarray(R, dtype=np.float64)
    c = float(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))
    th = float(np.arccos(c))
    if th < 1e-12:
        return 0.0
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (2.0 * np.sin(th))
    w = axis * th
    return float(np.hypot(w[0] * fy, w[1] * fx) + abs(w[2]) * 0.5 * np.hypot(width, height))
