"""Pairing a bag's interleaved messages into frames: each image with the IMU samples up to its stamp
and with its auxiliary images (clean, right, clean right, depth) of the same stamp.

A bag records its topics interleaved in record time, and an image's IMU samples and auxiliary images
may be recorded after it. :class:`FrameSync` holds the images that are not complete yet and lets one
go once an IMU sample after it was seen (or the IMU stayed quiet for a while) and its auxiliary
images arrived (or ``aux_lag_ns`` of record time passed without them), so it holds the frames
waiting, never the bag.
"""

from __future__ import annotations

from collections import deque
from typing import Iterator

import numpy as np

from harness.core.sequence import Frame, ImuBatch

#: auxiliary topic kind -> the :class:`~harness.core.sequence.Frame` field it fills
AUX_FIELD = {"clean": "clean", "right": "right", "clean_right": "clean_right", "depth": "gt_depth"}


class FrameSync:
    """The frames waiting for their IMU samples and auxiliary images, in arrival order.

    ``aux_kinds``: the auxiliary kinds the bag has (keys of :data:`AUX_FIELD`); ``has_imu``: whether
    it has an IMU topic; ``aux_lag_ns``: how long (record time) a frame waits for an auxiliary
    image; ``imu_offset_ns``: the camera-IMU time offset, which a frame may wait for on top of
    the IMU's own lag. Feed it messages with :meth:`add_image`, :meth:`add_imu` and
    :meth:`add_aux`; take the complete frames with :meth:`ready` after each, the rest with
    :meth:`rest` at the end.
    """

    def __init__(self, aux_kinds: list[str], has_imu: bool, aux_lag_ns: int, imu_offset_ns: int):
        self.aux_kinds = list(aux_kinds)
        self.has_imu = has_imu
        self.aux_lag_ns = aux_lag_ns
        self.imu_wait_ns = 4 * aux_lag_ns + abs(imu_offset_ns)
        self.pending: deque[tuple[Frame, int]] = deque()  #: (frame, record time of its image)
        self.aux: dict[tuple[str, int], tuple[np.ndarray, int]] = {}  #: (kind, stamp) -> (image, record time)
        self.imu_t: list[int] = []
        self.imu_g: list[np.ndarray] = []
        self.imu_a: list[np.ndarray] = []
        self.emitted = 0  #: frames handed out so far

    def next_index(self) -> int:
        """The index the next image's frame gets."""
        return self.emitted + len(self.pending)

    def add_image(self, fr: Frame, bag_t: int) -> None:
        """A new frame, recorded at ``bag_t``; auxiliary images of its stamp already seen join it."""
        for k in self.aux_kinds:
            hit = self.aux.pop((k, fr.t_ns), None)
            if hit is not None:
                setattr(fr, AUX_FIELD[k], hit[0])
        self.pending.append((fr, bag_t))

    def add_imu(self, t_ns: int, gyro: np.ndarray, accel: np.ndarray) -> None:
        """One IMU sample on the camera clock; samples recorded out of order are kept sorted."""
        imu_t, imu_g, imu_a = self.imu_t, self.imu_g, self.imu_a
        imu_t.append(t_ns)
        imu_g.append(gyro)
        imu_a.append(accel)
        if len(imu_t) > 1 and imu_t[-1] < imu_t[-2]:
            order = np.argsort(imu_t, kind="stable")
            imu_t[:] = [imu_t[i] for i in order]
            imu_g[:] = [imu_g[i] for i in order]
            imu_a[:] = [imu_a[i] for i in order]

    def add_aux(self, kind: str, t_ns: int, image: np.ndarray, bag_t: int) -> None:
        """An auxiliary image of stamp ``t_ns``: to its waiting frame, else kept for the frame to come.
        Kept images whose frame did not come within ``aux_lag_ns`` are dropped."""
        for fr, _b in self.pending:
            if fr.t_ns == t_ns:
                setattr(fr, AUX_FIELD[kind], image)
                break
        else:
            self.aux[(kind, t_ns)] = (image, bag_t)
        for key in [k for k, v in self.aux.items() if bag_t - v[1] > self.aux_lag_ns]:
            del self.aux[key]

    def ready(self, now: int) -> Iterator[Frame]:
        """The waiting frames that are complete at record time ``now``, oldest first."""
        while self.pending and self._complete(self.pending[0][0], self.pending[0][1], now):
            yield self._with_imu(self.pending.popleft()[0])
            self.emitted += 1

    def rest(self) -> Iterator[Frame]:
        """Every waiting frame, complete or not (the bag ended)."""
        while self.pending:
            yield self._with_imu(self.pending.popleft()[0])
            self.emitted += 1

    def _complete(self, fr: Frame, bag_t: int, now: int) -> bool:
        late = now - bag_t
        if self.has_imu and not (self.imu_t and self.imu_t[-1] > fr.t_ns) and late <= self.imu_wait_ns:
            return False
        missing = [k for k in self.aux_kinds if getattr(fr, AUX_FIELD[k]) is None]
        return not missing or late > self.aux_lag_ns

    def _with_imu(self, fr: Frame) -> Frame:
        """``fr`` with the IMU samples up to its stamp, which leave the buffer."""
        n = 0
        while n < len(self.imu_t) and self.imu_t[n] <= fr.t_ns:
            n += 1
        if self.has_imu:
            fr.imu = ImuBatch(np.array(self.imu_t[:n], np.int64), np.array(self.imu_g[:n]).reshape(-1, 3),
                              np.array(self.imu_a[:n]).reshape(-1, 3))
            del self.imu_t[:n], self.imu_g[:n], self.imu_a[:n]
        return fr
