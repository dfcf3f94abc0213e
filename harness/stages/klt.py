"""KLT feature tracker in the manner of VINS-Mono's ``feature_tracker``.

Per frame (``KLTTracker.track``):

1. Track the live features of the previous frame with pyramidal Lucas-Kanade
   (``cv2.calcOpticalFlowPyrLK``, window ``win_size``, ``pyr_levels`` levels). With a gyro, the
   initial flow is the rotation-only prediction ``x' ~ K R K^-1 x`` (the infinite homography) on
   undistorted pixel coordinates, re-distorted, passed with ``cv2.OPTFLOW_USE_INITIAL_FLOW``.
2. Forward-backward check: track back and drop points that do not return within
   ``fb_threshold`` px; drop points that left the image.
3. Fundamental-matrix RANSAC on **undistorted** points (``CameraModel.undistort_points``); the
   rejected features are reported once with status ``OUTLIER`` and then dropped.
4. Thin the survivors (longest tracks first) so no two are closer than ``min_distance`` and
   detect new Shi-Tomasi corners outside circles of ``min_distance`` around them, up to
   ``max_features``.

Feature ids are ``int64``, unique and persistent for as long as a feature is tracked; a lost
feature never comes back under the same id. Plain data in (a ``uint8`` image, the calibration,
the IMU samples since the previous frame) and out (:class:`TrackFrame`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from harness.datasets.base import CameraModel, ImuBatch
from harness.errors import HarnessError
from harness.stages.ransac import fundamental_ransac

PERSISTENT = 0  # tracked from the previous frame and an F-RANSAC inlier
NEW = 1  # detected in this frame
OUTLIER = 2  # tracked, but rejected by F-RANSAC: reported in this frame, then dropped
STATUS_NAMES = {PERSISTENT: "persistent", NEW: "new", OUTLIER: "outlier"}


@dataclass
class KLTConfig:
    """Tracker parameters; pixel values refer to the full-resolution image."""

    max_features: int = 150
    """Most features alive at once (VINS-Mono: 150)."""
    min_distance: float = 30.0
    """Minimum distance between features in px (VINS-Mono: 30)."""
    quality_level: float = 0.01
    """Shi-Tomasi quality level, relative to the strongest corner."""
    block_size: int = 3
    """Shi-Tomasi block size in px."""
    win_size: int = 21
    """Lucas-Kanade window side in px."""
    pyr_levels: int = 3
    """Pyramid levels above the base image."""
    fb_threshold: float = 1.0
    """Forward-backward error limit in px."""
    ransac_threshold: float = 1.0
    """Fundamental-matrix RANSAC threshold in undistorted px."""
    ransac_confidence: float = 0.99
    """Fundamental-matrix RANSAC confidence."""
    use_gyro_prediction: bool = True
    """Predict the flow from the gyro (rotation only) when IMU samples are given."""
    undistort: bool = True
    """Undistort points with the camera's distortion before geometry."""
    border: int = 1
    """Points closer than this to the image edge are dropped (px)."""
    seed: int = 0
    """Seed of OpenCV's RNG for the F-RANSAC (reset every frame, so runs are reproducible)."""


@dataclass
class TrackFrame:
    """The features of one frame. ``N`` features, all arrays aligned.

    ``pts`` are distorted (image) pixel coordinates, ``pts_undist`` the same points undistorted
    with the camera's ``K`` (equal to ``pts`` when ``undistort`` is off or the camera is
    undistorted). ``track_len`` counts the frames a feature has been seen, this one included
    (``1`` for ``NEW``). Features with status ``OUTLIER`` are not continued.
    """

    t_ns: int
    ids: np.ndarray  # [N] int64
    pts: np.ndarray  # [N, 2] float64 px
    pts_undist: np.ndarray  # [N, 2] float64 px
    status: np.ndarray  # [N] int8: PERSISTENT / NEW / OUTLIER
    track_len: np.ndarray  # [N] int32
    image_size: tuple[int, int] = (0, 0)  # (width, height)
    n_tracked: int = 0  # LK + forward-backward survivors that reached F-RANSAC
    gyro_used: bool = False

    def __len__(self) -> int:
        return int(len(self.ids))

    @property
    def live(self) -> np.ndarray:
        """Mask ``[N]`` of features that continue (``PERSISTENT`` or ``NEW``)."""
        return self.status != OUTLIER

    def count(self, status: int) -> int:
        return int(np.count_nonzero(self.status == status))


def _so3_exp(w: np.ndarray) -> np.ndarray:
    """Rodrigues: rotation vector ``[3]`` (rad) -> ``[3, 3]``."""
    th = float(np.linalg.norm(w))
    if th < 1e-12:
        return np.eye(3)
    k = w / th
    Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(th) * Kx + (1 - np.cos(th)) * Kx @ Kx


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
            R = R @ _so3_exp(w * dt)  # R_i0_i(k+1) = R_i0_ik exp(w dt)
    if T_imu_cam is not None:
        R_ic = np.asarray(T_imu_cam, dtype=np.float64)[:3, :3]
        R = R_ic.T @ R @ R_ic
    return R


def _distort(camera: CameraModel, pts_undist: np.ndarray) -> np.ndarray:
    """Undistorted pixel points ``[N, 2]`` -> distorted pixel points ``[N, 2]``."""
    if not camera.is_distorted or len(pts_undist) == 0:
        return pts_undist.copy()
    import cv2

    Kinv = np.linalg.inv(camera.K)
    h = np.column_stack([pts_undist, np.ones(len(pts_undist))]) @ Kinv.T
    out, _ = cv2.projectPoints(h.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), camera.K, camera.dist)
    return out.reshape(-1, 2)


class KLTTracker:
    """Stateful tracker; one instance per image stream (see the module docstring).

    ``T_imu_cam`` (``[4, 4]``, camera -> IMU) is used for the gyro prediction; identity when
    ``None``.
    """

    def __init__(self, config: KLTConfig | None = None, T_imu_cam: np.ndarray | None = None) -> None:
        self.config = config or KLTConfig()
        if self.config.max_features < 1 or self.config.win_size < 3 or self.config.pyr_levels < 0:
            raise HarnessError(f"KLTConfig: invalid values {self.config}")
        self.T_imu_cam = None if T_imu_cam is None else np.asarray(T_imu_cam, dtype=np.float64)
        self.reset()

    def reset(self) -> None:
        self._prev_img: np.ndarray | None = None
        self._prev_t: int | None = None
        self._ids = np.zeros(0, np.int64)
        self._pts = np.zeros((0, 2), np.float64)
        self._und = np.zeros((0, 2), np.float64)
        self._len = np.zeros(0, np.int32)
        self._next_id = 0
        self._frame = 0

    def _undistort(self, camera: CameraModel, pts: np.ndarray) -> np.ndarray:
        if self.config.undistort:
            return camera.undistort_points(pts)
        return np.asarray(pts, dtype=np.float64).reshape(-1, 2).copy()

    def track(
        self,
        image_u8: np.ndarray,
        camera: CameraModel,
        t_ns: int,
        imu: ImuBatch | None = None,
    ) -> TrackFrame:
        """Track into ``image_u8`` (``[H, W]`` ``uint8``) at ``t_ns``; ``imu`` = samples since the last frame."""
        import cv2

        cfg = self.config
        img = np.asarray(image_u8)
        if img.ndim != 2 or img.dtype != np.uint8:
            raise HarnessError(f"KLTTracker.track: expected a [H, W] uint8 image, got {img.dtype} {img.shape}")
        H, W = img.shape
        if (W, H) != (camera.width, camera.height):
            raise HarnessError(f"KLTTracker.track: image is {W}x{H} but the camera is {camera.width}x{camera.height}")
        img = np.ascontiguousarray(img)
        lk = dict(winSize=(cfg.win_size, cfg.win_size), maxLevel=cfg.pyr_levels,
                  criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 0.01))

        ids_out, pts_out, und_out, st_out, len_out = [], [], [], [], []
        n_tracked = 0
        gyro_used = False
        keep_ids = np.zeros(0, np.int64)
        keep_pts = np.zeros((0, 2))
        keep_und = np.zeros((0, 2))
        keep_len = np.zeros(0, np.int32)

        if self._prev_img is not None and len(self._ids):
            p0 = self._pts.astype(np.float32).reshape(-1, 1, 2)
            init = None
            if cfg.use_gyro_prediction and self._prev_t is not None:
                R = gyro_rotation(imu, self._prev_t, int(t_ns), self.T_imu_cam)
                if R is not None:
                    Hinf = camera.K @ R.T @ np.linalg.inv(camera.K)  # x1 ~ K R_c1_c0 K^-1 x0
                    h = np.column_stack([self._und, np.ones(len(self._und))]) @ Hinf.T
                    pred_und = h[:, :2] / h[:, 2:3]
                    pred = _distort(camera, pred_und) if cfg.undistort else pred_und
                    if np.all(np.isfinite(pred)):
                        init = pred.astype(np.float32).reshape(-1, 1, 2)
                        gyro_used = True
            if init is not None:
                p1, st, _ = cv2.calcOpticalFlowPyrLK(self._prev_img, img, p0, init.copy(),
                                                     flags=cv2.OPTFLOW_USE_INITIAL_FLOW, **lk)
            else:
                p1, st, _ = cv2.calcOpticalFlowPyrLK(self._prev_img, img, p0, None, **lk)
            pb, stb, _ = cv2.calcOpticalFlowPyrLK(img, self._prev_img, p1, p0.copy(),
                                                  flags=cv2.OPTFLOW_USE_INITIAL_FLOW, **lk)
            p1 = p1.reshape(-1, 2).astype(np.float64)
            fb = np.linalg.norm(pb.reshape(-1, 2) - p0.reshape(-1, 2), axis=1)
            b = cfg.border
            ok = (st.reshape(-1) == 1) & (stb.reshape(-1) == 1) & (fb <= cfg.fb_threshold)
            ok &= (p1[:, 0] >= b) & (p1[:, 0] <= W - 1 - b) & (p1[:, 1] >= b) & (p1[:, 1] <= H - 1 - b)
            ok &= np.all(np.isfinite(p1), axis=1)
            ids, pts, lens = self._ids[ok], p1[ok], self._len[ok] + 1
            und = self._undistort(camera, pts)
            prev_und = self._und[ok]
            n_tracked = int(len(ids))
            inl = np.ones(len(ids), bool)
            if len(ids) >= 8:
                _F, mask = fundamental_ransac(prev_und, und, cfg.ransac_threshold, cfg.ransac_confidence,
                                              seed=int(cfg.seed) * 1_000_003 + self._frame)
                if mask is not None and len(mask) == len(ids):
                    inl = mask
            out = ~inl
            ids_out.append(ids[out]); pts_out.append(pts[out]); und_out.append(und[out])
            st_out.append(np.full(int(out.sum()), OUTLIER, np.int8)); len_out.append(lens[out])
            keep_ids, keep_pts, keep_und, keep_len = ids[inl], pts[inl], und[inl], lens[inl]

        # Thin survivors, longest tracks first (VINS-Mono setMask), and build the detection mask.
        mask = np.full((H, W), 255, np.uint8)
        r = max(1, int(round(cfg.min_distance)))
        order = np.argsort(-keep_len, kind="stable")
        kept = []
        for i in order:
            x, y = int(round(keep_pts[i, 0])), int(round(keep_pts[i, 1]))
            if mask[min(max(y, 0), H - 1), min(max(x, 0), W - 1)] == 0:
                continue
            kept.append(i)
            cv2.circle(mask, (x, y), r, 0, -1)
        kept = np.array(sorted(kept), dtype=np.int64)
        keep_ids, keep_pts, keep_und, keep_len = keep_ids[kept], keep_pts[kept], keep_und[kept], keep_len[kept]

        n_new = cfg.max_features - len(keep_ids)
        new_pts = np.zeros((0, 2))
        if n_new > 0:
            c = cv2.goodFeaturesToTrack(img, maxCorners=int(n_new), qualityLevel=cfg.quality_level,
                                        minDistance=cfg.min_distance, mask=mask, blockSize=cfg.block_size)
            if c is not None:
                new_pts = c.reshape(-1, 2).astype(np.float64)
                b = cfg.border
                inside = (new_pts[:, 0] >= b) & (new_pts[:, 0] <= W - 1 - b) & (new_pts[:, 1] >= b) & (new_pts[:, 1] <= H - 1 - b)
                new_pts = new_pts[inside]
        new_ids = np.arange(self._next_id, self._next_id + len(new_pts), dtype=np.int64)
        self._next_id += len(new_pts)
        new_und = self._undistort(camera, new_pts)

        ids_out[:0] = [keep_ids, new_ids]
        pts_out[:0] = [keep_pts, new_pts]
        und_out[:0] = [keep_und, new_und]
        st_out[:0] = [np.full(len(keep_ids), PERSISTENT, np.int8), np.full(len(new_ids), NEW, np.int8)]
        len_out[:0] = [keep_len, np.ones(len(new_ids), np.int32)]

        self._ids = np.concatenate([keep_ids, new_ids])
        self._pts = np.concatenate([keep_pts, new_pts])
        self._und = np.concatenate([keep_und, new_und])
        self._len = np.concatenate([keep_len, np.ones(len(new_ids), np.int32)]).astype(np.int32)
        self._prev_img = img
        self._prev_t = int(t_ns)
        self._frame += 1
        return TrackFrame(
            t_ns=int(t_ns),
            ids=np.concatenate(ids_out).astype(np.int64),
            pts=np.concatenate(pts_out).reshape(-1, 2),
            pts_undist=np.concatenate(und_out).reshape(-1, 2),
            status=np.concatenate(st_out).astype(np.int8),
            track_len=np.concatenate(len_out).astype(np.int32),
            image_size=(W, H),
            n_tracked=n_tracked,
            gyro_used=gyro_used,
        )
