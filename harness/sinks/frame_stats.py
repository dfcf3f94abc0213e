"""Per-frame numbers both recording sinks log (Rerun and MCAP), computed from plain stage data.

For each variant and frame :class:`VariantLogState` turns the ``klt`` stage's
:class:`~harness.core.tracks.TrackFrame` and the denoised image into a :class:`FrameStats`
(features, static-feature ratio, WE, WDSI, flicker, denoiser latency) and keeps the last few
positions of every live feature id for track line strips. The flicker (the change of the variant's
error against the clean frame since the previous frame, :mod:`harness.eval.temporal`) is computed
on every frame (it needs the previous frame's error), None without clean frames.
:class:`OnlineAlignment` fits the monocular estimate so far to the ground truth so far (Sim(3),
Umeyama) so a viewer can draw it beside the ground truth while the run goes on.

Colours follow the paper's Fig. 7: green persistent, red new, purple outlier.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from harness.core.run_types import FrameData
from harness.core.tracks import NEW, OUTLIER, PERSISTENT, STATUS_NAMES, TrackFrame
from harness.eval.temporal import FlickerAccumulator


@dataclass
class FrameStatsConfig:
    """What both recording sinks compute per frame (shared fields of their configs)."""

    jpeg_quality: int = 75
    """JPEG quality of the logged frames (1-100); ignored when ``lossless``."""
    lossless: bool = False
    """Log frames losslessly (raw 8-bit) instead of JPEG (files several times larger)."""
    track_history: int = 10
    """Positions kept per live feature for the recent-track lines."""
    metrics_every: int = 1
    """Compute WE/WDSI every Nth frame (each is a wavelet decomposition of every variant's frame)."""
    wavelet_levels: int = 3
    """Haar levels for WE/WDSI (the paper: 3)."""
    align_every: int = 1
    """Refit the online Sim(3) alignment every Nth frame (it is O(frames so far))."""
    static_px: float = 0.5
    """Per-frame static-feature test radius (px), as the ``klt`` stage's default."""
    static_min_track_len: int = 5
    """Tracks shorter than this are not judged static, as the ``klt`` stage's default."""
    log_depth: bool = True
    """Record depth maps of a ``depth`` stage (as u16 millimetres)."""
    depth_every: int = 1
    """Record every Nth depth map."""

    # Options that must be >= 1 (subclasses extend the tuple).
    _POSITIVE = ("track_history", "metrics_every", "align_every", "wavelet_levels", "depth_every")

    def __post_init__(self) -> None:
        if not 1 <= int(self.jpeg_quality) <= 100:
            raise ValueError(f"jpeg_quality must be in 1..100, got {self.jpeg_quality}")
        for name in self._POSITIVE:
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")

#: RGB per feature status (paper Fig. 7).
STATUS_COLORS: dict[int, tuple[int, int, int]] = {
    PERSISTENT: (0, 200, 0),
    NEW: (230, 20, 20),
    OUTLIER: (160, 32, 240),
}

#: Distinct line colours for variants (ground truth is drawn in white/grey by the sinks).
VARIANT_COLORS: tuple[tuple[int, int, int], ...] = (
    (255, 140, 0), (30, 144, 255), (50, 205, 50), (220, 20, 60), (186, 85, 211), (255, 215, 0),
    (0, 206, 209), (244, 164, 96), (127, 255, 212), (199, 21, 133),
)

_METRICS_KEY = "_image_metrics"  # cache in FrameData.outputs so two sinks pay for WE/WDSI once


@dataclass
class ImageMetrics:
    """WE and WDSI of one variant's frame at ``levels`` wavelet levels (the cache of :func:`image_metrics`)."""

    levels: int
    we: float
    wdsi: float


def variant_color(i: int) -> tuple[int, int, int]:
    return VARIANT_COLORS[i % len(VARIANT_COLORS)]


def status_legend() -> list[tuple[int, str, tuple[int, int, int]]]:
    """``(class id, label, rgb)`` for each feature status."""
    return [(k, STATUS_NAMES[k], STATUS_COLORS[k]) for k in (PERSISTENT, NEW, OUTLIER)]


@dataclass
class FrameStats:
    """One variant's numbers for one frame."""

    features: int | None  # live features (persistent + new); None without a ``klt`` stage
    persistent: int | None
    new: int | None
    outliers: int | None
    static_ratio: float  # live tracks >= min length still within static_px of their start; nan if none
    denoise_ms: float
    we: float | None = None  # wavelet entropy of the variant's 8-bit frame (None on skipped frames)
    wdsi: float | None = None
    flicker: float | None = None  # mean |e_t - e_(t-1)|, e = image8 - clean8 (grey levels); None without
    # clean frames and on the first frame (harness.eval.temporal)

    def as_dict(self, timing: bool = True) -> dict[str, float | int | None]:
        d: dict[str, float | int | None] = {
            "features": self.features, "persistent": self.persistent, "new": self.new,
            "outliers": self.outliers,
            "static_ratio": None if not math.isfinite(self.static_ratio) else float(self.static_ratio),
            "we": self.we, "wdsi": self.wdsi,
            "flicker": None if self.flicker is None or not math.isfinite(self.flicker) else float(self.flicker),
        }  # fmt: skip
        if timing:
            d["denoise_ms"] = float(self.denoise_ms)
        return d


def image_metrics(fd: FrameData, levels: int = 3) -> tuple[float, float]:
    """``(WE, WDSI)`` of ``fd.image8``, computed once per frame and variant (cached in ``fd.outputs``)."""
    cached = fd.output(_METRICS_KEY, ImageMetrics)
    if cached is not None and cached.levels == levels:
        return cached.we, cached.wdsi
    from tidy.metrics import measure

    m = measure(fd.image8, levels=levels)
    fd.outputs[_METRICS_KEY] = ImageMetrics(levels=levels, we=float(m.we), wdsi=float(m.wdsi))
    return float(m.we), float(m.wdsi)


class VariantLogState:
    """What a sink remembers about one variant between frames (constant memory per live track).

    Args:
        track_history: positions kept per live feature id for line strips (including this frame).
        static_px, static_min_track_len: the per-frame static-feature test, as the ``klt`` stage's
            defaults (a track is static when, after ``static_min_track_len`` frames, it is still
            within ``static_px`` pixels of where it started).
    """

    def __init__(self, track_history: int = 10, static_px: float = 0.5, static_min_track_len: int = 5) -> None:
        self.track_history = max(1, int(track_history))
        self.static_px = float(static_px)
        self.static_min_track_len = int(static_min_track_len)
        self._first: dict[int, np.ndarray] = {}
        self._recent: dict[int, deque] = {}
        self._flicker = FlickerAccumulator()  # keeps the previous frame's error (image8 - clean8)

    def update(self, tf: TrackFrame | None, fd: FrameData, metrics: bool, levels: int = 3) -> FrameStats:
        """Consume this frame's ``TrackFrame`` (or None without a ``klt`` stage) and ``FrameData``."""
        fl = self._flicker.update(fd.image8, fd.clean8)  # every frame, whatever ``metrics``
        flicker = fl if math.isfinite(fl) else None
        if tf is None:
            we, wd = image_metrics(fd, levels) if metrics else (None, None)
            return FrameStats(None, None, None, None, math.nan, float(fd.denoise_ms), we, wd, flicker)
        status = np.asarray(tf.status)
        live = status != OUTLIER
        first: dict[int, np.ndarray] = {}
        recent: dict[int, deque] = {}
        n_old = n_static = 0
        # plain Python lists: per-element numpy scalars cost more than the work itself here
        for fid, p, ln, ok in zip(np.asarray(tf.ids).tolist(), np.asarray(tf.pts, dtype=np.float64).tolist(),
                                  np.asarray(tf.track_len).tolist(), live.tolist()):  # fmt: skip
            if not ok:
                continue
            p0 = self._first.get(fid, p)
            first[fid] = p0
            q = self._recent.get(fid)
            if q is None:
                q = deque(maxlen=self.track_history)
            q.append(p)
            recent[fid] = q
            if ln >= self.static_min_track_len:
                n_old += 1
                n_static += math.hypot(p[0] - p0[0], p[1] - p0[1]) <= self.static_px
        self._first, self._recent = first, recent
        we, wd = image_metrics(fd, levels) if metrics else (None, None)
        return FrameStats(
            features=int(np.count_nonzero(live)), persistent=int(np.count_nonzero(status == PERSISTENT)),
            new=int(np.count_nonzero(status == NEW)), outliers=int(np.count_nonzero(status == OUTLIER)),
            static_ratio=n_static / n_old if n_old else math.nan, denoise_ms=float(fd.denoise_ms), we=we, wdsi=wd,
            flicker=flicker,
        )  # fmt: skip

    def strips(self) -> list[np.ndarray]:
        """Recent positions ``[n <= track_history, 2]`` px of every live track seen at least twice."""
        return [np.asarray(q, dtype=np.float64) for q in self._recent.values() if len(q) > 1]


class OnlineAlignment:
    """Sim(3) alignment of a monocular estimate to the ground truth known so far.

    ``add(est_position, gt_position)`` records one frame where both are known; ``aligned()`` returns
    every recorded estimate position mapped by the Umeyama Sim(3) fitted to all pairs so far
    (``[N, 3]`` metres), or None while the geometry is degenerate (fewer than 3 pairs, or the
    estimate has not moved). Refitting costs O(N) per call; ``every`` refits only every few frames
    and reuses the last transform in between.
    """

    def __init__(self, every: int = 1) -> None:
        self.every = max(1, int(every))
        self._est: list[np.ndarray] = []
        self._gt: list[np.ndarray] = []
        self._sRt: tuple[float, np.ndarray, np.ndarray] | None = None
        self._since = 0

    def __len__(self) -> int:
        return len(self._est)

    def add(self, est_position: np.ndarray, gt_position: np.ndarray) -> None:
        self._est.append(np.asarray(est_position, dtype=np.float64).reshape(3))
        self._gt.append(np.asarray(gt_position, dtype=np.float64).reshape(3))

    def transform(self) -> tuple[float, np.ndarray, np.ndarray] | None:
        """The current ``(s, R [3,3], t [3])`` with ``gt ~ s R est + t``, or None."""
        self._since += 1
        if self._sRt is not None and self._since < self.every:
            return self._sRt
        self._since = 0
        if len(self._est) < 3:
            return None
        x = np.asarray(self._est).T
        y = np.asarray(self._gt).T
        if np.ptp(x, axis=1).max() < 1e-9 or np.ptp(y, axis=1).max() < 1e-9:
            return None
        from evo.core.geometry import GeometryException, umeyama_alignment

        try:
            R, t, s = umeyama_alignment(x, y, with_scale=True)
        except (GeometryException, np.linalg.LinAlgError):
            return None
        if not (np.isfinite(s) and s > 0 and np.all(np.isfinite(R)) and np.all(np.isfinite(t))):
            return None
        self._sRt = (float(s), R, t)
        return self._sRt

    def aligned(self) -> np.ndarray | None:
        sRt = self.transform()
        if sRt is None:
            return None
        s, R, t = sRt
        return s * np.asarray(self._est) @ R.T + t
