"""Simulated IMU readings of a synthetic camera path (:mod:`tidy.sim.trajectories`).

* IMU frame: the camera frame rotated as on the OdomBeyondVision handheld rig
  (``T_IMU_CAM`` below, lever arm included); gyro = angular velocity of the IMU body in
  the IMU frame (rad/s); accel = specific force ``R_world_imu^T (a_imu_world - g_w)`` (m/s^2), so
  a resting IMU reads +9.81 along its world-up axis.
* IMU noise: white noise with a density (per sqrt(Hz)) plus a slowly varying bias: a constant
  drawn per seed plus three low-frequency sinusoids. A sinusoidal bias rather
  than a random walk lets any sample be computed independently, which keeps streaming simple.

The camera paths live in ``tidy`` (training renders from them); the IMU is the harness's alone.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from harness.core.sequence import ImuNoise
from tidy.sim.trajectories import GRAVITY_W, CameraPath

# Camera -> IMU, shaped like the OdomBeyondVision handheld Kalibr result (rotation rounded to an
# exact axis permutation; translation in metres).
T_IMU_CAM = np.array(
    [
        [-1.0, 0.0, 0.0, 0.02803435],
        [0.0, 0.0, -1.0, -0.06177305],
        [0.0, -1.0, 0.0, -0.09881003],
        [0.0, 0.0, 0.0, 1.0],
    ]
)

# Camera -> IMU as Kalibr estimated it on the OdomBeyondVision handheld rig (``T_ic``, unrounded):
# an arbitrary rotation a few degrees off the axis permutation above.
T_IMU_CAM_KALIBR = np.array(
    [
        [-0.999272, -0.03814874, -0.00038945, 0.02803435],
        [0.00081491, -0.01113781, -0.99993764, -0.06177305],
        [0.03814202, -0.99921, 0.01116079, -0.09881003],
        [0.0, 0.0, 0.0, 1.0],
    ]
)

EXTRINSICS: dict[str, np.ndarray] = {
    "obv_axes": T_IMU_CAM,
    "kalibr": T_IMU_CAM_KALIBR,
    "identity": np.eye(4),
}
"""Named camera -> IMU extrinsics of the simulated rig (``T_imu_cam``)."""


def rig_extrinsic(name: str, lever_arm_m: float | None = None) -> np.ndarray:
    """``T_imu_cam`` of the named extrinsic; with ``lever_arm_m`` its translation is rescaled to that
    length (0: IMU and camera share an origin; a zero translation takes the direction of
    ``obv_axes``'s)."""
    if name not in EXTRINSICS:
        raise ValueError(f"unknown extrinsic {name!r}; choose one of {sorted(EXTRINSICS)}")
    T = EXTRINSICS[name].copy()
    if lever_arm_m is not None:
        if not lever_arm_m >= 0:
            raise ValueError(f"lever_arm_m must be >= 0, got {lever_arm_m}")
        t = T[:3, 3] if np.linalg.norm(T[:3, 3]) > 0 else T_IMU_CAM[:3, 3]
        T[:3, 3] = float(lever_arm_m) * t / np.linalg.norm(t)
    return T


@dataclass(frozen=True)
class ImuNoiseConfig:
    """IMU noise (defaults: OdomBeyondVision's Kalibr densities, a consumer MEMS IMU)."""

    gyro_noise_density: float = 0.001
    """Gyro white noise, rad/s/sqrt(Hz)."""
    accel_noise_density: float = 0.01
    """Accelerometer white noise, m/s^2/sqrt(Hz)."""
    gyro_bias_sigma: float = 0.003
    """Std of the constant gyro bias per axis, rad/s."""
    accel_bias_sigma: float = 0.03
    """Std of the constant accelerometer bias per axis, m/s^2."""
    gyro_bias_wander: float = 0.001
    """Amplitude of the slow gyro bias variation, rad/s."""
    accel_bias_wander: float = 0.01
    """Amplitude of the slow accelerometer bias variation, m/s^2."""


IMU_NOISE_OFF = ImuNoiseConfig(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def scaled_bias(n: ImuNoiseConfig, scale: float) -> ImuNoiseConfig:
    """``n`` with its gyro and accelerometer biases (constant and slow) scaled by ``scale``."""
    import dataclasses

    return dataclasses.replace(n, gyro_bias_sigma=n.gyro_bias_sigma * scale, accel_bias_sigma=n.accel_bias_sigma * scale,
                               gyro_bias_wander=n.gyro_bias_wander * scale,
                               accel_bias_wander=n.accel_bias_wander * scale)  # fmt: skip


def stated_noise(n: ImuNoiseConfig) -> ImuNoise:
    """What the simulated IMU's datasheet would say: its white-noise densities, and bias random walks
    that cover its slow bias variation (amplitude ``A``, periods of 60 s or more: a rate of change
    up to ``2 pi A / 60`` per second). An ideal IMU gets small non-zero values (an estimator's
    covariances must stay positive)."""
    rate = 2.0 * np.pi / 60.0
    return ImuNoise(
        gyro_noise_density=max(n.gyro_noise_density, 1e-5),
        accel_noise_density=max(n.accel_noise_density, 1e-4),
        gyro_random_walk=max(rate * n.gyro_bias_wander, 1e-6),
        accel_random_walk=max(rate * n.accel_bias_wander, 1e-5),
        source="synthetic IMU",
    )


@dataclass
class ImuModel:
    """Ideal IMU readings of a :class:`CameraPath` plus seeded noise and bias."""

    path: CameraPath
    T_imu_cam: np.ndarray = field(default_factory=lambda: T_IMU_CAM.copy())
    noise: ImuNoiseConfig = field(default_factory=ImuNoiseConfig)
    seed: int = 0

    def __post_init__(self) -> None:
        self.R_ic = self.T_imu_cam[:3, :3]
        # IMU origin in camera coordinates: R_ic X + t_ic = 0.
        self.lever_cam = -self.R_ic.T @ self.T_imu_cam[:3, 3]
        r = np.random.default_rng([self.seed, 4242])
        n = self.noise
        self._bias = {}
        for key, sigma, wander in (
            ("gyro", n.gyro_bias_sigma, n.gyro_bias_wander),
            ("accel", n.accel_bias_sigma, n.accel_bias_wander),
        ):
            b0 = sigma * r.standard_normal(3)
            amps = wander * r.uniform(0.3, 1.0, (3, 3)) / np.sqrt(3)
            freqs = 1.0 / r.uniform(60.0, 600.0, (3, 3))
            ph = r.uniform(0, 2 * np.pi, (3, 3))
            self._bias[key] = (b0, amps, freqs, ph)

    def bias(self, key: str, t: np.ndarray) -> np.ndarray:
        """Bias of ``"gyro"`` or ``"accel"`` at times ``t`` [N] -> [N, 3]."""
        b0, amps, freqs, ph = self._bias[key]
        t = np.asarray(t, dtype=np.float64).reshape(-1, 1, 1)
        return b0[None, :] + np.sum(amps[None] * np.sin(2 * np.pi * freqs[None] * t + ph[None]), axis=2)

    def imu_state(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """True IMU body state at ``t``: position [N, 3], velocity [N, 3], ``R_world_imu`` [N, 3, 3]."""
        s = self.path.state(t)
        p = s.p + s.R @ self.lever_cam
        v = s.v + s.Rd @ self.lever_cam
        return p, v, s.R @ self.R_ic.T

    def ideal(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Noise-free gyro [N, 3] rad/s and accel [N, 3] m/s^2 in the IMU frame."""
        s = self.path.state(t)
        gyro = s.omega_cam @ self.R_ic.T
        a_imu = s.a + s.Rdd @ self.lever_cam
        R_wi = s.R @ self.R_ic.T
        accel = np.einsum("nji,nj->ni", R_wi, a_imu - GRAVITY_W[None, :])
        return gyro, accel

    def sample(self, t, rate_hz: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Noisy gyro and accel at times ``t`` [N] for a sensor sampled at ``rate_hz``."""
        gyro, accel = self.ideal(t)
        n = self.noise
        sq = np.sqrt(rate_hz)
        gyro = gyro + self.bias("gyro", t) + n.gyro_noise_density * sq * rng.standard_normal(gyro.shape)
        accel = accel + self.bias("accel", t) + n.accel_noise_density * sq * rng.standard_normal(accel.shape)
        return gyro, accel
