"""The ``klt`` stage (:class:`KLTStage`): the KLT tracker (:mod:`harness.vo.klt`) in a pipeline.

It tracks each frame of its variant (once per trial, on the frame plus the trial's own
sub-grey-level dither, see :class:`KLTStageConfig`), writes the
:class:`~harness.core.tracks.TrackFrame` into ``fd.outputs["klt"]`` and accumulates the track
statistics (features per frame, track length, inlier ratio, static-feature ratio) and the variant's
``flicker`` against the clean frames (:mod:`harness.eval.temporal`; NaN without them). The
``odometry`` stage (:mod:`harness.stages.odometry_stage`) reads its output.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from harness.eval.temporal import FlickerAccumulator
from harness.eval.track_stats import TrackStatsAccumulator, TrackStatsConfig
from harness.core.run_types import FrameData
from harness.stages.base import Stage, StageContext
from harness.core.tracks import OUTLIER
from harness.vo.klt import KLTConfig, KLTTracker


@dataclass
class KLTStageConfig(KLTConfig):
    """:class:`KLTConfig` plus the static-feature statistics' thresholds."""

    static_px: float = 0.5
    """A track is static when it stays within this radius (px) of its first position."""
    static_min_track_len: int = 5
    """Tracks shorter than this are not judged static or moving."""
    reference_width: int = 640
    """``min_distance`` is for an image this wide and scales with the sequence's camera width, so
    a 320-px camera gets as many features, as evenly spread (0: use it as given)."""
    dither_fraction: float = 0.01
    """Share of the pixels that the tracker sees moved by +-1 grey level (random sign), a fresh draw
    per trial and frame, seeded by the trial: the trials' perturbation of the whole front-end (an
    RMS change of 0.1 grey level at 0.01). The odometry grows a change of one pose in its last
    digits into a different trajectory, so a trial must perturb what another CPU or build would,
    not only the RANSAC seeds. 0: no dither. The flicker metric reads the undithered frame."""

    def __post_init__(self) -> None:
        if not 0.0 <= float(self.dither_fraction) <= 0.5:
            from harness.errors import HarnessError

            raise HarnessError(f"klt: dither_fraction must be in [0, 0.5], got {self.dither_fraction}")


def dither_u8(img: np.ndarray, fraction: float, rng: np.random.Generator) -> np.ndarray:
    """``img`` (``[H, W]`` uint8) with ``round(fraction * H * W)`` pixels, drawn with replacement,
    moved by +1 or -1 grey level (clipped to 0..255); ``img`` itself when ``fraction`` is 0 or the
    frame is constant (a flat frame has nothing to perturb: dithered, it would show the tracker
    corners that are not there)."""
    n = int(round(float(fraction) * img.size))
    if n == 0 or img.size == 0 or int(img.min()) == int(img.max()):
        return img
    out = img.copy()
    flat = out.reshape(-1)
    idx = rng.integers(0, img.size, n)
    step = rng.integers(0, 2, n, dtype=np.int16) * 2 - 1
    flat[idx] = np.clip(flat[idx].astype(np.int16) + step, 0, 255).astype(np.uint8)
    return out


class KLTStage(Stage):
    """KLT tracking of one variant in one trial: the trial's seed selects its F-RANSAC samples and
    its dither of the input (``dither_fraction``), so trials sample the tracker as well as the
    odometry."""

    name = "klt"
    Config = KLTStageConfig

    def __init__(self, config: KLTStageConfig, ctx: StageContext) -> None:
        super().__init__(config, ctx)
        klt_fields = {f.name for f in dataclasses.fields(KLTConfig)}
        kcfg = KLTConfig(**{k: v for k, v in dataclasses.asdict(config).items() if k in klt_fields})
        kcfg.seed = int(config.seed) + ctx.seed
        kcfg.min_distance = config.min_distance * ctx.width_scale(config.reference_width)
        self.tracker = KLTTracker(kcfg, T_imu_cam=ctx.sequence.T_imu_cam)
        self._n = 0  # frames seen: with the trial's seed, it seeds each frame's dither
        self.stats = TrackStatsAccumulator(
            TrackStatsConfig(static_px=config.static_px, min_track_len=config.static_min_track_len)
        )
        self._first: dict[int, np.ndarray] = {}
        self.features_per_frame: list[int] = []
        self.static_per_frame: list[float] = []
        self.flicker = FlickerAccumulator()
        self.flicker_per_frame: list[float] = []

    def process(self, fd: FrameData) -> None:
        seq = self.ctx.sequence
        self.flicker_per_frame.append(self.flicker.update(fd.image8, fd.clean8))
        img = fd.image8
        if self.config.dither_fraction > 0:
            rng = np.random.default_rng([self.tracker.config.seed, self._n])
            img = dither_u8(img, self.config.dither_fraction, rng)
        self._n += 1
        tf = self.tracker.track(img, seq.camera, fd.frame.t_ns, fd.frame.imu)
        fd.outputs["klt"] = tf
        self.stats.update(tf, gt_pose=fd.frame.gt_pose, imu=fd.frame.imu, T_imu_cam=seq.T_imu_cam)
        live = tf.status != OUTLIER
        self.features_per_frame.append(int(np.count_nonzero(live)))
        # Per-frame view of the static symptom: live tracks >= min length still within static_px of
        # where they started (the run-level static_ratio also requires that the camera moved).
        first = {}
        n_old = n_static = 0
        for fid, p, ln, ok in zip(tf.ids, tf.pts, tf.track_len, live):
            if not ok:
                continue
            p0 = self._first.get(int(fid), p)
            first[int(fid)] = p0
            if ln >= self.config.static_min_track_len:
                n_old += 1
                n_static += bool(np.hypot(*(p - p0)) <= self.config.static_px)
        self._first = first
        self.static_per_frame.append(n_static / n_old if n_old else math.nan)

    def summary(self) -> dict[str, Any]:
        return {**self.stats.result().as_dict(), "flicker": self.flicker.result()}

    def artifacts(self) -> dict[str, Any]:
        return {
            "features_per_frame": np.asarray(self.features_per_frame),
            "static_ratio_per_frame": np.asarray(self.static_per_frame),
            "flicker_per_frame": np.asarray(self.flicker_per_frame, dtype=np.float64),
        }
