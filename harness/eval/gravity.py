"""The ground-truth world's gravity, told by the IMU, for the alignments that assume a z-up world.

A 4-DoF (position + yaw) alignment only means something when both worlds have gravity along -z.
An estimator that observes gravity gives a z-up estimate; a ground truth need not be one (a
camera-style y-down world, the first frame of a LiDAR odometry, NED). The IMU tells which way is
down in the ground truth's world: with ``R_gtworld_imu(t)`` the ground-truth orientation carried to
the IMU through the camera-IMU extrinsic, the specific force satisfies

    R_gtworld_imu(t) f_imu(t) = a_world(t) - g_world

so over ``[t_a, t_b]``, with the IMU's velocity taken from the ground-truth positions,

    g_world = (v(t_b) - v(t_a)) / (t_b - t_a) - mean_t R_gtworld_imu(t) f_imu(t).

The mean over time of ``R f`` is a trapezoid integral over the IMU samples; ``v(t_a)`` and
``v(t_b)`` are the slopes of least-squares lines through the IMU positions of the first and last
``velocity_window_s`` (the slope of a line through samples of a smooth motion is its velocity at
their mean time, to second order, so ``t_a`` and ``t_b`` are those mean times). An accelerometer
bias ``b`` tilts the answer by at most ``|b| / 9.81`` rad (0.03 m/s^2: 0.2 deg).

:func:`estimate_gravity` returns a :class:`GravityEstimate` with a one-line ``reason`` when gravity
cannot be told (no IMU, too few samples, no orientation in the ground truth, a ``|g|`` far from
9.81, which means an inconsistent extrinsic, time base or unit), never an exception.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable

import numpy as np

from harness.core.sequence import ImuBatch, Trajectory

G_NOMINAL = 9.81  # m/s^2


@dataclass(frozen=True)
class GravityEstimate:
    """Gravity's acceleration in the ground truth's world, or why it could not be told."""

    g_world: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    """``[3]`` m/s^2, pointing down (``(0, 0, -9.81)`` in a z-up world); ``nan`` when not estimated."""
    reason: str = ""
    """Why the direction cannot be trusted, in one line; ``""`` when it can."""
    n_samples: int = 0
    """IMU samples used."""
    span_s: float = math.nan
    """Time between the two velocity estimates (s)."""
    source: str = "imu"
    """``imu`` (estimated) or ``stated`` (given by a caller who knows the world, e.g. a simulator's)."""

    @property
    def ok(self) -> bool:
        return not self.reason and bool(np.all(np.isfinite(self.g_world)))

    @property
    def magnitude(self) -> float:
        """``|g|`` in m/s^2."""
        return float(np.linalg.norm(self.g_world))

    @property
    def up(self) -> np.ndarray:
        """The world's up, ``-g / |g|`` ``[3]``."""
        return -np.asarray(self.g_world, dtype=np.float64) / self.magnitude

    @property
    def tilt_deg(self) -> float:
        """Angle between the world's up and +z, degrees (0: z-up; 90: y-down or y-up; 180: z-down)."""
        if not np.all(np.isfinite(self.g_world)) or self.magnitude == 0:
            return math.nan
        return float(np.degrees(np.arccos(np.clip(self.up[2], -1.0, 1.0))))

    def levelling(self) -> np.ndarray:
        """The smallest rotation ``[3, 3]`` that takes the world's up onto +z (so gravity onto -z);
        about the x axis when up is -z exactly (any horizontal axis would do)."""
        u = self.up
        z = np.array([0.0, 0.0, 1.0])
        axis = np.cross(u, z)
        s, c = float(np.linalg.norm(axis)), float(np.clip(u @ z, -1.0, 1.0))
        if s < 1e-12:
            return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
        k = axis / s
        K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
        return np.eye(3) + s * K + (1.0 - c) * (K @ K)  # Rodrigues

    @staticmethod
    def failed(reason: str, **kw) -> "GravityEstimate":
        return GravityEstimate(reason=reason, **kw)

    @staticmethod
    def stated(g_world=(0.0, 0.0, -G_NOMINAL)) -> "GravityEstimate":
        """A gravity the caller knows rather than estimates (a simulated world's; default z-up)."""
        return GravityEstimate(g_world=np.asarray(g_world, dtype=np.float64).reshape(3), source="stated")


def concat_imu(batches: Iterable[ImuBatch | None]) -> ImuBatch:
    """The samples of ``batches`` in one :class:`ImuBatch`, in time order, repeated stamps once."""
    bs = [b for b in batches if b is not None and len(b)]
    if not bs:
        return ImuBatch.empty()
    t = np.concatenate([np.asarray(b.t_ns, dtype=np.int64) for b in bs])
    gyro = np.concatenate([np.asarray(b.gyro, dtype=np.float64).reshape(-1, 3) for b in bs])
    accel = np.concatenate([np.asarray(b.accel, dtype=np.float64).reshape(-1, 3) for b in bs])
    t, keep = np.unique(t, return_index=True)
    return ImuBatch(t, gyro[keep], accel[keep])


def _velocity(t_s: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Slope ``[3]`` of the least-squares line through positions ``p [n, 3]`` at times ``t_s [n]``."""
    tc = t_s - t_s.mean()
    return (tc @ (p - p.mean(axis=0))) / float(tc @ tc)


def estimate_gravity(
    gt: Trajectory | None,
    T_imu_cam: np.ndarray | None,
    imu: ImuBatch | None,
    *,
    g_nominal: float = G_NOMINAL,
    g_tolerance: float = 0.1,
    min_samples: int = 10,
    min_span_s: float = 1.0,
    velocity_window_s: float = 0.5,
) -> GravityEstimate:
    """Gravity in the world of ``gt`` (``T_world_cam`` poses) from ``imu`` (specific force in the
    IMU frame, on the camera clock) through ``T_imu_cam`` (camera -> IMU); see the module docstring.

    ``g_tolerance``: the largest relative difference of ``|g|`` from ``g_nominal`` accepted.
    A velocity window holds at least 3 ground-truth poses however sparse they are.
    """
    if imu is None or len(imu) == 0:
        return GravityEstimate.failed("no IMU samples")
    if T_imu_cam is None:
        return GravityEstimate.failed("no camera-IMU extrinsic")
    if gt is None or len(gt) < 6:
        return GravityEstimate.failed(f"{0 if gt is None else len(gt)} ground-truth poses (< 6)")
    if np.any(np.diff(gt.t_ns) <= 0):
        return GravityEstimate.failed("the ground truth's stamps do not increase")
    T_cam_imu = np.linalg.inv(np.asarray(T_imu_cam, dtype=np.float64))
    T_wi = gt.matrices() @ T_cam_imu  # the IMU's poses in the ground truth's world
    t_gt = (gt.t_ns - gt.t_ns[0]).astype(np.float64) * 1e-9
    p = T_wi[:, :3, 3]

    def window(idx: np.ndarray) -> tuple[float, np.ndarray]:
        return float(t_gt[idx].mean()), _velocity(t_gt[idx], p[idx])

    n_a = max(3, int(np.searchsorted(t_gt, t_gt[0] + velocity_window_s, side="right")))
    n_b = max(3, len(t_gt) - int(np.searchsorted(t_gt, t_gt[-1] - velocity_window_s, side="left")))
    (ta, va), (tb, vb) = window(np.arange(n_a)), window(np.arange(len(t_gt) - n_b, len(t_gt)))

    t_imu = (np.asarray(imu.t_ns, dtype=np.int64) - gt.t_ns[0]).astype(np.float64) * 1e-9
    inside = (t_imu >= ta) & (t_imu <= tb)
    n = int(inside.sum())
    if n < min_samples:
        return GravityEstimate.failed(f"{n} IMU samples within the ground truth's time span (< {min_samples})",
                                      n_samples=n)
    ti = t_imu[inside]
    span = float(ti[-1] - ti[0])
    if span < min_span_s:
        return GravityEstimate.failed(f"the IMU and the ground truth overlap for {span:.2f} s (< {min_span_s:g} s)",
                                      n_samples=n, span_s=span)

    from scipy.spatial.transform import Rotation, Slerp

    rots = Rotation.from_matrix(T_wi[:, :3, :3])
    turned_gt = float(np.max((rots[0].inv() * rots).magnitude()))
    gyro = np.asarray(imu.gyro, dtype=np.float64)[inside]
    turned_gyro = float(np.sum(np.linalg.norm(gyro[:-1], axis=1) * np.diff(ti)))
    if turned_gt < 1e-6 and turned_gyro > np.radians(5.0):
        return GravityEstimate.failed(f"the ground truth has no orientation (it never rotates while the gyro "
                                      f"turns {np.degrees(turned_gyro):.0f} deg)", n_samples=n, span_s=span)
    R_wi = Slerp(t_gt, rots)(ti).as_matrix()
    f_w = np.einsum("nij,nj->ni", R_wi, np.asarray(imu.accel, dtype=np.float64)[inside])
    dt = np.diff(ti)
    mean_f = (0.5 * (f_w[1:] + f_w[:-1]) * dt[:, None]).sum(axis=0) / span
    g = (vb - va) / (tb - ta) - mean_f
    est = GravityEstimate(g_world=g, n_samples=n, span_s=float(tb - ta))
    if not np.all(np.isfinite(g)):
        return GravityEstimate.failed("non-finite gravity estimate", n_samples=n, span_s=span)
    if abs(est.magnitude - g_nominal) > g_tolerance * g_nominal:
        return GravityEstimate(g_world=g, n_samples=n, span_s=float(tb - ta), reason=(
            f"|g| = {est.magnitude:.2f} m/s^2 from the IMU and the ground-truth orientation, more than "
            f"{100 * g_tolerance:.0f} % from {g_nominal:g} (an inconsistent extrinsic, time base or unit)"))
    return est
