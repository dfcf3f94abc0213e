"""The IMU samples a visual-inertial estimator has received, and their integration between two instants.

Samples arrive in per-frame batches (:class:`~harness.core.sequence.ImuBatch`, on the camera clock
as the readers give them). A time offset still left in the data (``t_stamp = t_true + offset``) is
removed here, once, so everything downstream works on true times.

Integration (``interpolation``): ``linear`` takes each piece between consecutive stamps at
the midpoint of the samples linearly interpolated (the trapezoid rule on whole sample intervals),
which is second-order accurate and has no time bias; ``hold`` (default) is zero-order hold backwards, as
:func:`harness.core.so3.gyro_rotation`: a sample's rate holds over the interval that ends at its
stamp, which delays the signal by half a sample period (5 ms at 100 Hz). Past the newest sample
the newest rate is held (with a positive offset the last ``offset`` seconds before a frame have not
arrived yet).
"""

from __future__ import annotations

import numpy as np

from harness.core.sequence import ImuBatch


class ImuBuffer:
    """Samples in time order: ``t_ns [N]`` (true time), ``gyro [N, 3]``, ``accel [N, 3]``."""

    def __init__(self, offset_s: float = 0.0, use_accel: bool = True, interpolation: str = "hold") -> None:
        if interpolation not in ("linear", "hold"):
            raise ValueError(f"ImuBuffer: unknown interpolation {interpolation!r}; valid: linear, hold")
        self.offset_ns = int(round(float(offset_s) * 1e9))
        self.use_accel = bool(use_accel)
        self.interpolation = interpolation
        self.t = np.zeros(0, np.int64)
        self.gyro = np.zeros((0, 3))
        self.accel = np.zeros((0, 3))

    def __len__(self) -> int:
        return int(len(self.t))

    def add(self, batch: ImuBatch | None) -> None:
        """Append a batch (samples older than the newest held are dropped: the stream is ordered)."""
        if batch is None or len(batch) == 0:
            return
        t = np.asarray(batch.t_ns, np.int64) - self.offset_ns
        keep = t > (self.t[-1] if len(self.t) else np.iinfo(np.int64).min)
        if not keep.any():
            return
        self.t = np.concatenate([self.t, t[keep]])
        self.gyro = np.vstack([self.gyro, np.asarray(batch.gyro, np.float64)[keep]])
        self.accel = np.vstack([self.accel, np.asarray(batch.accel, np.float64)[keep]])

    def shifted(self, batch: ImuBatch | None) -> ImuBatch | None:
        """``batch`` on true time (for a consumer that takes batches, e.g. a gyro prior)."""
        if batch is None or self.offset_ns == 0:
            return batch
        return ImuBatch(np.asarray(batch.t_ns, np.int64) - self.offset_ns, batch.gyro, batch.accel)

    def trim(self, t_ns: int) -> None:
        """Forget samples not needed to integrate from ``t_ns`` on (one before it is kept)."""
        k = int(np.searchsorted(self.t, int(t_ns), side="right")) - 1
        if k > 0:
            self.t, self.gyro, self.accel = self.t[k:], self.gyro[k:], self.accel[k:]

    def intervals(self, t0_ns: int, t1_ns: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The piecewise-constant rates over ``[t0, t1]``: ``gyro [M, 3]``, ``accel [M, 3]``, ``dt [M]`` s.

        The accelerometer reads zero when ``use_accel`` is off (the estimator then learns nothing
        from it but gravity: its covariance is made huge by the caller)."""
        if t1_ns <= t0_ns or len(self.t) == 0:
            return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0)
        inside = (self.t > t0_ns) & (self.t < t1_ns)
        ts = self.t[inside]
        edges = np.concatenate([[t0_ns], ts, [t1_ns]]).astype(np.int64)
        dt = np.diff(edges).astype(np.float64) * 1e-9
        if self.interpolation == "hold":
            # the rate over (edges[m], edges[m+1]] is the first sample stamped at or after edges[m+1]
            idx = np.minimum(np.searchsorted(self.t, edges[1:], side="left"), len(self.t) - 1)
            gyro, acc = self.gyro[idx], self.accel[idx]
        else:
            mid = 0.5 * (edges[:-1] + edges[1:]).astype(np.float64)
            tf = (self.t - self.t[0]).astype(np.float64)
            mid -= float(self.t[0])
            gyro = np.column_stack([np.interp(mid, tf, self.gyro[:, k]) for k in range(3)])
            acc = np.column_stack([np.interp(mid, tf, self.accel[:, k]) for k in range(3)])
        if not self.use_accel:
            acc = np.zeros_like(acc)
        return gyro, acc, dt

    def integrate(self, pim, t0_ns: int, t1_ns: int) -> None:
        """Add ``[t0, t1]`` to a gtsam preintegration (``integrateMeasurement(acc, gyro, dt)``)."""
        g, a, dt = self.intervals(t0_ns, t1_ns)
        for gk, ak, dk in zip(g, a, dt):
            if dk > 0:
                pim.integrateMeasurement(ak, gk, dk)
