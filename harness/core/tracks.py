"""What a feature tracker hands downstream: one frame's features and their status codes.

The KLT tracker (:mod:`harness.vo.klt`) writes :class:`TrackFrame`; odometry, the track
statistics (:mod:`harness.eval.track_stats`) and the recording sinks read it, so it lives below all
of them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PERSISTENT = 0  # tracked from the previous frame and an F-RANSAC inlier
NEW = 1  # detected in this frame
OUTLIER = 2  # tracked, but rejected by F-RANSAC: reported in this frame, then dropped
STATUS_NAMES = {PERSISTENT: "persistent", NEW: "new", OUTLIER: "outlier"}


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
