"""Track statistics of a KLT run, fed one :class:`~harness.core.tracks.TrackFrame` at a time.

* ``features_per_frame``: mean number of live features (``PERSISTENT`` + ``NEW``) per frame.
* ``mean_track_length``: mean length in frames of all tracks, finished and still alive.
* ``inlier_ratio``: ``PERSISTENT / (PERSISTENT + OUTLIER)`` summed over frames (F-RANSAC).
* ``static_ratio`` (the paper's symptom of fixed-pattern noise): among tracks at least
  ``min_track_len`` frames long **during which the camera moved**, the share whose image position
  never left a ``static_px`` (0.5 px) radius around its first position.

"The camera moved" between a track's first and last frame is decided by the first source
available, recorded in ``motion_source``:

1. ``"gt"``: ground-truth poses (``update(..., gt_pose=)``): relative rotation above
   ``moving_rot_deg`` (1 deg) or translation above ``moving_trans_m`` (0.05 m).
2. ``"gyro"``: IMU samples (``update(..., imu=)``): gyro-integrated rotation above
   ``moving_rot_deg`` (blind to pure translation).
3. ``"flow"``: image flow: the sum over the track's frames of the per-frame ``flow_percentile``
   (90th) percentile of persistent features' frame-to-frame displacement exceeds
   ``moving_flow_px`` (2 px). A high percentile rather than the median, because when most
   features sit on the fixed pattern the median flow is ~0 although the camera moves.

A source is used only when every frame provided it. ``static_ratio`` is ``nan`` when no track
qualifies (e.g. a camera that never moves).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from harness.core.sequence import ImuBatch, Pose
from harness.core.so3 import gyro_rotation
from harness.core.tracks import OUTLIER, PERSISTENT


@dataclass
class TrackStatsConfig:
    static_px: float = 0.5
    """A track is static when it stays within this radius (px) of its first position."""
    min_track_len: int = 5
    """Tracks shorter than this many frames are not counted in the static ratio."""
    moving_rot_deg: float = 1.0
    moving_trans_m: float = 0.05
    moving_flow_px: float = 2.0
    flow_percentile: float = 90.0


@dataclass
class TrackStats:
    frames: int = 0
    features_per_frame: float = math.nan
    mean_track_length: float = math.nan
    n_tracks: int = 0
    inlier_ratio: float = math.nan
    static_ratio: float = math.nan
    n_tracks_counted: int = 0  # long enough, camera moved
    n_static: int = 0
    motion_source: str = ""

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass
class _Track:
    first_frame: int
    first_pt: np.ndarray
    last_frame: int
    length: int = 1
    max_disp: float = 0.0


class TrackStatsAccumulator:
    """Feed every frame with :meth:`update`; read :meth:`result` at any time."""

    def __init__(self, config: TrackStatsConfig | None = None) -> None:
        self.config = config or TrackStatsConfig()
        self._tracks: dict[int, _Track] = {}
        self._frame = 0
        self._live_sum = 0
        self._persistent = 0
        self._outlier = 0
        self._gt: list[np.ndarray | None] = []  # T_world_cam per frame
        self._gyro_R: list[np.ndarray] = [np.eye(3)]  # cumulative R_c0_ck per frame
        self._has_gyro = True
        self._flow_cum: list[float] = [0.0]  # cumulative flow up to each frame
        self._prev_t: int | None = None
        self._prev_pts: dict[int, np.ndarray] = {}

    def update(self, tf, gt_pose: Pose | None = None, imu: ImuBatch | None = None,
               T_imu_cam: np.ndarray | None = None) -> None:
        """Add one :class:`TrackFrame`; optional GT pose of the frame and IMU samples since the last."""

        k = self._frame
        self._gt.append(None if gt_pose is None else gt_pose.matrix())
        if k > 0:
            R = gyro_rotation(imu, self._prev_t, tf.t_ns, T_imu_cam) if self._prev_t is not None else None
            if R is None:
                self._has_gyro = False
                R = np.eye(3)
            self._gyro_R.append(self._gyro_R[-1] @ R)
            persistent = tf.status == PERSISTENT
            disp = [np.linalg.norm(p - self._prev_pts[i]) for i, p in zip(tf.ids[persistent], tf.pts[persistent])
                    if i in self._prev_pts]
            step = float(np.percentile(disp, self.config.flow_percentile)) if disp else 0.0
            self._flow_cum.append(self._flow_cum[-1] + step)
        live = tf.status != OUTLIER
        self._live_sum += int(live.sum())
        self._persistent += int(np.count_nonzero(tf.status == PERSISTENT))
        self._outlier += int(np.count_nonzero(tf.status == OUTLIER))
        for i, p in zip(tf.ids[live], tf.pts[live]):
            i = int(i)
            tr = self._tracks.get(i)
            if tr is None:
                self._tracks[i] = _Track(first_frame=k, first_pt=p.copy(), last_frame=k)
            else:
                tr.last_frame = k
                tr.length += 1
                tr.max_disp = max(tr.max_disp, float(np.linalg.norm(p - tr.first_pt)))
        self._prev_pts = {int(i): p for i, p in zip(tf.ids[live], tf.pts[live])}
        self._prev_t = int(tf.t_ns)
        self._frame += 1

    def _source(self) -> str:
        if self._gt and all(g is not None for g in self._gt):
            return "gt"
        if self._frame > 1 and self._has_gyro:
            return "gyro"
        return "flow"

    def _moved(self, a: int, b: int, source: str) -> bool:
        c = self.config
        if source == "gt":
            Ta, Tb = self._gt[a], self._gt[b]
            Rrel = Ta[:3, :3].T @ Tb[:3, :3]
            ang = math.degrees(math.acos(np.clip((np.trace(Rrel) - 1) / 2, -1, 1)))
            return ang > c.moving_rot_deg or float(np.linalg.norm(Tb[:3, 3] - Ta[:3, 3])) > c.moving_trans_m
        if source == "gyro":
            Rrel = self._gyro_R[a].T @ self._gyro_R[b]
            ang = math.degrees(math.acos(np.clip((np.trace(Rrel) - 1) / 2, -1, 1)))
            return ang > c.moving_rot_deg
        return self._flow_cum[b] - self._flow_cum[a] > c.moving_flow_px

    def result(self) -> TrackStats:
        n = self._frame
        if n == 0:
            return TrackStats()
        source = self._source()
        lengths = [t.length for t in self._tracks.values()]
        counted = static = 0
        for t in self._tracks.values():
            if t.length < self.config.min_track_len or not self._moved(t.first_frame, t.last_frame, source):
                continue
            counted += 1
            static += t.max_disp <= self.config.static_px
        denom = self._persistent + self._outlier
        return TrackStats(
            frames=n,
            features_per_frame=self._live_sum / n,
            mean_track_length=float(np.mean(lengths)) if lengths else math.nan,
            n_tracks=len(lengths),
            inlier_ratio=self._persistent / denom if denom else math.nan,
            static_ratio=static / counted if counted else math.nan,
            n_tracks_counted=counted,
            n_static=int(static),
            motion_source=source,
        )
