"""The VIO's fixed-lag window: a gtsam smoother over keyframe states and landmarks.

:class:`SmootherWindow` owns the smoother (:class:`gtsam.IncrementalFixedLagSmoother` or
:class:`gtsam.BatchFixedLagSmoother`), its lag (``window_keyframes`` keyframes, or ``window_s``
seconds when positive) and the stamp each key carries; it updates, gives the estimate and tells which
keys it still holds. What goes into the graph is :mod:`harness.vo.vio`'s.
"""

from __future__ import annotations

import time

from harness.errors import HarnessError


class SmootherWindow:
    """One segment's smoother; :class:`~harness.vo.vio.VioConfig` gives its kind and lag."""

    def __init__(self, gtsam, config) -> None:
        self.gtsam, self.config = gtsam, config
        g, cfg = gtsam, config
        if cfg.smoother == "batch":
            p = g.LevenbergMarquardtParams()
            p.setMaxIterations(int(cfg.lm_iterations))
            self.smoother = g.BatchFixedLagSmoother(self.lag(), p)
        elif cfg.smoother == "isam2":
            p = g.ISAM2Params()
            p.setRelinearizeThreshold(0.01)
            p.relinearizeSkip = 1
            self.smoother = g.IncrementalFixedLagSmoother(self.lag(), p)
        else:
            raise HarnessError(f"vio: unknown smoother {cfg.smoother!r}; valid: isam2, batch")

    def lag(self) -> float:
        """The lag in the stamps' unit: seconds, or keyframes (half a keyframe short of the count)."""
        cfg = self.config
        return float(cfg.window_s) if cfg.window_s > 0 else float(cfg.window_keyframes) - 0.5

    def stamp(self, k: int, t_ns: int) -> float:
        """The stamp of keyframe ``k`` at ``t_ns``: its time (s) or its index."""
        return float(t_ns) * 1e-9 if self.config.window_s > 0 else float(k)

    def update(self, graph, values, stamps, extra: int | None = None) -> float:
        """One smoother update (and ``extra`` more ISAM2 iterations, default ``lm_iterations``); seconds taken."""
        t0 = time.perf_counter()
        self.smoother.update(graph, values, stamps)
        if self.config.smoother == "isam2":
            for _ in range(int(self.config.lm_iterations if extra is None else extra)):
                self.smoother.update()
        return time.perf_counter() - t0

    def estimate(self):
        """The current estimate of every key in the window (:class:`gtsam.Values`)."""
        return self.smoother.calculateEstimate()

    def alive(self) -> set[int]:
        """The keys the window still holds (the rest were marginalised)."""
        return {int(key) for key in self.smoother.timestamps().keys()}
