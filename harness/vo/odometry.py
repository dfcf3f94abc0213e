"""Monocular visual odometry front-end on KLT tracks. It never sees ground truth.

States: ``initialising`` -> ``tracking`` (-> ``lost`` -> ``initialising`` again).

* **Initialisation** (two views): the frames since the last reset form a window; its oldest frames
  are dropped while they share fewer than ``init_min_tracks`` tracks with the current frame or are
  more than ``init_max_frames`` old (KLT ids never come back, so such a frame never qualifies again).
  The reference is the newest earlier frame of the window whose tracks *that move* (more than
  ``init_static_px`` since it: tracks stuck to a fixed pattern do not count, and stay out of the
  geometry) number at least ``init_min_points`` with a median undistorted flow of at least
  ``init_parallax_px``. On those tracks the essential matrix is estimated with RANSAC
  (``cv2.findEssentialMat`` with ``K`` on undistorted pixels, USAC_MAGSAC), ``cv2.recoverPose`` gives
  ``R, t`` with ``|t| = 1`` (the first segment's unit of length is the initial baseline), the inliers
  are triangulated and kept when in front of both cameras, re-projecting within ``tri_max_reproj_px``
  and seen under a parallax angle of at least ``tri_min_angle_deg``. At least ``init_min_points``
  such points are required; with a gyro, ``R`` must also agree with the gyro-integrated rotation
  (kept on SO(3) by :func:`harness.core.so3.so3_project`) within ``init_gyro_tol_deg`` (guards
  against the degenerate solutions of a near-pure rotation). The window's other frames are then
  located by PnP too.
* **Tracking**: ``cv2.solvePnPRansac`` of the live tracks that have a map point, started from a
  motion prior (gyro rotation when an IMU is given, else constant velocity; translation from
  constant velocity; a non-finite prior is dropped and counted in ``warnings``) and refined with
  ``cv2.solvePnPRefineLM`` on the inliers, re-selected from the refined pose until they stop changing
  (so the result depends less on which RANSAC sample won). PnP outliers leave
  the map (they may be re-triangulated later).
* **Local map**: 3-D points keyed by KLT feature id. KLT ids never come back once lost, so map
  points of dead tracks are dropped. A new **keyframe** is taken when the median flow since the
  last keyframe exceeds ``kf_parallax_px`` or fewer than ``kf_min_tracked`` map points are
  tracked; at a keyframe, features without a map point are triangulated between their first
  posed observation and the current frame (same reprojection and parallax checks).
* **Lost**: fewer than ``min_pnp_inliers`` inliers. After ``max_lost_frames`` lost frames in a
  row the map is cleared and initialisation starts again. The new segment is anchored at the last
  good pose and its scale is a guess (the previous segment's speed times the new baseline's
  duration), so it is generally wrong: a Sim(3) evaluation of the whole trajectory shows it.

Randomness: the essential-matrix RANSAC is seeded through ``cv2.UsacParams`` and the PnP RANSAC
through the order of its correspondences (see :mod:`harness.vo.ransac`; ``cv2.setRNGSeed``
reaches neither in OpenCV 5), so a seed gives one result and trials with other seeds differ.
Poses are ``T_world_cam`` with the world = the first reference camera.
"""

from __future__ import annotations

from collections import Counter, deque
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from harness.core.sequence import CameraModel, ImuBatch, Trajectory
from harness.core.so3 import gyro_rotation, so3_angle_deg, so3_log, so3_project
from harness.core.tracks import OUTLIER
from harness.errors import HarnessError
from harness.vo.ransac import essential_magsac, pnp_ransac
from harness.vo.triangulate import triangulate_dlt

STATUSES = ("initialising", "tracking", "lost")


@dataclass
class OdometryConfig:
    """Front-end parameters; pixel values refer to the undistorted full-resolution image."""

    seed: int = 0
    """RANSAC seed (from the trial's seed)."""
    init_parallax_px: float = 25.0
    """Median undistorted flow to the reference frame, over the tracks that move, needed to try
    initialising (px)."""
    init_static_px: float = 1.0
    """A track that moved at most this far from the reference frame is not counted as moving (it may
    be stuck to a fixed pattern); ``init_min_points`` tracks must move (px)."""
    init_min_tracks: int = 40
    """Tracks shared with the reference frame needed to keep it as the reference."""
    init_min_points: int = 30
    """Triangulated points needed to accept an initialisation."""
    init_max_frames: int = 60
    """Oldest reference frame, in frames before the current one (bounds the initialisation window)."""
    init_gyro_tol_deg: float = 5.0
    """Largest disagreement between E's rotation and the gyro's when an IMU is given."""
    ransac_threshold_px: float = 1.0
    """Essential-matrix RANSAC threshold (px)."""
    ransac_prob: float = 0.999
    pnp_reproj_px: float = 2.0
    """PnP RANSAC inlier threshold (px)."""
    pnp_iterations: int = 100
    min_pnp_points: int = 10
    """Fewer map points than this in a frame: lost without trying."""
    min_pnp_inliers: int = 10
    """Fewer PnP inliers: lost."""
    max_lost_frames: int = 5
    """Lost frames in a row before re-initialising."""
    kf_parallax_px: float = 12.0
    """Median flow since the last keyframe that makes a new keyframe."""
    kf_min_tracked: int = 50
    """Fewer tracked map points than this makes a new keyframe."""
    tri_min_angle_deg: float = 1.0
    """Smallest ray angle for a triangulated point."""
    tri_max_reproj_px: float = 2.0
    """Largest reprojection error (both views) of a triangulated point."""
    use_gyro: bool = True
    """Use the gyro as a rotation prior when IMU samples are given."""


@dataclass
class OdometryResult:
    """What the front-end estimated: poses where it had one and its own account of the run."""

    trajectory: Trajectory  # T_world_cam of the frames with a pose
    init_frame: int | None  # frame index (0-based, in step order) of the first initialisation
    lost_frames: list[int]  # frames after the first initialisation without a pose
    reinitialisations: int
    status: str  # final state: "initialising" (never or re-), "tracking", "lost"
    frames: int = 0
    keyframes: int = 0
    map_points: int = 0
    segments: list[int] = field(default_factory=list)  # frame index where each segment starts
    warnings: dict[str, int] = field(default_factory=dict)  # numerical events, e.g. a non-finite prior dropped

    def summary(self) -> dict:
        """Plain data for ``metrics.json`` (everything but the trajectory)."""
        return {
            "init_frame": self.init_frame,
            "lost_frames": list(self.lost_frames),
            "n_lost": len(self.lost_frames),
            "reinitialisations": self.reinitialisations,
            "status": self.status,
            "frames": self.frames,
            "posed_frames": len(self.trajectory),
            "keyframes": self.keyframes,
            "map_points": self.map_points,
            "segments": list(self.segments),
        }




class _WindowFrame(NamedTuple):
    """A frame of the initialisation window; ``R_ref`` is the gyro's ``R_ref_cur`` from the window's
    first frame (the reference), ``None`` without a gyro."""

    frame: int
    t_ns: int
    ids: np.ndarray
    uv: np.ndarray
    R_ref: np.ndarray | None


@dataclass
class _Obs:
    """A feature's first posed observation: undistorted pixel and the camera ``T_cam_world``."""

    uv: np.ndarray
    T_cw: np.ndarray


class MonoOdometry:
    """Feed :meth:`step` once per frame with the tracker's output; read :meth:`result`."""

    def __init__(self, config: OdometryConfig | None = None, camera: CameraModel | None = None,
                 T_imu_cam: np.ndarray | None = None) -> None:
        if camera is None:
            raise HarnessError("MonoOdometry: a CameraModel is required")
        self.config = config or OdometryConfig()
        self.camera = camera
        self.K = camera.K.copy()
        self.T_imu_cam = None if T_imu_cam is None else np.asarray(T_imu_cam, dtype=np.float64)
        self._frame = -1
        self._state = "initialising"
        self._poses: dict[int, tuple[int, np.ndarray]] = {}  # frame -> (t_ns, T_world_cam)
        self._init_frame: int | None = None
        self._lost: list[int] = []
        self._reinit = 0
        self._keyframes = 0
        self._segments: list[int] = []
        self._prev_t: int | None = None
        self._anchor_T_wc: np.ndarray | None = None  # where a re-initialised segment starts
        self._anchor_speed: float | None = None
        self.warnings: Counter = Counter()
        self._reset_map()
        self._window: deque[_WindowFrame] = deque()  # initialisation: the reference, then the frames since

    # ---------------------------------------------------------------- state helpers
    def _reset_map(self) -> None:
        self._map: dict[int, np.ndarray] = {}
        self._first_obs: dict[int, _Obs] = {}
        self._kf: tuple[np.ndarray, np.ndarray] | None = None  # (ids, undistorted uv) of the last keyframe
        self._last_T_cw: np.ndarray | None = None
        self._prev_T_cw: np.ndarray | None = None
        self._R_since: np.ndarray | None = np.eye(3)  # gyro R_last_cur since the last posed frame
        self._lost_run = 0

    def _seed(self) -> int:
        """The RANSAC seed of this frame (from the trial's seed)."""
        return int(self.config.seed) * 1_000_003 + self._frame

    # ---------------------------------------------------------------- public API
    def step(self, tf, imu: ImuBatch | None = None) -> np.ndarray | None:
        """Process one :class:`~harness.core.tracks.TrackFrame`; returns its ``T_world_cam`` or ``None``."""
        self._frame += 1
        live = tf.status != OUTLIER
        ids = np.asarray(tf.ids[live], dtype=np.int64)
        uv = np.asarray(tf.pts_undist[live], dtype=np.float64)
        R_gyro = None  # R_prev_cur (camera frames)
        if self.config.use_gyro and imu is not None and self._prev_t is not None:
            R_gyro = self._finite_rotation(gyro_rotation(imu, self._prev_t, int(tf.t_ns), self.T_imu_cam), "gyro")
        self._prev_t = int(tf.t_ns)

        T_cw = None
        if self._state == "initialising":
            T_cw = self._initialise(int(tf.t_ns), ids, uv, R_gyro)
        else:
            # gyro rotation since the last posed frame (several frames when some were lost)
            R_since = None if (R_gyro is None or self._R_since is None) else so3_project(self._R_since @ R_gyro)
            T_cw = self._track(ids, uv, R_since, self._lost_run + 1)
            if T_cw is None:
                self._R_since = R_since
                self._lost_run += 1
                self._state = "lost"
                if self._lost_run >= self.config.max_lost_frames:
                    self._start_reinit()
                    self._window.append(_WindowFrame(self._frame, int(tf.t_ns), ids, uv, np.eye(3)))
            else:
                self._R_since = np.eye(3)
                self._lost_run = 0
                self._state = "tracking"
                self._after_pose(ids, uv, T_cw)
        if T_cw is not None:
            self._poses[self._frame] = (int(tf.t_ns), np.linalg.inv(T_cw))
        elif self._init_frame is not None:
            self._lost.append(self._frame)
        return None if T_cw is None else np.linalg.inv(T_cw)

    @property
    def state(self) -> str:
        """``initialising``, ``tracking`` or ``lost``."""
        return self._state

    @property
    def segment_start(self) -> int | None:
        """Frame index where the current segment's first pose lies (``None`` before any)."""
        return self._segments[-1] if self._segments else None

    def poses(self, since: int = 0) -> dict[int, tuple[int, np.ndarray]]:
        """The poses of frames ``since`` and later: frame index -> ``(t_ns, T_world_cam)`` (copies)."""
        return {f: (t, T.copy()) for f, (t, T) in self._poses.items() if f >= since}

    def map_points(self) -> dict[int, np.ndarray]:
        """The live local map: KLT feature id -> world point ``[3]`` (copies)."""
        return {i: x.copy() for i, x in self._map.items()}

    def result(self) -> OdometryResult:
        # frames located retroactively after initialisation are not lost
        lost = sorted(set(self._lost) - set(self._poses))
        return OdometryResult(
            trajectory=trajectory_of(self._poses),
            init_frame=self._init_frame,
            lost_frames=lost,
            reinitialisations=self._reinit,
            status=self._state,
            frames=self._frame + 1,
            keyframes=self._keyframes,
            map_points=len(self._map),
            segments=list(self._segments),
            warnings=dict(self.warnings),
        )

    # ---------------------------------------------------------------- initialisation
    def _start_reinit(self) -> None:
        last = [f for f in sorted(self._poses) if f < self._frame]
        if last:
            self._anchor_T_wc = self._poses[last[-1]][1]
            if len(last) >= 2:
                seg = [f for f in last if f >= (self._segments[-1] if self._segments else 0)]
                if len(seg) >= 2:
                    P = np.array([self._poses[f][1][:3, 3] for f in seg])
                    self._anchor_speed = float(np.linalg.norm(np.diff(P, axis=0), axis=1).sum() / (seg[-1] - seg[0]))
        self._reinit += 1
        self._state = "initialising"
        self._reset_map()
        self._window.clear()

    def _finite_rotation(self, R: np.ndarray | None, what: str) -> np.ndarray | None:
        """``R`` when it is a finite matrix, else ``None`` with the event counted in ``warnings``."""
        if R is None or np.all(np.isfinite(R)):
            return R
        self.warnings[f"nonfinite_{what}_dropped"] += 1
        return None

    def _advance_reference(self) -> None:
        """Drop the window's first frame; the next one becomes the reference (rotations re-based)."""
        self._window.popleft()
        R0 = self._window[0].R_ref
        self._window = deque(
            w._replace(R_ref=None if (R0 is None or w.R_ref is None) else so3_project(R0.T @ w.R_ref))
            for w in self._window
        )

    def _prune_window(self, ids: np.ndarray) -> None:
        """Drop the window's oldest frames while they share fewer than ``init_min_tracks`` tracks with
        this one or are more than ``init_max_frames`` old. KLT ids never come back, so a frame that
        shares too few now never will again; the frames kept go on accumulating parallax."""
        cfg = self.config
        while len(self._window) > 1:
            ref = self._window[0]
            if self._frame - ref.frame <= cfg.init_max_frames and len(np.intersect1d(ref.ids, ids)) >= cfg.init_min_tracks:
                break
            self._advance_reference()

    def _pick_reference(self, ids: np.ndarray, uv: np.ndarray):
        """The newest earlier frame of the window with enough parallax to this one (so it shares the
        most tracks among those that qualify), as ``(index in window, common ids, p0, p1)``, or None.

        Only the tracks that move count: tracks stuck to a fixed pattern (zero flow) would hold the
        median parallax down for ever, and in the two-view geometry they are consistent with any
        translation when the rotation is small, so an essential matrix fitted with them can be
        garbage, and so can the map and every pose initialised from it.
        """
        cfg = self.config
        for k in range(len(self._window) - 2, -1, -1):
            ref = self._window[k]
            common, ia, ib = np.intersect1d(ref.ids, ids, return_indices=True)
            p0, p1 = ref.uv[ia], uv[ib]
            disp = np.linalg.norm(p1 - p0, axis=1)
            moving = disp > cfg.init_static_px
            if int(moving.sum()) >= cfg.init_min_points and float(np.median(disp[moving])) >= cfg.init_parallax_px:
                return k, common[moving], p0[moving], p1[moving]
        return None

    def _initialise(self, t_ns: int, ids: np.ndarray, uv: np.ndarray, R_gyro: np.ndarray | None) -> np.ndarray | None:
        cfg = self.config
        if not self._window:
            self._window.append(_WindowFrame(self._frame, t_ns, ids, uv, np.eye(3)))
            return None
        prev_R = self._window[-1].R_ref
        R_0_cur = None
        if prev_R is not None and R_gyro is not None:
            R_0_cur = self._finite_rotation(so3_project(prev_R @ R_gyro), "window_rotation")
        self._window.append(_WindowFrame(self._frame, t_ns, ids, uv, R_0_cur))
        self._prune_window(ids)
        if len(self._window) < 2:
            return None
        picked = self._pick_reference(ids, uv)
        if picked is None:
            return None
        k, common, p0, p1 = picked
        ref = self._window[k]
        ref_frame, ref_t, ref_ids, ref_uv = ref.frame, ref.t_ns, ref.ids, ref.uv
        R_acc_store = None  # R_ref_cur from the gyro
        if ref.R_ref is not None and self._window[-1].R_ref is not None:
            R_acc_store = so3_project(ref.R_ref.T @ self._window[-1].R_ref)
        got = self._two_view(p0, p1, R_acc_store)
        if got is None:
            return None
        R, t, X, good = got
        scale = 1.0
        if self._anchor_speed is not None:
            scale = max(self._anchor_speed * (self._frame - ref_frame), 1e-6)
        T_c1_c0 = np.eye(4)
        T_c1_c0[:3, :3], T_c1_c0[:3, 3] = R, t * scale
        T_w_c0 = np.eye(4) if self._anchor_T_wc is None else self._anchor_T_wc
        T_c0_w = np.linalg.inv(T_w_c0)
        T_c1_w = T_c1_c0 @ T_c0_w
        Xw = (T_w_c0[:3, :3] @ (X[good] * scale).T).T + T_w_c0[:3, 3]
        self._map = {int(i): x for i, x in zip(common[good], Xw)}
        self._first_obs = {int(i): _Obs(u.copy(), T_c0_w) for i, u in zip(ref_ids, ref_uv)}
        for i, u in zip(ids, uv):
            self._first_obs.setdefault(int(i), _Obs(u.copy(), T_c1_w))
        self._poses[ref_frame] = (ref_t, T_w_c0.copy())
        # locate the window's other frames (before and after the reference) by PnP against the fresh map
        for f, ft, fids, fuv, _ in [w for j, w in enumerate(list(self._window)[:-1]) if j != k]:
            T = self._pnp(fids, fuv, None, drop_outliers=False)
            if T is not None:
                self._poses[f] = (ft, np.linalg.inv(T))
        self._window.clear()
        if self._init_frame is None:
            self._init_frame = self._frame
        self._segments.append(ref_frame)
        self._state = "tracking"
        self._kf = (ids.copy(), uv.copy())
        self._keyframes += 2
        self._prev_T_cw, self._last_T_cw = T_c0_w, T_c1_w
        self._anchor_T_wc = None
        return T_c1_w

    def _two_view(self, p0: np.ndarray, p1: np.ndarray, R_gyro: np.ndarray | None):
        """E + recoverPose + triangulation; returns (R, t, X [N,3] in cam0, good mask) or None."""
        import cv2

        cfg = self.config
        E, mask = essential_magsac(p0, p1, self.K, cfg.ransac_threshold_px, cfg.ransac_prob, seed=self._seed())
        if E is None or E.shape != (3, 3) or mask is None:
            return None
        n_in, R, t, mask2 = cv2.recoverPose(E, p0, p1, self.K, mask=mask.copy())
        if n_in < cfg.init_min_points:
            return None
        if R_gyro is not None and so3_angle_deg(R @ R_gyro) > cfg.init_gyro_tol_deg:
            return None  # E's R is R_c1_c0; the gyro gives R_c0_c1
        t = t.reshape(3) / max(np.linalg.norm(t), 1e-12)
        inl = mask2.reshape(-1) > 0
        X, good = self._triangulate(p0, p1, np.eye(4), _rt(R, t))
        good &= inl
        if good.sum() < cfg.init_min_points:
            return None
        return R, t, X, good

    # ---------------------------------------------------------------- geometry
    def _triangulate(self, uv0: np.ndarray, uv1: np.ndarray, T0_cw: np.ndarray, T1_cw: np.ndarray):
        """:func:`~harness.vo.triangulate.triangulate_dlt` with this front-end's thresholds."""
        cfg = self.config
        return triangulate_dlt(self.K, uv0, uv1, T0_cw, T1_cw, cfg.tri_max_reproj_px, cfg.tri_min_angle_deg)

    def _prior(self, R_gyro: np.ndarray | None, steps: int = 1) -> np.ndarray | None:
        """Predicted ``T_cam_world`` ``steps`` frames after the last posed one.

        Constant velocity (the last frame-to-frame motion, repeated); with a gyro its rotation is
        replaced by the gyro's ``R_last_cur``.
        """
        if self._last_T_cw is None:
            return None
        T_step = np.eye(4)
        if self._prev_T_cw is not None:
            T_step = self._last_T_cw @ np.linalg.inv(self._prev_T_cw)  # T_last_prev: one frame of motion
        T_rel = np.linalg.matrix_power(T_step, max(1, int(steps)))
        if R_gyro is not None:
            T_rel = T_rel.copy()
            T_rel[:3, :3] = R_gyro.T  # R_cur_last
        prior = T_rel @ self._last_T_cw
        if not np.all(np.isfinite(prior)):
            self.warnings["nonfinite_prior_dropped"] += 1
            return None
        return prior

    def _pnp(self, ids: np.ndarray, uv: np.ndarray, T_prior: np.ndarray | None, drop_outliers: bool = True):
        """``T_cam_world`` from map points, or ``None``. Drops PnP outliers from the map."""
        import cv2

        cfg = self.config
        sel = [k for k, i in enumerate(ids) if int(i) in self._map]
        if len(sel) < max(cfg.min_pnp_points, 6):
            return None
        obj = np.array([self._map[int(ids[k])] for k in sel], np.float64)
        img = uv[sel].astype(np.float64)
        prior = None
        if T_prior is not None:
            prior = (so3_log(T_prior[:3, :3]).reshape(3, 1), T_prior[:3, 3].reshape(3, 1).copy())
        ok, rvec, tvec, inl = pnp_ransac(obj, img, self.K, seed=self._seed(),
                                         iterations=cfg.pnp_iterations, reproj_px=cfg.pnp_reproj_px, prior=prior)
        if not ok or inl is None or len(inl) < cfg.min_pnp_inliers:
            return None
        rvec, tvec, inl = self._refine_pnp(obj, img, rvec, tvec, inl)
        R = cv2.Rodrigues(rvec)[0]
        T = _rt(R, tvec.reshape(3))
        if not np.all(np.isfinite(T)):
            return None
        if not drop_outliers:
            return T
        out = np.ones(len(sel), bool)
        out[inl] = False
        for k in np.flatnonzero(out):
            self._map.pop(int(ids[sel[k]]), None)
        return T

    def _refine_pnp(self, obj: np.ndarray, img: np.ndarray, rvec, tvec, inl: np.ndarray, rounds: int = 5):
        """Levenberg-Marquardt on the inliers, then the inliers again from the refined pose, until
        the inlier set stops changing. RANSAC's inliers depend on which sample won (points near the
        threshold come and go with the seed); the fixed point does not, which is what keeps trials
        with other seeds from drifting apart."""
        import cv2

        for _ in range(rounds):
            rvec, tvec = cv2.solvePnPRefineLM(obj[inl], img[inl], self.K, None, rvec, tvec)
            proj = cv2.projectPoints(obj, rvec, tvec, self.K, None)[0].reshape(-1, 2)
            new = np.flatnonzero(np.linalg.norm(proj - img, axis=1) < self.config.pnp_reproj_px)
            if len(new) < self.config.min_pnp_inliers or np.array_equal(new, np.sort(inl)):
                break
            inl = new
        return rvec, tvec, inl

    # ---------------------------------------------------------------- tracking
    def _track(self, ids: np.ndarray, uv: np.ndarray, R_gyro: np.ndarray | None, steps: int = 1) -> np.ndarray | None:
        alive = set(int(i) for i in ids)
        for i in [i for i in self._map if i not in alive]:
            del self._map[i]
        for i in [i for i in self._first_obs if i not in alive]:
            del self._first_obs[i]
        prior = self._prior(R_gyro, steps)
        T = self._pnp(ids, uv, prior)
        if T is None and prior is not None:
            T = self._pnp(ids, uv, None)  # the prior may be bad (a jump): try unguided
        return T

    def _after_pose(self, ids: np.ndarray, uv: np.ndarray, T_cw: np.ndarray) -> None:
        cfg = self.config
        self._prev_T_cw, self._last_T_cw = self._last_T_cw, T_cw
        for i, u in zip(ids, uv):
            if int(i) not in self._first_obs:
                self._first_obs[int(i)] = _Obs(u.copy(), T_cw)
        kf_ids, kf_uv = self._kf
        _, ia, ib = np.intersect1d(ids, kf_ids, return_indices=True)
        flow = float(np.median(np.linalg.norm(uv[ia] - kf_uv[ib], axis=1))) if len(ia) else np.inf
        in_map = np.fromiter((int(i) in self._map for i in ids), bool, len(ids))
        if flow < cfg.kf_parallax_px and int(in_map.sum()) >= cfg.kf_min_tracked:
            return
        # keyframe: triangulate features without a map point from their first posed observation
        self._keyframes += 1
        self._kf = (ids.copy(), uv.copy())
        cand = [k for k in np.flatnonzero(~in_map) if self._first_obs[int(ids[k])].T_cw is not T_cw]
        if not cand:
            return
        obs = [self._first_obs[int(ids[k])] for k in cand]
        X, good = self._triangulate(np.array([o.uv for o in obs]), uv[cand], np.array([o.T_cw for o in obs]), T_cw)
        for k, x, g in zip(cand, X, good):
            if g:
                self._map[int(ids[k])] = x


def trajectory_of(poses: dict[int, tuple[int, np.ndarray]]) -> Trajectory:
    """The :class:`Trajectory` of ``{frame: (t_ns, T_world_cam)}``, in frame order."""
    frames = sorted(poses)
    if not frames:
        return Trajectory(np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 4)))
    return Trajectory.from_matrices(np.array([poses[f][0] for f in frames], np.int64),
                                    np.array([poses[f][1] for f in frames]))


def _rt(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.asarray(t).reshape(3)
    return T
