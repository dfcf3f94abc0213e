"""Visual-inertial initialisation: gyro bias, gravity, metric scale and velocities from an
up-to-scale visual trajectory and the IMU between its keyframes (the alignment of VINS-Mono,
Qin et al. 2018, section V; written from its equations).

Inputs: keyframes ``k = 0..n`` with the vision-only camera poses ``T_m_ck`` (world ``m`` = the
monocular front-end's, unknown scale) and the IMU preintegrated between consecutive ones.

1. **Gyro bias**: the rotations the camera saw, ``R_m_bi^T R_m_bj``, against the gyro's ``dR_ij(b_g)``;
   Gauss-Newton on ``b_g`` (3 unknowns, numeric Jacobian by re-integration).
2. **Velocity, gravity, scale** (linear least squares, ``3 (n + 1) + 4`` unknowns): with the IMU body
   positions ``p_bk = s p_ck + R_m_ck t_ci`` (``t_ci`` the IMU's origin in the camera frame, metres),
   each pair gives ``s (p_cj - p_ci) - v_i dt - g dt^2 / 2 = R_m_bi dp_ij + R_m_ci t_ci - R_m_cj t_ci``
   and ``v_j - v_i - g dt = R_m_bi dv_ij`` (gtsam's ``NavState.predict``: ``p_j = p_i + v_i dt + g dt^2/2
   + R_i dp_ij``).
3. **Gravity refinement**: ``|g|`` is known: ``g = G (g_hat + B w)`` normalised, ``B`` a tangent basis,
   re-solved for ``(v, w, s)`` a few times.

It fails (a :class:`Failure` with its :class:`VioFailure`) when the scale is not positive or the free ``|g|`` is more than
``gravity_tol`` from the known one: too little acceleration to observe scale, or a wrong extrinsic,
gravity sign or time offset.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from harness.core.so3 import rotation_between, so3_exp, so3_log
from harness.vo.imu_buffer import ImuBuffer


class VioFailure(str, enum.Enum):
    """Why a visual-inertial estimator did not initialise or dropped its window: one reason an
    event, shared by the alignment (:func:`align`) and the window (:class:`harness.vo.vio.Vio`)."""

    FEW_KEYFRAMES = "few_keyframes"
    """Fewer than three keyframes to align."""
    SCALE = "scale"
    """The alignment's metric scale is not positive (too little acceleration, a wrong sign)."""
    GRAVITY = "gravity"
    """The free solve's ``|g|`` is far from the known one (a wrong extrinsic, time offset or unit)."""
    SCALE_INCONSISTENT = "scale_inconsistent"
    """The window's halves disagree on the scale (a visual scale that drifts inside the window)."""
    OPTIMISATION = "optimisation"
    """The solver found the system indeterminate."""
    LANDMARKS = "landmarks"
    """Too few landmarks observed for ``max_lost_keyframes`` keyframes in a row."""
    DIVERGED = "diverged"
    """A non-finite or implausible state (speed above ``max_speed``)."""


@dataclass(frozen=True)
class Failure:
    """A :class:`VioFailure` and the numbers behind it, for the log."""

    reason: VioFailure
    detail: str = ""

    def __str__(self) -> str:
        return f"{self.reason.value}: {self.detail}" if self.detail else self.reason.value


@dataclass
class ViAlignment:
    """The result: everything in the monocular world ``m`` but metric."""

    scale: float
    gravity_m: np.ndarray  # [3], |g| = G, in the world m
    gyro_bias: np.ndarray  # [3] rad/s
    velocities_m: np.ndarray  # [n + 1, 3] IMU body velocities in m, m/s
    gravity_free_norm: float  # |g| of the unconstrained solve (the check)

    def world_rotation(self) -> np.ndarray:
        """``R_w_m``: the smallest rotation taking ``gravity_m`` to ``-z`` (a z-up world)."""
        return rotation_between(self.gravity_m / np.linalg.norm(self.gravity_m), np.array([0.0, 0.0, -1.0]))


def _delta_rotation(buf: ImuBuffer, t0: int, t1: int, bg: np.ndarray) -> np.ndarray:
    g, _a, dt = buf.intervals(t0, t1)
    R = np.eye(3)
    for w, d in zip(g, dt):
        R = R @ so3_exp((w - bg) * d)
    return R


def solve_gyro_bias(R_m_b: list[np.ndarray], t_ns: list[int], buf: ImuBuffer, iterations: int = 4) -> np.ndarray:
    """Gyro bias ``[3]`` from consecutive body rotations ``R_m_bk`` and the gyro between them."""
    bg = np.zeros(3)
    pairs = list(zip(range(len(t_ns) - 1), range(1, len(t_ns))))

    def residual(b: np.ndarray) -> np.ndarray:
        return np.concatenate([
            so3_log(_delta_rotation(buf, t_ns[i], t_ns[j], b).T @ (R_m_b[i].T @ R_m_b[j])) for i, j in pairs])

    for _ in range(iterations):
        r0 = residual(bg)
        eps = 1e-4
        J = np.column_stack([(residual(bg + eps * e) - r0) / eps for e in np.eye(3)])
        step = np.linalg.lstsq(J, -r0, rcond=None)[0]
        bg = bg + step
        if np.linalg.norm(step) < 1e-7:
            break
    return bg


def _tangent_basis(g_hat: np.ndarray) -> np.ndarray:
    a = np.array([1.0, 0.0, 0.0]) if abs(g_hat[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    b1 = np.cross(g_hat, a)
    b1 /= np.linalg.norm(b1)
    b2 = np.cross(g_hat, b1)
    return np.column_stack([b1, b2])


def align(
    T_m_c: list[np.ndarray],
    t_ns: list[int],
    buf: ImuBuffer,
    T_imu_cam: np.ndarray,
    make_pim,
    gravity: float = 9.81,
    gravity_tol: float = 0.1,
    scale_tol: float = 0.0,
) -> ViAlignment | Failure:
    """The alignment of keyframes ``T_m_c [n + 1]`` (``T_m_cam``) at ``t_ns``; a :class:`Failure` otherwise.

    ``make_pim(gyro_bias)`` returns an empty gtsam preintegration with that gyro bias (and zero
    accelerometer bias), which :meth:`ImuBuffer.integrate` fills. With ``scale_tol > 0`` the two
    halves of the window are aligned on their own too, and their scales must agree with the whole's
    within ``scale_tol`` (relative): a visual trajectory whose scale drifts inside the window, or
    one so poor that the IMU alone explains the motion (a scale near 0 passes the gravity check),
    is refused.
    """
    got = _align(T_m_c, t_ns, buf, T_imu_cam, make_pim, gravity, gravity_tol)
    n = len(T_m_c)
    if isinstance(got, Failure) or scale_tol <= 0 or n < 8:
        return got
    h = n // 2
    for part in (slice(0, h + 1), slice(h, n)):
        sub = _align(T_m_c[part], t_ns[part], buf, T_imu_cam, make_pim, gravity, gravity_tol=np.inf)
        if isinstance(sub, Failure):
            return Failure(VioFailure.SCALE_INCONSISTENT, f"a half window: {sub}")
        if abs(sub.scale - got.scale) > scale_tol * got.scale:
            return Failure(VioFailure.SCALE_INCONSISTENT,
                           f"{sub.scale:.3g} on a half window against {got.scale:.3g} on the whole")
    return got


def _align(T_m_c, t_ns, buf, T_imu_cam, make_pim, gravity, gravity_tol) -> ViAlignment | Failure:
    n = len(T_m_c)
    if n < 3:
        return Failure(VioFailure.FEW_KEYFRAMES, f"{n} keyframes (< 3)")
    R_ic, t_ic = T_imu_cam[:3, :3], T_imu_cam[:3, 3]
    R_ci = R_ic.T
    t_ci = -R_ci @ t_ic  # IMU origin in the camera frame
    R_mc = [T[:3, :3] for T in T_m_c]
    p_mc = [T[:3, 3] for T in T_m_c]
    R_mb = [R @ R_ci for R in R_mc]
    bg = solve_gyro_bias(R_mb, t_ns, buf)
    dp, dv, dts = [], [], []
    for i in range(n - 1):
        pim = make_pim(bg)
        buf.integrate(pim, t_ns[i], t_ns[i + 1])
        dp.append(np.asarray(pim.deltaPij()))
        dv.append(np.asarray(pim.deltaVij()))
        dts.append(pim.deltaTij())
    lever = [R @ t_ci for R in R_mc]

    def solve(g_fixed: np.ndarray | None, basis: np.ndarray | None):
        """Unknowns ``v [3n]``, then ``g [3]`` (or ``w [2]`` with ``g = g_fixed + basis w``), then ``s``."""
        ng = 3 if basis is None else 2
        m = 3 * n + ng + 1
        rows, rhs = [], []
        for i in range(n - 1):
            j, dt = i + 1, dts[i]
            A = np.zeros((3, m))
            A[:, 3 * i:3 * i + 3] = -dt * np.eye(3)
            gcols = -0.5 * dt * dt * (np.eye(3) if basis is None else basis)
            A[:, 3 * n:3 * n + ng] = gcols
            A[:, -1] = p_mc[j] - p_mc[i]
            b = R_mb[i] @ dp[i] + lever[i] - lever[j]
            if basis is not None:
                b = b + 0.5 * dt * dt * g_fixed
            rows.append(A)
            rhs.append(b)
            A = np.zeros((3, m))
            A[:, 3 * i:3 * i + 3] = -np.eye(3)
            A[:, 3 * j:3 * j + 3] = np.eye(3)
            A[:, 3 * n:3 * n + ng] = -dt * (np.eye(3) if basis is None else basis)
            b = R_mb[i] @ dv[i]
            if basis is not None:
                b = b + dt * g_fixed
            rows.append(A)
            rhs.append(b)
        x = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)[0]
        return x[:3 * n].reshape(n, 3), x[3 * n:3 * n + ng], float(x[-1])

    v, g, s = solve(None, None)
    g_norm = float(np.linalg.norm(g))
    if not np.isfinite(s) or s <= 0:
        return Failure(VioFailure.SCALE, f"{s:.3g} not positive")
    if not abs(g_norm - gravity) <= gravity_tol * gravity:
        return Failure(VioFailure.GRAVITY, f"|g| {g_norm:.2f} m/s^2, not within {100 * gravity_tol:.0f} % of {gravity:.2f}")
    g_hat = g / g_norm
    for _ in range(4):
        B = _tangent_basis(g_hat)
        v, w, s = solve(gravity * g_hat, gravity * B)
        g_new = gravity * g_hat + gravity * B @ w
        g_hat = g_new / np.linalg.norm(g_new)
    if not np.isfinite(s) or s <= 0:
        return Failure(VioFailure.SCALE, f"{s:.3g} not positive after the gravity refinement")
    return ViAlignment(scale=s, gravity_m=gravity * g_hat, gyro_bias=bg, velocities_m=v, gravity_free_norm=g_norm)
