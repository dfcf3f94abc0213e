"""Sliding-window visual-inertial odometry on KLT tracks: a fixed-lag smoother on gtsam. It never sees
ground truth.

States: ``initialising`` -> ``tracking``; a dropped window (**Lost** below) goes back to
``initialising``, and the frames without a pose until it initialises again are the lost frames.

* **Initialisation**: the monocular front-end (:class:`~harness.vo.odometry.MonoOdometry`) runs on the
  tracks until its current segment spans ``init_window_s``; its poses at keyframes ``keyframe_interval_s``
  apart are aligned with the IMU (:func:`harness.vo.vi_init.align`: gyro bias, gravity, metric scale,
  velocities). The world is then z-up (gravity along ``-z``) with its origin and heading at the first
  keyframe (a re-initialised segment at the last good pose's position and heading). The front-end's
  map points, scaled, are the first landmarks. A failed alignment waits for more motion (the window
  slides on).
* **Window**: the states ``X`` (``T_world_imu``), ``V`` and ``B`` (IMU biases) of the keyframes, a
  :class:`gtsam.CombinedImuFactor` between consecutive ones (noise densities from the sequence's
  :class:`~harness.core.sequence.ImuNoise`), and a :class:`gtsam.GenericProjectionFactorCal3_S2` per
  observation of a landmark (undistorted pixels, the camera-IMU extrinsic as ``body_P_sensor``,
  Huber kernel, ``pixel_sigma``), in a fixed-lag smoother (``smoother``: ISAM2's
  :class:`gtsam.IncrementalFixedLagSmoother` by default, or :class:`gtsam.BatchFixedLagSmoother`)
  whose lag is ``window_keyframes`` keyframes (or ``window_s`` seconds when positive): older states
  and landmarks no longer observed are marginalised.
* **Keyframes**: every ``keyframe_interval_s``, or sooner when the median flow since the last one
  exceeds ``kf_parallax_px``. At a keyframe, observations of landmarks that reproject more than
  ``gate_px`` from the IMU-predicted pose are not added (outliers), and tracks without a landmark
  that have an observation in an earlier keyframe of the window are triangulated between the two
  (in front of both, within ``tri_max_reproj_px``, ray angle at least ``tri_min_angle_deg``).
* **Frames between keyframes** get the IMU prediction from the newest keyframe's estimate.
* **Output** (``output``): by default the smoother's own estimate, each keyframe as it stood when it
  left the window and the frames between keyframes moved with theirs; ``online`` gives each frame's
  pose as it was first estimated.
* **Lost**: fewer than ``min_landmarks`` landmarks observed in ``max_lost_keyframes`` keyframes in a
  row, an indeterminate system in the smoother or a non-finite or implausible state (speed above
  ``max_speed``): the window is dropped and initialisation starts again; the frames until it
  succeeds are lost. Every failure, of an initialisation attempt or of the window, passes one step
  (``_fail``) with one :class:`~harness.vo.vi_init.VioFailure` and is counted once.
* **State in the open**: :meth:`Vio.reset` starts a new sequence; :meth:`Vio.save` /
  :meth:`Vio.load` (``state_dict``) keep the trajectory, the counters and the last good pose across a
  restart, which then initialises again in the same world; ``stats`` and ``warnings`` count what
  happened.
* **Parts**: the smoother and its lag are :class:`~harness.vo.vio_window.SmootherWindow`, the
  keyframes' observations and the landmarks :class:`~harness.vo.vio_features.FeatureManager`, the
  initial alignment :mod:`harness.vo.vi_init`; this module builds the graph and decides.

The IMU samples are corrected by ``time_offset_s`` (``t_stamp = t_true + offset``) when they arrive
(:class:`~harness.vo.imu_buffer.ImuBuffer`). Randomness is the front-end's (seeded); the smoother is
deterministic.
"""

from __future__ import annotations

import math
from collections import Counter, deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from harness.core.sequence import CameraModel, ImuBatch, ImuNoise
from harness.core.tracks import OUTLIER
from harness.errors import HarnessError
from harness.vo.imu_buffer import ImuBuffer
from harness.vo.odometry import MonoOdometry, OdometryConfig, OdometryResult, trajectory_of
from harness.vo.triangulate import triangulate_dlt
from harness.vo.vi_init import Failure, ViAlignment, VioFailure, align
from harness.vo.vio_features import FeatureManager
from harness.vo.vio_window import SmootherWindow


@dataclass
class VioConfig:
    """Back-end parameters; pixel values refer to the undistorted full-resolution image."""

    keyframe_interval_s: float = 0.1
    """Longest time between keyframes (s)."""
    kf_parallax_px: float = 20.0
    """Median flow since the last keyframe that makes a keyframe sooner (px)."""
    window_keyframes: int = 8
    """The smoother's lag in keyframes (used when ``window_s`` is 0)."""
    window_s: float = 0.0
    """The smoother's lag in seconds (0: ``window_keyframes``)."""
    smoother: str = "isam2"
    """``isam2`` (:class:`gtsam.IncrementalFixedLagSmoother`) or ``batch``
    (:class:`gtsam.BatchFixedLagSmoother`, Levenberg-Marquardt over the whole window)."""
    lm_iterations: int = 1
    """``batch``: Levenberg-Marquardt iterations per keyframe (warm-started); ``isam2``: extra
    ``update()`` calls per keyframe beyond the first."""
    pixel_sigma: float = 1.0
    """Projection noise (px); with ``pixel_sigma_auto`` the value until an initialisation estimates it."""
    pixel_sigma_auto: bool = False
    """Estimate the projection noise at each initialisation from the initial bundle adjustment's
    reprojection errors (their median, as a Gaussian's, corrected for the degrees of freedom), so
    tracks of any camera and denoiser are weighed by their own accuracy against the IMU rather
    than by one ``pixel_sigma`` for all."""
    pixel_sigma_min: float = 0.15
    pixel_sigma_max: float = 2.0
    """Bounds of the projection noise that ``pixel_sigma_auto`` estimates (px)."""
    huber_k: float = 1.5
    """Huber threshold in units of ``pixel_sigma``."""
    gate_px: float = 10.0
    """Observations farther than this from the predicted projection are not added (px)."""
    tri_min_angle_deg: float = 1.0
    tri_max_reproj_px: float = 2.0
    min_depth_m: float = 0.1
    landmark_prior_m: float = 10.0
    """Std of a weak prior on each new landmark at its triangulated position (m): keeps a point seen
    under little parallax determined (its depth information can be near zero) at no visible bias."""
    min_landmarks: int = 12
    """Fewer landmarks observed in a keyframe: a lost keyframe."""
    max_lost_keyframes: int = 3
    """Lost keyframes in a row before re-initialising."""
    max_speed: float = 20.0
    """A keyframe speed above this (m/s) is a divergence: re-initialise."""
    init_window_s: float = 1.5
    """The monocular segment needed before the visual-inertial alignment (s)."""
    output: str = "smoothed"
    """The trajectory :meth:`Vio.result` reports: ``smoothed``, each keyframe at its last estimate
    before it left the window (or at the end), the frames between keyframes moved with theirs (the
    fixed-lag smoother's own output, a window late); ``online``, each frame's pose when it was
    estimated (what a robot's controller reads in real time)."""
    init_min_keyframes: int = 6
    init_keyframe_interval_s: float = 0.1
    """Time between the keyframes of the initial window (s)."""
    init_iterations: int = 30
    """Levenberg-Marquardt iterations of the initial window's bundle adjustment (the alignment's
    estimate refined jointly with the IMU)."""
    gravity: float = 9.81
    """Gravity's magnitude (m/s^2); the world is z-up, so the estimator's gravity is ``(0, 0, -gravity)``."""
    gravity_tol: float = 0.1
    """Largest relative error of the alignment's free ``|g|`` (a larger one fails the attempt)."""
    init_scale_tol: float = 0.5
    """The scales of the alignment's half windows must agree with the whole's within this (relative)."""
    use_accel: bool = True
    """False: the accelerometer is ignored (zero readings, huge covariance); scale is then the
    front-end's and gravity unknown (an ablation, not a mode to run)."""
    time_offset_s: float = 0.0
    """Camera-IMU time offset still in the data, ``t_imu_stamp = t_true + offset`` (s); the readers
    remove the calibrated one already."""
    imu_interpolation: str = "hold"
    """How the IMU is integrated between samples (:class:`~harness.vo.imu_buffer.ImuBuffer`):
    ``linear`` (midpoint of the linearly interpolated samples) or ``hold`` (zero-order hold)."""
    integration_sigma: float = 1e-4
    bias_prior_gyro: float = 0.01
    """Prior std of the gyro bias at initialisation (rad/s)."""
    bias_prior_accel: float = 0.1
    """Prior std of the accelerometer bias at initialisation (m/s^2)."""


@dataclass
class VioStats:
    """Counters of what the back-end did and how long its keyframe updates took."""

    keyframes: int = 0
    update_ms: list[float] = field(default_factory=list)
    landmarks_per_kf: list[int] = field(default_factory=list)
    init_attempts: int = 0
    init_failures: Counter = field(default_factory=Counter)
    """Failed initialisation attempts by :class:`~harness.vo.vi_init.VioFailure` value."""
    lost: Counter = field(default_factory=Counter)
    """Windows dropped while tracking, by :class:`~harness.vo.vi_init.VioFailure` value."""
    pixel_sigma: list[float] = field(default_factory=list)
    """The projection noise estimated at each initialisation (``pixel_sigma_auto``; px)."""


class _State:
    """The newest keyframe's estimate: ``T_world_imu``, velocity, bias (gtsam objects)."""

    def __init__(self, pose, vel: np.ndarray, bias) -> None:
        self.pose, self.vel, self.bias = pose, np.asarray(vel, np.float64), bias


class Vio:
    """Feed :meth:`step` once per frame with the tracker's output and the frame's IMU batch; read :meth:`result`."""

    def __init__(self, config: VioConfig | None = None, camera: CameraModel | None = None,
                 T_imu_cam: np.ndarray | None = None, imu_noise: ImuNoise | None = None,
                 front_end: OdometryConfig | None = None) -> None:
        import gtsam

        if camera is None:
            raise HarnessError("Vio: a CameraModel is required")
        if T_imu_cam is None:
            raise HarnessError("Vio: the camera-IMU extrinsic T_imu_cam is required (a sequence without an IMU "
                               "takes the vision-only pipeline 'vo')")
        self.gtsam = gtsam
        self.config = config or VioConfig()
        if self.config.output not in ("smoothed", "online"):
            raise HarnessError(f"vio: unknown output {self.config.output!r}; valid: smoothed, online")
        if self.config.imu_interpolation not in ("hold", "linear"):
            raise HarnessError(f"vio: unknown imu_interpolation {self.config.imu_interpolation!r}; valid: hold, linear")
        self.camera = camera
        self.T_imu_cam = np.asarray(T_imu_cam, np.float64)
        self.body_P_cam = gtsam.Pose3(self.T_imu_cam)
        self.cal = gtsam.Cal3_S2(camera.fx, camera.fy, 0.0, camera.cx, camera.cy)
        self.noise = imu_noise or ImuNoise()
        self.front_cfg = front_end or OdometryConfig()
        self._pim_params = self._make_params()
        self.reset()

    # ---------------------------------------------------------------- set-up
    def _make_params(self):
        g, cfg, n = self.gtsam, self.config, self.noise
        p = g.PreintegrationCombinedParams.MakeSharedU(cfg.gravity)
        acc = n.accel_noise_density if cfg.use_accel else 1e3
        p.setAccelerometerCovariance(np.eye(3) * acc ** 2)
        p.setGyroscopeCovariance(np.eye(3) * n.gyro_noise_density ** 2)
        p.setIntegrationCovariance(np.eye(3) * cfg.integration_sigma ** 2)
        p.setBiasAccCovariance(np.eye(3) * n.accel_random_walk ** 2)
        p.setBiasOmegaCovariance(np.eye(3) * n.gyro_random_walk ** 2)
        return p

    def _pim(self, bias):
        return self.gtsam.PreintegratedCombinedMeasurements(self._pim_params, bias)

    def _start_init(self) -> None:
        self._mono = MonoOdometry(self.front_cfg, self.camera, self.T_imu_cam)
        self._init_obs: deque = deque()  # (frame, t_ns, ids, uv) since the front-end started
        self._window: SmootherWindow | None = None
        self._fm = FeatureManager()
        self._last: _State | None = None
        self._last_kf_uv: tuple[np.ndarray, np.ndarray] | None = None
        self._lost_kf = 0
        self._k = -1
        self._pim_run = None
        self._pim_t = 0

    # ---------------------------------------------------------------- public API
    def step(self, tf, imu: ImuBatch | None = None) -> np.ndarray | None:
        """Process one :class:`~harness.core.tracks.TrackFrame`; returns its ``T_world_cam`` or ``None``."""
        self._frame += 1
        self.buf.add(imu)
        t = int(tf.t_ns)
        live = tf.status != OUTLIER
        ids = np.asarray(tf.ids[live], np.int64)
        uv = np.asarray(tf.pts_undist[live], np.float64)
        T_wc = None
        if self._state == "initialising":
            T_wc = self._initialise(tf, imu, t, ids, uv)
        else:
            T_wc = self._track(t, ids, uv)
        if T_wc is not None:
            self._poses[self._frame] = (t, T_wc)
            if self._state == "tracking" and self._frame not in self._anchor_of and self._k in self._fm.frame_of:
                self._anchor_of[self._frame] = self._fm.frame_of[self._k]
        elif self._init_frame is not None:
            self._lost.append(self._frame)
        return T_wc

    def reset(self) -> None:
        """Forget everything: the window, the trajectory so far, the counters and the IMU held; the
        next :meth:`step` starts a new sequence (the configuration, camera and extrinsic stay)."""
        self.buf = ImuBuffer(self.config.time_offset_s, self.config.use_accel, self.config.imu_interpolation)
        self.stats = VioStats()
        self.warnings = Counter()
        self._frame = -1
        self._state = "initialising"
        self._poses, self._smoothed, self._anchor_of = {}, {}, {}
        self._lost, self._segments = [], []
        self._init_frame, self._reinit, self._anchor = None, 0, None
        self._set_pixel_sigma(self.config.pixel_sigma)
        self._start_init()

    def state_dict(self) -> dict:
        """What a restart needs to go on in the same world: the trajectory so far (as :meth:`result`
        reports it), the frames lost, the counters and the last good pose. The window itself (the smoother, its marginals and
        landmarks) is not kept: after :meth:`load_state_dict` the estimator initialises again,
        anchored at that pose, as after a lost window."""
        poses = self._poses if self.config.output == "online" else self._smoothed_poses()
        frames = sorted(poses)
        anchor = self._last_good_anchor()
        return {
            "format": "tidy-harness-vio-state-v1",
            "frame": int(self._frame), "init_frame": self._init_frame, "reinit": int(self._reinit),
            "segments": [int(f) for f in self._segments], "lost": [int(f) for f in self._lost],
            "pixel_sigma": float(self.pixel_sigma),
            "pose_frames": np.asarray(frames, np.int64),
            "pose_t_ns": np.asarray([poses[f][0] for f in frames], np.int64),
            "pose_T": np.asarray([poses[f][1] for f in frames], np.float64).reshape(-1, 4, 4),
            "anchor": None if anchor is None else [*map(float, anchor[0]), float(anchor[1])],
        }

    def load_state_dict(self, d: dict) -> None:
        """Go on from :meth:`state_dict`'s ``d``: the next :meth:`step` is frame ``d["frame"] + 1``."""
        if d.get("format") != "tidy-harness-vio-state-v1":
            raise HarnessError(f"vio: not a saved VIO state (format {d.get('format')!r})")
        self.reset()
        self._frame = int(d["frame"])
        self._init_frame = None if d["init_frame"] is None else int(d["init_frame"])
        self._reinit, self._segments, self._lost = int(d["reinit"]), list(d["segments"]), list(d["lost"])
        self._poses = {int(f): (int(t), np.asarray(T, np.float64))
                       for f, t, T in zip(d["pose_frames"], d["pose_t_ns"], d["pose_T"])}
        a = d.get("anchor")
        self._anchor = None if a is None else (np.asarray(a[:3], np.float64), float(a[3]))
        self._set_pixel_sigma(float(d["pixel_sigma"]))

    def save(self, path) -> Path:
        """Write :meth:`state_dict` to ``path`` (.npz), atomically (temporary name, then rename)."""
        from tidy.fileio import save_state_npz

        return save_state_npz(Path(path), self.state_dict())

    def load(self, path) -> None:
        """Go on from a state written by :meth:`save`."""
        import json

        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                d = json.loads(str(z["meta"]))
                for k in ("pose_frames", "pose_t_ns", "pose_T"):
                    d[k] = z[k]
        except (OSError, KeyError, ValueError) as exc:
            raise HarnessError(f"{path}: not a saved VIO state ({exc})") from None
        try:
            self.load_state_dict(d)
        except HarnessError as exc:
            raise HarnessError(f"{path}: {exc}") from None

    def window(self) -> tuple[int, int]:
        """``(keyframes, landmarks)`` in the smoother's window now."""
        return len(self._fm.keyframes), len(self._fm.landmarks)

    def result(self) -> OdometryResult:
        lost = sorted(set(self._lost) - set(self._poses))
        poses = self._poses if self.config.output == "online" else self._smoothed_poses()
        return OdometryResult(trajectory=trajectory_of(poses), init_frame=self._init_frame, lost_frames=lost,
                              reinitialisations=self._reinit, status=self._state, frames=self._frame + 1,
                              keyframes=self.stats.keyframes, map_points=len(self._fm.landmarks),
                              segments=list(self._segments), warnings=dict(self.warnings))

    def _smoothed_poses(self) -> dict[int, tuple[int, np.ndarray]]:
        """Every posed frame moved with its keyframe from that keyframe's online to its smoothed pose."""
        out = {}
        for f, (t, T) in self._poses.items():
            a = self._anchor_of.get(f)
            if a is not None and a in self._smoothed and a in self._poses:
                T = self._smoothed[a] @ np.linalg.inv(self._poses[a][1]) @ T
            out[f] = (t, T)
        return out

    # ---------------------------------------------------------------- initialisation
    def _initialise(self, tf, imu, t: int, ids: np.ndarray, uv: np.ndarray) -> np.ndarray | None:
        cfg = self.config
        self._mono.step(tf, self.buf.shifted(imu))
        self._init_obs.append((self._frame, t, ids, uv))
        if self._mono.state != "initialising":  # the alignment looks back init_window_s at most
            horizon = t - int((cfg.init_window_s + 1.0) * 1e9)
            while self._init_obs[0][1] < horizon:
                self._init_obs.popleft()
        self.buf.trim(self._init_obs[0][1])
        start = self._mono.segment_start
        if self._mono.state != "tracking" or start is None:
            if self._mono.state == "initialising":
                # nothing posed: keep only what a future reference frame can be
                while len(self._init_obs) > self.front_cfg.init_max_frames + 2:
                    self._init_obs.popleft()
            return None
        have = {f for f, *_ in self._init_obs}
        poses = {f: p for f, p in self._mono.poses(since=max(start, self._init_obs[0][0])).items() if f in have}
        posed = sorted(poses)
        if not posed:
            return None
        if (poses[posed[-1]][0] - poses[posed[0]][0]) * 1e-9 < cfg.init_window_s:
            return None
        # keyframes: the newest frame, then back in steps of init_keyframe_interval_s, over init_window_s
        kfs = [posed[-1]]
        for f in reversed(posed[:-1]):
            if (poses[kfs[-1]][0] - poses[f][0]) * 1e-9 >= cfg.init_keyframe_interval_s - 1e-6:
                kfs.append(f)
            if (poses[kfs[0]][0] - poses[f][0]) * 1e-9 >= cfg.init_window_s:
                break
        kfs.reverse()
        if len(kfs) < max(3, cfg.init_min_keyframes):
            return None
        self.stats.init_attempts += 1
        T_m_c = [poses[f][1] for f in kfs]
        t_kf = [poses[f][0] for f in kfs]
        if cfg.use_accel:
            got = align(T_m_c, t_kf, self.buf, self.T_imu_cam, self._bias_pim, cfg.gravity, cfg.gravity_tol,
                        cfg.init_scale_tol)
        else:
            got = ViAlignment(1.0, np.array([0.0, 0.0, -cfg.gravity]), np.zeros(3), np.zeros((len(kfs), 3)), math.nan)
        if isinstance(got, Failure):
            self._fail(got, tracking=False)
            return None
        try:
            self._start_window(got, kfs, poses)
        except RuntimeError as exc:  # gtsam: an indeterminate system
            self._fail(Failure(VioFailure.OPTIMISATION, str(exc).splitlines()[0][:60]), tracking=False)
            return None
        self._state = "tracking"
        if self._init_frame is None:
            self._init_frame = self._frame
        self._segments.append(kfs[0])
        return self._poses.get(self._frame, (0, None))[1]

    def _bias_pim(self, bg: np.ndarray):
        return self._pim(self.gtsam.imuBias.ConstantBias(np.zeros(3), np.asarray(bg, np.float64)))

    def _world_transform(self, al: ViAlignment, T_m_c0: np.ndarray):
        """``(s, R_w_m, t)``: world point = ``R_w_m (s x_m) + t``; the first keyframe's body at the
        anchor (origin, or the last good pose) and the anchor's heading."""
        R_wm = al.world_rotation()
        T_m_b0 = T_m_c0 @ np.linalg.inv(self.T_imu_cam)
        p_b0 = al.scale * T_m_c0[:3, 3] + T_m_c0[:3, :3] @ (np.linalg.inv(self.T_imu_cam)[:3, 3])
        R_wb0 = R_wm @ T_m_b0[:3, :3]
        pos, yaw = (np.zeros(3), None) if self._anchor is None else self._anchor
        if yaw is not None:
            dyaw = yaw - _yaw(R_wb0)
            c, s = math.cos(dyaw), math.sin(dyaw)
            R_wm = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ R_wm
        return al.scale, R_wm, pos - R_wm @ p_b0

    def _start_window(self, al: ViAlignment, kfs: list[int], poses: dict) -> None:
        g = self.gtsam
        X, V, B, L = g.symbol_shorthand.X, g.symbol_shorthand.V, g.symbol_shorthand.B, g.symbol_shorthand.L
        cfg = self.config
        s, R_wm, t_wm = self._world_transform(al, poses[kfs[0]][1])
        T_ci = np.linalg.inv(self.T_imu_cam)

        def to_world_cam(T_m_c: np.ndarray) -> np.ndarray:
            T = np.eye(4)
            T[:3, :3] = R_wm @ T_m_c[:3, :3]
            T[:3, 3] = R_wm @ (s * T_m_c[:3, 3]) + t_wm
            return T

        self._window = win = SmootherWindow(g, cfg)
        fm = self._fm
        fm.reset()
        graph, values, stamps = g.NonlinearFactorGraph(), g.Values(), {}
        bias0 = g.imuBias.ConstantBias(np.zeros(3), al.gyro_bias)
        obs_by_frame = {f: (ids, uv) for f, _t, ids, uv in self._init_obs}
        for j, f in enumerate(kfs):
            k = j
            T_wb = to_world_cam(poses[f][1]) @ T_ci
            values.insert(X(k), g.Pose3(T_wb))
            values.insert(V(k), R_wm @ al.velocities_m[j])
            values.insert(B(k), bias0)
            ids, uv = obs_by_frame[f]
            fm.add_keyframe(k, poses[f][0], f, {int(i): u for i, u in zip(ids, uv)})
            if j == 0:
                graph.add(g.PriorFactorPose3(X(k), g.Pose3(T_wb), g.noiseModel.Diagonal.Sigmas(
                    np.array([0.01, 0.01, 0.01, 1e-3, 1e-3, 1e-3]))))
                graph.add(g.PriorFactorVector(V(k), R_wm @ al.velocities_m[j], g.noiseModel.Isotropic.Sigma(3, 0.5)))
                graph.add(g.PriorFactorConstantBias(B(k), bias0, g.noiseModel.Diagonal.Sigmas(
                    np.array([cfg.bias_prior_accel] * 3 + [cfg.bias_prior_gyro] * 3))))
            else:
                if j == 1 and not cfg.use_accel:  # nothing observes scale: the front-end's, pinned
                    graph.add(g.PriorFactorPose3(X(k), g.Pose3(T_wb), g.noiseModel.Diagonal.Sigmas(
                        np.array([1.0, 1.0, 1.0, 1e-3, 1e-3, 1e-3]))))
                pim = self._pim(bias0)
                self.buf.integrate(pim, poses[kfs[j - 1]][0], poses[f][0])
                graph.add(g.CombinedImuFactor(X(k - 1), V(k - 1), X(k), V(k), B(k - 1), B(k), pim))
            st = win.stamp(k, poses[f][0])
            stamps.update({X(k): st, V(k): st, B(k): st})
        # the front-end's map points, scaled into the world, observed in two or more keyframes
        obs_init: list[tuple[np.ndarray, int, int]] = []  # (uv, keyframe, track id)
        cams = {k: to_world_cam(poses[f][1]) for k, f in enumerate(kfs)}
        for i, x_m in self._mono.map_points().items():
            xw = R_wm @ (s * x_m) + t_wm
            seen = [(k, u) for k, u in fm.seen_by(i) if _reproj(self.camera.K, cams[k], xw, u) < 3.0 * cfg.tri_max_reproj_px]
            if len(seen) < 2:
                continue
            values.insert(L(i), xw)
            graph.add(self._landmark_prior(L(i), xw))
            obs_init.extend((u, k, i) for k, u in seen)
            stamps[L(i)] = win.stamp(seen[-1][0], fm.keyframes[seen[-1][0]][1])
            fm.landmarks.add(i)
        self._k = len(kfs) - 1
        # a visual-inertial bundle adjustment of the window (the alignment's scale from noisy
        # visual poses is biased low), then the smoother takes the refined values; with
        # pixel_sigma_auto the tracks' own noise, read off its residuals, weighs them
        lm = g.LevenbergMarquardtParams()
        lm.setMaxIterations(int(cfg.init_iterations))
        values = g.LevenbergMarquardtOptimizer(self._with_projections(graph, obs_init), values, lm).optimize()
        if cfg.pixel_sigma_auto and obs_init:
            sigma = self._pixel_sigma_from(values, obs_init)
            self.stats.pixel_sigma.append(sigma)
            if abs(sigma - self.pixel_sigma) > 0.2 * self.pixel_sigma:
                self._set_pixel_sigma(sigma)
                values = g.LevenbergMarquardtOptimizer(self._with_projections(graph, obs_init), values, lm).optimize()
        graph = self._with_projections(graph, obs_init)
        self._read_back(win.update(graph, values, stamps, extra=0), len(fm.landmarks))
        # the segment's frames: keyframes from the bundle adjustment, each other frame at its
        # front-end motion (scaled) from the keyframe before it
        opt = {f: values.atPose3(X(k)).matrix() @ self.T_imu_cam for k, f in enumerate(kfs)}
        for f, (tf_ns, T_m_c) in poses.items():
            before = [a for a in opt if a <= f]
            if f > kfs[-1] or not before:
                continue
            a = before[-1]
            rel = np.linalg.inv(poses[a][1]) @ T_m_c
            rel[:3, 3] *= s
            self._poses[f] = (tf_ns, opt[a] @ rel)
            self._anchor_of[f] = a
        self._last_kf_uv = (obs_by_frame[kfs[-1]][0].copy(), obs_by_frame[kfs[-1]][1].copy())
        self._init_obs.clear()

    def _with_projections(self, graph, obs: list[tuple[np.ndarray, int, int]]):
        """A copy of ``graph`` plus a projection factor per observation ``(uv, keyframe, track id)``."""
        g = self.gtsam
        out = g.NonlinearFactorGraph()
        out.push_back(graph)
        for u, k, i in obs:
            out.add(self._proj(u, g.symbol_shorthand.X(k), g.symbol_shorthand.L(i)))
        return out

    def _pixel_sigma_from(self, values, obs: list[tuple[np.ndarray, int, int]]) -> float:
        """The tracks' pixel noise from the reprojection errors at the adjusted ``values``: for a 2-D
        Gaussian the median error is ``sigma sqrt(2 ln 2)`` (robust to the outliers the Huber kernel
        takes), corrected for the degrees of freedom the adjustment used, clipped to
        ``[pixel_sigma_min, pixel_sigma_max]``."""
        g, cfg = self.gtsam, self.config
        err = [_reproj(self.camera.K, values.atPose3(g.symbol_shorthand.X(k)).matrix() @ self.T_imu_cam,
                       values.atPoint3(g.symbol_shorthand.L(i)), u) for u, k, i in obs]
        # the adjustment fitted 3 coordinates a landmark and 6 a keyframe to these errors: scale the
        # median up by the residual's degrees of freedom
        n = 2 * len(obs)
        dof = n - 3 * len({i for _u, _k, i in obs}) - 6 * len({k for _u, k, _i in obs})
        sigma = float(np.median(err)) / math.sqrt(2.0 * math.log(2.0)) * math.sqrt(n / max(dof, 0.25 * n))
        return float(np.clip(sigma, cfg.pixel_sigma_min, cfg.pixel_sigma_max))

    def _set_pixel_sigma(self, sigma: float) -> None:
        g, cfg = self.gtsam, self.config
        self.pixel_sigma = float(sigma)
        self._px_noise = g.noiseModel.Robust.Create(g.noiseModel.mEstimator.Huber.Create(cfg.huber_k),
                                                    g.noiseModel.Isotropic.Sigma(2, self.pixel_sigma))

    def _proj(self, uv: np.ndarray, xk: int, lk: int):
        return self.gtsam.GenericProjectionFactorCal3_S2(np.asarray(uv, np.float64).reshape(2, 1), self._px_noise,
                                                         xk, lk, self.cal, False, False, self.body_P_cam)

    def _landmark_prior(self, key: int, x: np.ndarray):
        g = self.gtsam
        return g.PriorFactorPoint3(key, np.asarray(x, np.float64), g.noiseModel.Isotropic.Sigma(3, self.config.landmark_prior_m))

    def _read_back(self, dt_s: float, n_obs: int) -> None:
        g = self.gtsam
        est = self._window.estimate()
        k = self._k
        self._last = _State(est.atPose3(g.symbol_shorthand.X(k)), est.atVector(g.symbol_shorthand.V(k)),
                            est.atConstantBias(g.symbol_shorthand.B(k)))
        self._pim_run = self._pim(self._last.bias)
        fm = self._fm
        self._pim_t = fm.keyframes[-1][1]
        fm.prune(self._window.alive(), g.symbol_shorthand.X, g.symbol_shorthand.L)
        for kk, _tt in fm.keyframes:
            self._smoothed[fm.frame_of[kk]] = est.atPose3(g.symbol_shorthand.X(kk)).matrix() @ self.T_imu_cam
        self._est = est
        self.stats.keyframes += 1
        self.stats.update_ms.append(1e3 * dt_s)
        self.stats.landmarks_per_kf.append(int(n_obs))
        self.buf.trim(self._pim_t)

    # ---------------------------------------------------------------- tracking
    def _predict(self, t: int):
        """NavState at ``t`` from the newest keyframe's estimate and the running preintegration."""
        g = self.gtsam
        self.buf.integrate(self._pim_run, self._pim_t, t)
        self._pim_t = t
        return self._pim_run.predict(g.NavState(self._last.pose, self._last.vel), self._last.bias)

    def _track(self, t: int, ids: np.ndarray, uv: np.ndarray) -> np.ndarray | None:
        cfg = self.config
        nav = self._predict(t)
        T_wb = nav.pose().matrix()
        if not self._is_keyframe(t, ids, uv):
            return T_wb @ self.T_imu_cam
        try:
            T_wb = self._keyframe(t, ids, uv, nav)
        except RuntimeError as exc:  # gtsam: an indeterminate system
            self._fail(Failure(VioFailure.OPTIMISATION, str(exc).splitlines()[0][:60]), tracking=True)
            return None
        if isinstance(T_wb, Failure):
            self._fail(T_wb, tracking=True)
            return None
        if T_wb is None:
            self._lost_kf += 1
            if self._lost_kf >= cfg.max_lost_keyframes:
                self._fail(Failure(VioFailure.LANDMARKS, f"{cfg.max_lost_keyframes} keyframes"), tracking=True)
            return None
        self._lost_kf = 0
        return T_wb @ self.T_imu_cam

    def _is_keyframe(self, t: int, ids: np.ndarray, uv: np.ndarray) -> bool:
        cfg = self.config
        if (t - self._fm.keyframes[-1][1]) * 1e-9 >= cfg.keyframe_interval_s - 1e-6:
            return True
        kids, kuv = self._last_kf_uv
        _, ia, ib = np.intersect1d(ids, kids, return_indices=True)
        if len(ia) < cfg.min_landmarks:
            return True
        return float(np.median(np.linalg.norm(uv[ia] - kuv[ib], axis=1))) >= cfg.kf_parallax_px

    def _keyframe(self, t: int, ids: np.ndarray, uv: np.ndarray, nav) -> np.ndarray | Failure | None:
        g, cfg = self.gtsam, self.config
        X, V, B, L = g.symbol_shorthand.X, g.symbol_shorthand.V, g.symbol_shorthand.B, g.symbol_shorthand.L
        k = self._k + 1
        graph, values, stamps = g.NonlinearFactorGraph(), g.Values(), {}
        T_wb = nav.pose().matrix()
        T_wc = T_wb @ self.T_imu_cam
        values.insert(X(k), nav.pose())
        values.insert(V(k), nav.velocity())
        values.insert(B(k), self._last.bias)
        graph.add(g.CombinedImuFactor(X(k - 1), V(k - 1), X(k), V(k), B(k - 1), B(k), self._pim_run))
        fm = self._fm
        st = self._window.stamp(k, t)
        stamps.update({X(k): st, V(k): st, B(k): st})
        obs = {int(i): u for i, u in zip(ids, uv)}
        est = self._est
        n_obs = 0
        for i, u in obs.items():
            if i in fm.landmarks:
                if _reproj(self.camera.K, T_wc, est.atPoint3(L(i)), u) <= cfg.gate_px:
                    graph.add(self._proj(u, X(k), L(i)))
                    stamps[L(i)] = st
                    n_obs += 1
        # new landmarks: tracks seen in an earlier keyframe of the window, triangulated against it
        T_cw = np.linalg.inv(T_wc)
        first = fm.first_seen([i for i in obs if i not in fm.landmarks])
        poses_c = {kk: np.linalg.inv(est.atPose3(X(kk)).matrix() @ self.T_imu_cam) for kk in set(first.values())}
        if first:
            cid = list(first)
            uv0 = np.array([fm.obs[first[i]][i] for i in cid])
            uv1 = np.array([obs[i] for i in cid])
            T0 = np.array([poses_c[first[i]] for i in cid])
            Xw, good = triangulate_dlt(self.camera.K, uv0, uv1, T0, T_cw, cfg.tri_max_reproj_px, cfg.tri_min_angle_deg,
                                       cfg.min_depth_m)
            for i, x, ok in zip(cid, Xw, good):
                if not ok:
                    continue
                values.insert(L(i), x)
                graph.add(self._landmark_prior(L(i), x))
                for kk, u0 in fm.seen_by(i):
                    graph.add(self._proj(u0, X(kk), L(i)))
                graph.add(self._proj(obs[i], X(k), L(i)))
                stamps[L(i)] = st
                fm.landmarks.add(i)
                n_obs += 1
        fm.add_keyframe(k, t, self._frame, obs)
        self._k = k
        self._last_kf_uv = (ids.copy(), uv.copy())
        self._read_back(self._window.update(graph, values, stamps), n_obs)
        T_new = self._last.pose.matrix()
        speed = float(np.linalg.norm(self._last.vel))
        if not (np.all(np.isfinite(T_new)) and speed <= cfg.max_speed):
            return Failure(VioFailure.DIVERGED, f"speed {speed:.1f} m/s")
        if n_obs < cfg.min_landmarks:
            return None
        return T_new

    def _last_good_anchor(self, before: int | None = None) -> tuple[np.ndarray, float] | None:
        """``(position, yaw)`` of the body at the newest posed frame (before frame ``before``)."""
        last = [f for f in sorted(self._poses) if before is None or f < before]
        if not last:
            return None
        T_wb = self._poses[last[-1]][1] @ np.linalg.inv(self.T_imu_cam)
        return T_wb[:3, 3].copy(), _yaw(T_wb[:3, :3])

    def _fail(self, failure: Failure, tracking: bool) -> None:
        """The one failure step: count ``failure`` once (``stats.init_failures`` for an attempt that
        did not initialise, ``stats.lost`` and ``warnings["lost_<reason>"]`` for a dropped window);
        a dropped window initialises again, anchored at the last good pose."""
        key = failure.reason.value
        if not tracking:
            self.stats.init_failures[key] += 1
            self._window = None
            return
        self.stats.lost[key] += 1
        self.warnings[f"lost_{key}"] += 1
        self._anchor = self._last_good_anchor(before=self._frame) or self._anchor
        self._reinit += 1
        self._state = "initialising"
        self._start_init()


def _yaw(R: np.ndarray) -> float:
    """Heading of a rotation about the world z axis (of its x axis projected on x-y)."""
    return math.atan2(R[1, 0], R[0, 0])


def _reproj(K: np.ndarray, T_wc: np.ndarray, X: np.ndarray, uv: np.ndarray) -> float:
    Xc = T_wc[:3, :3].T @ (np.asarray(X) - T_wc[:3, 3])
    if Xc[2] <= 1e-6:
        return math.inf
    p = K[:2, :2] @ (Xc[:2] / Xc[2]) + K[:2, 2]
    return float(np.linalg.norm(p - uv))
