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

from harness.core.sequence import CameraModel, ImuBatch
from harness.core.so3 import gyro_rotation
from harness.core.tracks import NEW, OUTLIER, PERSISTENT, TrackFrame
from harness.errors import HarnessError
from harness.vo.ransac import fundamental_ransac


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


def _distort(camera: CameraModel, pts_undist: np.ndarray) -> np.ndarray:
    """Undistorted pixel points ``[N, 2]`` -> distorted pixel points ``[N, 2]``."""
    if not camera.is_distorted or len(pts_undist) == 0:
        return pts_undist.copy()
    import cv2

    Kinv = np.linalg.inv(camera.K)
    h = np.column_stack([pts_undist, np.ones(len(pts_undist))]) @ Kinv.T
    out, _ = cv2.projectPoints(h.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), camera.K, camera.dist)
    return out.reshape(-1, 2)


def _inside(pts: np.ndarray, W: int, H: int, b: int) -> np.ndarray:
    """Mask ``[N]`` of points ``[N, 2]`` at least ``b`` px inside a ``W`` x ``H`` image."""
    return (pts[:, 0] >= b) & (pts[:, 0] <= W - 1 - b) & (pts[:, 1] >= b) & (pts[:, 1] <= H - 1 - b)


@dataclass(frozen=True)
class _Features:
    """Aligned arrays of ``N`` features between the steps of :meth:`KLTTracker.track`: ``ids`` [N]
    int64, ``pts`` [N, 2] image px, ``und`` [N, 2] undistorted px, ``lens`` [N] int32."""

    ids: np.ndarray
    pts: np.ndarray
    und: np.ndarray
    lens: np.ndarray

    @staticmethod
    def empty() -> "_Features":
        return _Features(np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, np.int32))

    def take(self, sel: np.ndarray) -> "_Features":
        return _Features(self.ids[sel], self.pts[sel], self.und[sel], self.lens[sel])

    def __len__(self) -> int:
        return int(len(self.ids))


def _track_frame(t_ns: int, kept: _Features, new: _Features, outliers: _Features | None,
                 image_size: tuple[int, int], n_tracked: int, gyro_used: bool) -> TrackFrame:
    """The :class:`TrackFrame` of one call: kept (``PERSISTENT``), then new, then the F-RANSAC
    outliers (reported once, not continued)."""
    parts = [kept, new] + ([outliers] if outliers is not None else [])
    status = [np.full(len(kept), PERSISTENT, np.int8), np.full(len(new), NEW, np.int8)]
    if outliers is not None:
        status.append(np.full(len(outliers), OUTLIER, np.int8))
    return TrackFrame(
        t_ns=t_ns,
        ids=np.concatenate([p.ids for p in parts]).astype(np.int64),
        pts=np.concatenate([p.pts for p in parts]).reshape(-1, 2),
        pts_undist=np.concatenate([p.und for p in parts]).reshape(-1, 2),
        status=np.concatenate(status).astype(np.int8),
        track_len=np.concatenate([p.lens for p in parts]).astype(np.int32),
        image_size=image_size,
        n_tracked=n_tracked,
        gyro_used=gyro_used,
    )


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
        """Track into ``image_u8`` (``[H, W]`` ``uint8``) at ``t_ns``; ``imu`` = samples since the last frame.

        The steps of the module docstring, in order: :meth:`_gyro_initial_flow` and
        :meth:`_track_lk` (1, 2), :meth:`_ransac_inliers` (3), :meth:`_thin` and :meth:`_detect`
        (4); :meth:`_commit` then makes this frame the previous one.
        """
        img = self._check_image(image_u8, camera)
        H, W = img.shape
        kept, outliers = _Features.empty(), None
        n_tracked, gyro_used = 0, False
        if self._prev_img is not None and len(self._ids):
            init = self._gyro_initial_flow(camera, int(t_ns), imu)
            gyro_used = init is not None
            tracked, prev_und = self._track_lk(img, camera, init)
            n_tracked = len(tracked)
            inl = self._ransac_inliers(tracked, prev_und)
            outliers, kept = tracked.take(~inl), tracked.take(inl)
        kept, mask = self._thin(kept, H, W)
        new = self._detect(img, camera, mask, self.config.max_features - len(kept))
        self._commit(kept, new, img, int(t_ns))
        return _track_frame(int(t_ns), kept, new, outliers, (W, H), n_tracked, gyro_used)

    @staticmethod
    def _check_image(image_u8: np.ndarray, camera: CameraModel) -> np.ndarray:
        """The frame as a contiguous ``[H, W]`` uint8 array matching the camera (HarnessError otherwise)."""
        img = np.asarray(image_u8)
        if img.ndim != 2 or img.dtype != np.uint8:
            raise HarnessError(f"KLTTracker.track: expected a [H, W] uint8 image, got {img.dtype} {img.shape}")
        H, W = img.shape
        if (W, H) != (camera.width, camera.height):
            raise HarnessError(f"KLTTracker.track: image is {W}x{H} but the camera is {camera.width}x{camera.height}")
        return np.ascontiguousarray(img)

    def _lk_params(self) -> dict:
        import cv2

        cfg = self.config
        return dict(winSize=(cfg.win_size, cfg.win_size), maxLevel=cfg.pyr_levels,
                    criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 0.01))

    def _gyro_initial_flow(self, camera: CameraModel, t_ns: int, imu: ImuBatch | None) -> np.ndarray | None:
        """Step 1's prediction: where the live features go under the gyro's rotation alone.

        ``[N, 1, 2]`` float32 distorted px (LK's initial flow), or ``None`` when the prediction is
        off, there are no samples, or it is not finite (LK then starts from the old positions).
        """
        if not (self.config.use_gyro_prediction and self._prev_t is not None):
            return None
        R = gyro_rotation(imu, self._prev_t, t_ns, self.T_imu_cam)
        if R is None:
            return None
        Hinf = camera.K @ R.T @ np.linalg.inv(camera.K)  # x1 ~ K R_c1_c0 K^-1 x0
        h = np.column_stack([self._und, np.ones(len(self._und))]) @ Hinf.T
        pred_und = h[:, :2] / h[:, 2:3]
        pred = _distort(camera, pred_und) if self.config.undistort else pred_und
        if not np.all(np.isfinite(pred)):
            return None
        return pred.astype(np.float32).reshape(-1, 1, 2)

    def _track_lk(self, img: np.ndarray, camera: CameraModel,
                  init: np.ndarray | None) -> tuple[_Features, np.ndarray]:
        """Steps 1 and 2: pyramidal LK from the previous frame (from ``init`` when given), then the
        forward-backward and image-border checks.

        Returns the survivors (track length + 1, undistorted here) and their undistorted points in
        the previous frame (for the F-RANSAC).
        """
        import cv2

        lk = self._lk_params()
        p0 = self._pts.astype(np.float32).reshape(-1, 1, 2)
        if init is not None:
            p1, st, _ = cv2.calcOpticalFlowPyrLK(self._prev_img, img, p0, init.copy(),
                                                 flags=cv2.OPTFLOW_USE_INITIAL_FLOW, **lk)
        else:
            p1, st, _ = cv2.calcOpticalFlowPyrLK(self._prev_img, img, p0, None, **lk)
        p1, ok = self._forward_backward(img, p0, p1, st, lk)
        pts = p1[ok]
        tracked = _Features(self._ids[ok], pts, self._undistort(camera, pts), self._len[ok] + 1)
        return tracked, self._und[ok]

    def _forward_backward(self, img: np.ndarray, p0: np.ndarray, p1: np.ndarray, st: np.ndarray,
                          lk: dict) -> tuple[np.ndarray, np.ndarray]:
        """Step 2: track ``p1`` back into the previous frame; ``(p1 [N, 2] float64, ok [N])`` where
        ``ok`` is LK success both ways, a return within ``fb_threshold`` px, inside the border, finite."""
        import cv2

        cfg = self.config
        H, W = img.shape
        pb, stb, _ = cv2.calcOpticalFlowPyrLK(img, self._prev_img, p1, p0.copy(),
                                              flags=cv2.OPTFLOW_USE_INITIAL_FLOW, **lk)
        p1 = p1.reshape(-1, 2).astype(np.float64)
        fb = np.linalg.norm(pb.reshape(-1, 2) - p0.reshape(-1, 2), axis=1)
        ok = (st.reshape(-1) == 1) & (stb.reshape(-1) == 1) & (fb <= cfg.fb_threshold)
        ok &= _inside(p1, W, H, cfg.border)
        ok &= np.all(np.isfinite(p1), axis=1)
        return p1, ok

    def _ransac_inliers(self, tracked: _Features, prev_und: np.ndarray) -> np.ndarray:
        """Step 3: F-RANSAC inlier mask ``[N]`` on undistorted points (all inliers below 8 points).

        Seeded per frame, so a replay of the same frames gives the same outliers.
        """
        cfg = self.config
        inl = np.ones(len(tracked.ids), bool)
        if len(tracked.ids) >= 8:
            _F, mask = fundamental_ransac(prev_und, tracked.und, cfg.ransac_threshold, cfg.ransac_confidence,
                                          seed=int(cfg.seed) * 1_000_003 + self._frame)
            if mask is not None and len(mask) == len(tracked.ids):
                inl = mask
        return inl

    def _thin(self, keep: _Features, H: int, W: int) -> tuple[_Features, np.ndarray]:
        """Step 4a: thin survivors, longest tracks first (VINS-Mono setMask).

        Returns the kept features (in their original order) and the ``[H, W]`` uint8 detection
        mask, 0 within ``min_distance`` of a kept feature.
        """
        import cv2

        mask = np.full((H, W), 255, np.uint8)
        r = max(1, int(round(self.config.min_distance)))
        order = np.argsort(-keep.lens, kind="stable")
        kept = []
        for i in order:
            x, y = int(round(keep.pts[i, 0])), int(round(keep.pts[i, 1]))
            if mask[min(max(y, 0), H - 1), min(max(x, 0), W - 1)] == 0:
                continue
            kept.append(i)
            cv2.circle(mask, (x, y), r, 0, -1)
        return keep.take(np.array(sorted(kept), dtype=np.int64)), mask

    def _detect(self, img: np.ndarray, camera: CameraModel, mask: np.ndarray, n_new: int) -> _Features:
        """Step 4b: up to ``n_new`` Shi-Tomasi corners where ``mask`` allows, under fresh ids."""
        import cv2

        cfg = self.config
        H, W = img.shape
        new_pts = np.zeros((0, 2))
        if n_new > 0:
            c = cv2.goodFeaturesToTrack(img, maxCorners=int(n_new), qualityLevel=cfg.quality_level,
                                        minDistance=cfg.min_distance, mask=mask, blockSize=cfg.block_size)
            if c is not None:
                new_pts = c.reshape(-1, 2).astype(np.float64)
                new_pts = new_pts[_inside(new_pts, W, H, cfg.border)]
        new_ids = np.arange(self._next_id, self._next_id + len(new_pts), dtype=np.int64)
        self._next_id += len(new_pts)  # ids are never reused
        return _Features(new_ids, new_pts, self._undistort(camera, new_pts), np.ones(len(new_ids), np.int32))

    def _commit(self, kept: _Features, new: _Features, img: np.ndarray, t_ns: int) -> None:
        """The live features (kept, then new) and this frame become the state for the next call."""
        self._ids = np.concatenate([kept.ids, new.ids])
        self._pts = np.concatenate([kept.pts, new.pts])
        self._und = np.concatenate([kept.und, new.und])
        self._len = np.concatenate([kept.lens, new.lens]).astype(np.int32)
        self._prev_img = img
        self._prev_t = t_ns
        self._frame += 1
