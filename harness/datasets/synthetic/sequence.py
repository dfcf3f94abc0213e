"""A synthetic thermal sequence with exact ground truth: scene x trajectory x camera noise.

``SyntheticSequence("corridor", "circle", frames=300, noise="indoor_severe")`` streams
:class:`~harness.core.sequence.Frame` objects rendered on the fly (never holding more than one
frame): ``image`` is the noisy raw uint16 frame from a :class:`tidy.noise.SimulatedCamera`
(one camera per sequence, so its fixed pattern is constant across frames; with a ``noise`` key of
:data:`tidy.noise.independent.INDEP_PRESETS` it is an
:class:`~tidy.noise.independent.IndependentCamera` instead, a noise family written apart
from the training generator for held-out evidence), ``clean`` the
noise-free raw frame of the same instant, ``gt_depth`` the z-depth in metres from the same ray
cast, ``gt_pose`` ``T_world_cam``, ``imu`` the IMU samples in ``(previous frame t, this frame t]``
(the first frame gets the samples of the preceding frame interval), and ``right`` /
``clean_right`` for the optional rectified right camera (its own simulated camera and noise).

Everything is deterministic in ``seed`` (scene textures, camera fixed pattern and temporal noise,
IMU noise and bias). The world itself (scenes, camera paths, rendering) is :mod:`tidy.sim`, which
training renders from too; this module adds the noisy camera's stream, the IMU
(:mod:`harness.datasets.synthetic.imu_sim`), stereo and the ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Iterator

import numpy as np

from harness.core.sequence import CameraModel, Frame, ImuBatch, Pose, Sequence, SequenceInfo, StereoExtrinsics, Trajectory
from harness.datasets.synthetic.imu_sim import EXTRINSICS, IMU_NOISE_OFF, ImuModel, ImuNoiseConfig, rig_extrinsic, scaled_bias, stated_noise
from harness.errors import HarnessError
from tidy.errors import TidyError
from tidy.sim.render import Renderer
from tidy.sim.world import OBV_LIKE_DISTORTION, SimWorld, WorldConfig, pinhole_K

START_TIME_NS = 1_000_000_000  # frame 0 at t = 1 s on the camera clock (writers dislike t = 0)


@dataclass(frozen=True)
class SyntheticConfig:
    """Everything that defines a synthetic sequence (all plain values, so it can be saved)."""

    scene: str = "corridor"
    """Scene name: corridor, atrium or room."""
    trajectory: str = "circle"
    """Camera path: circle, linear or eight."""
    frames: int = 300
    """Number of frames."""
    noise: str = "indoor_severe"
    """A preset of tidy.noise.NOISE_PRESETS ("clean" gives image == clean), or of
    tidy.noise.independent.INDEP_PRESETS (indep_v1, indep_v1_nuc: the independent camera
    family, written apart from the training generator)."""
    seed: int = 0
    """Seeds scene textures, camera fixed pattern, temporal noise and IMU noise."""
    stereo: bool = False
    """Also render a rectified right camera."""
    fps: float = 30.0
    """Frame rate (Hz)."""
    imu_rate_hz: float = 200.0
    """IMU sample rate (Hz)."""
    width: int = 640
    """Image width (pixels); intrinsics scale with it."""
    height: int = 512
    """Image height (pixels)."""
    distortion: bool = False
    """Render through an OBV-like barrel distortion (CameraModel.dist carries it)."""
    baseline_m: float = 0.2
    """Stereo baseline (metres), right camera along +x of the left one."""
    speed_mps: float = 0.75
    """Mean walking speed (m/s)."""
    imu_noise: bool = True
    """Add IMU white noise and bias (False: ideal readings)."""
    imu_bias_scale: float = 1.0
    """Scales the simulated IMU's gyro and accelerometer biases (constant and slow parts)."""
    extrinsic: str = "obv_axes"
    """The camera -> IMU rotation (harness.datasets.synthetic.imu_sim.EXTRINSICS): obv_axes (the OBV handheld
    Kalibr result rounded to an axis permutation), kalibr (that result unrounded), identity."""
    lever_arm_m: float | None = None
    """The IMU's offset from the camera (m) along the extrinsic's own direction (None: the
    extrinsic's own; 0: none). The IMU's specific force is simulated at the IMU."""
    imu_time_shift_s: float = 0.0
    """Camera-IMU time shift the IMU stamps carry, as a Kalibr calibration states it
    (``t_imu = t_cam + shift``): the IMU samples on its own clock's grid, the sequence states the
    shift as ``imu_time_offset_s`` and delivers the stamps on the camera clock, as a reader does."""
    supersample: int = 1
    """1, or 2 for 2x2 anti-aliasing (four rays a pixel)."""
    psf_sigma_px: float = 0.5
    """Optical blur (Gaussian sigma, pixels)."""
    pattern_gain: float = 1.0
    """Scales the preset's column and row fixed pattern (offsets, column gains, column drift): 3 gives
    a camera whose static stripes dominate the image, to test trackers against. tidy.noise presets
    only: with an INDEP_PRESETS noise it must stay 1 (set the IndepCameraConfig strengths instead)."""
    temporal_gain: float = 1.0
    """Scales the preset's temporal noise (NETD and the row noise): 0.25 with ``pattern_gain`` 3 gives a
    camera whose frames, once the static pattern is removed, are nearly clean (what a denoiser after a
    pattern correction must leave alone). tidy.noise presets only, like ``pattern_gain``."""

    def world_config(self) -> WorldConfig:
        """The scene, camera path and camera of the sequence (:mod:`tidy.sim` checks them)."""
        return WorldConfig(scene=self.scene, trajectory=self.trajectory, seed=self.seed, width=self.width,
                           height=self.height, distortion=self.distortion, speed_mps=self.speed_mps,
                           supersample=self.supersample, psf_sigma_px=self.psf_sigma_px)  # fmt: skip

    def __post_init__(self) -> None:
        try:
            self.world_config()  # scene, trajectory and image size
        except TidyError as exc:
            raise HarnessError(str(exc)) from None
        from tidy.noise import NOISE_PRESETS
        from tidy.noise.independent import INDEP_PRESETS

        if self.noise not in NOISE_PRESETS and self.noise not in INDEP_PRESETS:
            raise HarnessError(f"synthetic: unknown noise preset {self.noise!r}; choose one of tidy.noise "
                               f"{sorted(NOISE_PRESETS)} or independent {sorted(INDEP_PRESETS)}")  # fmt: skip
        if self.frames < 1:
            raise HarnessError(f"synthetic: frames must be >= 1, got {self.frames}")
        if self.fps <= 0 or self.imu_rate_hz <= 0:
            raise HarnessError(f"synthetic: fps and imu_rate_hz must be positive, got {self.fps}, {self.imu_rate_hz}")
        if self.extrinsic not in EXTRINSICS:
            raise HarnessError(f"synthetic: unknown extrinsic {self.extrinsic!r}; choose one of {sorted(EXTRINSICS)}")
        if self.lever_arm_m is not None and not self.lever_arm_m >= 0:
            raise HarnessError(f"synthetic: lever_arm_m must be >= 0 or None, got {self.lever_arm_m}")
        if not (self.imu_bias_scale >= 0 and abs(self.imu_time_shift_s) < 1.0):
            raise HarnessError(f"synthetic: need imu_bias_scale >= 0 and |imu_time_shift_s| < 1 s, got "
                               f"{self.imu_bias_scale}, {self.imu_time_shift_s}")  # fmt: skip
        for key in ("pattern_gain", "temporal_gain"):
            gain = getattr(self, key)
            if not gain >= 0:
                raise HarnessError(f"synthetic: {key} must be >= 0, got {gain}")
            if self.noise in INDEP_PRESETS and self.noise not in NOISE_PRESETS and gain != 1.0:
                raise HarnessError(f"synthetic: {key} applies to tidy.noise presets only, not to the independent "
                                   f"preset {self.noise!r} (got {key}={gain:g}; leave it at 1)")  # fmt: skip


    def imu_noise_config(self) -> ImuNoiseConfig:
        """The simulated IMU's noise and bias."""
        return scaled_bias(ImuNoiseConfig(), self.imu_bias_scale) if self.imu_noise else IMU_NOISE_OFF

    def T_imu_cam(self) -> np.ndarray:
        """The rig's camera -> IMU extrinsic."""
        return rig_extrinsic(self.extrinsic, self.lever_arm_m)


def camera_noise(preset: str, pattern_gain: float = 1.0, temporal_gain: float = 1.0):
    """The :class:`tidy.noise.NoiseConfig` of ``preset`` with its column/row fixed pattern and its
    temporal noise scaled."""
    import dataclasses

    from tidy.noise import get_noise_config

    cfg = get_noise_config(preset)
    if pattern_gain != 1.0:
        g = float(pattern_gain)
        cfg = dataclasses.replace(cfg, col_offset_sigma=cfg.col_offset_sigma * g, row_offset_sigma=cfg.row_offset_sigma * g,
                                  col_gain_sigma=cfg.col_gain_sigma * g, drift_column=cfg.drift_column * g)  # fmt: skip
    if temporal_gain != 1.0:
        t = float(temporal_gain)
        cfg = dataclasses.replace(cfg, netd_mk=cfg.netd_mk * t, row_temporal_sigma=cfg.row_temporal_sigma * t)
    return cfg


def synthetic_camera(width: int = 640, height: int = 512, distortion: bool = False) -> CameraModel:
    """Pinhole intrinsics of the synthetic camera: fx = fy = 420 at 640x512, principal point
    at (320, 256), all scaled with the width (square pixels)."""
    return CameraModel(width, height, pinhole_K(width, height), OBV_LIKE_DISTORTION.copy() if distortion else np.zeros(5))


def _rot_to_quat_wxyz(R: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    xyzw = Rotation.from_matrix(R).as_quat()
    return xyzw[..., [3, 0, 1, 2]]


class SyntheticSequence(Sequence):
    """A rendered synthetic thermal sequence (see the module docstring).

    Args: the fields of :class:`SyntheticConfig` as keywords (or ``config=``).
    """

    dataset = "synthetic"
    bit_depth = 16
    has_imu = True
    has_depth = True

    def __init__(self, scene: str = "corridor", trajectory: str = "circle", frames: int = 300,
                 noise: str = "indoor_severe", seed: int = 0, stereo: bool = False, fps: float = 30.0,
                 imu_rate_hz: float = 200.0, width: int = 640, height: int = 512, distortion: bool = False,
                 config: SyntheticConfig | None = None, **extra):  # fmt: skip
        if config is None:
            config = SyntheticConfig(scene=scene, trajectory=trajectory, frames=int(frames), noise=noise, seed=int(seed),
                                     stereo=bool(stereo), fps=float(fps), imu_rate_hz=float(imu_rate_hz),
                                     width=int(width), height=int(height), distortion=bool(distortion), **extra)  # fmt: skip
        self.config = c = config
        self.n_frames = c.frames
        self.name = f"{c.scene}_{c.trajectory}"
        self.source = f"synthetic:{c.scene}/{c.trajectory}/seed={c.seed}/noise={c.noise}" + (
            f"/pattern_gain={c.pattern_gain:g}" if c.pattern_gain != 1.0 else "") + (
            f"/temporal_gain={c.temporal_gain:g}" if c.temporal_gain != 1.0 else "")
        self.camera = synthetic_camera(c.width, c.height, c.distortion)
        self.stereo = (
            StereoExtrinsics(np.eye(3), np.array([-c.baseline_m, 0.0, 0.0]), right_camera=self.camera) if c.stereo else None
        )
        self.T_imu_cam = c.T_imu_cam()
        self.imu_time_offset_s = float(c.imu_time_shift_s)
        self.world = SimWorld(c.world_config())
        self.scene, self.path = self.world.scene, self.world.path
        imu_cfg = c.imu_noise_config()
        self.imu_model = ImuModel(self.path, self.T_imu_cam, imu_cfg, seed=c.seed)
        # what the simulated IMU's datasheet says, as its cached bag's reader states it: the VIO
        # weighs its IMU factors with these, so both entry points must give the same ones
        self.imu_noise = stated_noise(imu_cfg)
        ss = np.random.SeedSequence([c.seed, 5150])
        self._cam_seeds = [int(x) for x in ss.generate_state(2)]

    # -- time -------------------------------------------------------------------------------------
    def frame_times_ns(self) -> np.ndarray:
        """Camera timestamps of all frames [N] int64 (frame 0 at 1 s)."""
        i = np.arange(self.config.frames, dtype=np.float64)
        return START_TIME_NS + np.round(i * 1e9 / self.config.fps).astype(np.int64)

    def path_time(self, t_ns) -> np.ndarray:
        """Seconds since the path's start for camera timestamps ``t_ns``."""
        return (np.asarray(t_ns, dtype=np.int64) - START_TIME_NS).astype(np.float64) * 1e-9

    def imu_times_ns(self, t_from_ns: int, t_to_ns: int) -> np.ndarray:
        """IMU sample stamps in ``(t_from_ns, t_to_ns]`` on the camera clock: the IMU samples on its own
        clock's grid ``START + k / rate``, which reads ``imu_time_shift_s`` ahead of the camera's."""
        r = self.config.imu_rate_hz
        shift = int(round(self.config.imu_time_shift_s * 1e9))
        k0 = int(np.floor((t_from_ns + shift - START_TIME_NS) * 1e-9 * r)) - 1
        k1 = int(np.ceil((t_to_ns + shift - START_TIME_NS) * 1e-9 * r)) + 1
        k = np.arange(k0, k1 + 1, dtype=np.float64)
        t = START_TIME_NS + np.round(k * 1e9 / r).astype(np.int64) - shift
        return t[(t > t_from_ns) & (t <= t_to_ns)]

    # -- geometry ---------------------------------------------------------------------------------
    def poses_at(self, t_ns) -> tuple[np.ndarray, np.ndarray]:
        """``R_world_cam`` [N, 3, 3] and camera position [N, 3] at timestamps ``t_ns``."""
        return self.world.poses(self.path_time(t_ns))

    def ground_truth(self) -> Trajectory:
        t = self.frame_times_ns()
        R, p = self.poses_at(t)
        return Trajectory(t, p, _rot_to_quat_wxyz(R))

    def imu_between(self, t_from_ns: int, t_to_ns: int, rng: np.random.Generator) -> ImuBatch:
        """IMU samples in ``(t_from_ns, t_to_ns]`` with noise drawn from ``rng``."""
        t = self.imu_times_ns(t_from_ns, t_to_ns)
        if len(t) == 0:
            return ImuBatch.empty()
        gyro, accel = self.imu_model.sample(self.path_time(t), self.config.imu_rate_hz, rng)
        return ImuBatch(t, gyro, accel)

    @property
    def renderer(self) -> Renderer:
        return self.world.renderer

    def render_clean(self, R: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Clean raw uint16 [H, W] and z-depth float32 [H, W] for camera pose ``(R_world_cam, p)``."""
        return self.world.render_clean(R, p)

    # -- streaming --------------------------------------------------------------------------------
    def frames(self, max_frames: int | None = None) -> Iterator[Frame]:
        from tidy.noise import NOISE_PRESETS, SimulatedCamera
        from tidy.noise.independent import INDEP_PRESETS, IndependentCamera

        c = self.config
        n = c.frames if max_frames is None else min(c.frames, int(max_frames))
        if c.noise in INDEP_PRESETS and c.noise not in NOISE_PRESETS:
            cfg = INDEP_PRESETS[c.noise]
            cam_l = IndependentCamera(c.height, c.width, seed=self._cam_seeds[0], config=cfg)
            cam_r = IndependentCamera(c.height, c.width, seed=self._cam_seeds[1], config=cfg) if c.stereo else None
        else:
            noise = camera_noise(c.noise, c.pattern_gain, c.temporal_gain)
            cam_l = SimulatedCamera(noise, c.height, c.width, seed=self._cam_seeds[0])
            cam_r = SimulatedCamera(noise, c.height, c.width, seed=self._cam_seeds[1]) if c.stereo else None
        times = self.frame_times_ns()
        dt_ns = int(round(1e9 / c.fps))
        baseline = np.array([c.baseline_m, 0.0, 0.0])
        for i in range(n):
            t_ns = int(times[i])
            R, p = (a[0] for a in self.poses_at(np.array([t_ns])))
            clean, depth = self.render_clean(R, p)
            t_s = t_ns * 1e-9
            image = cam_l.apply(clean, t_s)
            right = clean_right = None
            if cam_r is not None:
                clean_right, _ = self.render_clean(R, p + R @ baseline)
                right = cam_r.apply(clean_right, t_s)
            t_prev = int(times[i - 1]) if i else t_ns - dt_ns
            imu = self.imu_between(t_prev, t_ns, np.random.default_rng([c.seed, 31337, i]))
            pose = Pose(t_ns, p.copy(), _rot_to_quat_wxyz(R))
            yield Frame(index=i, t_ns=t_ns, image=image, bit_depth=16, right=right, imu=imu, gt_pose=pose,
                        gt_depth=depth, clean=clean, clean_right=clean_right)  # fmt: skip

    def info(self) -> SequenceInfo:
        """Analytic summary (renders nothing)."""
        c = self.config
        gt = self.ground_truth()
        return SequenceInfo(
            name=self.name, dataset=self.dataset, frames=c.frames, width=c.width, height=c.height, bit_depth=16,
            duration_s=float((gt.t_ns[-1] - gt.t_ns[0]) * 1e-9), gt_poses=len(gt), gt_length_m=gt.length_m,
            imu_rate_hz=c.imu_rate_hz, has_depth=True, has_stereo=c.stereo, source=self.source,
        )  # fmt: skip

    def config_dict(self) -> dict:
        """The resolved configuration as plain data (for run folders)."""
        return {f.name: getattr(self.config, f.name) for f in fields(self.config)}
