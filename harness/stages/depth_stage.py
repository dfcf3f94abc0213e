"""The ``depth`` stage: estimate depth on each variant's denoised frames and score it against ground truth.

Every ``every_n``-th frame the stage runs its estimator (:mod:`harness.depth`: ``stereo-sgbm`` on
the variant's denoised left and right images, or a monocular model on the left one), writes a
:class:`DepthFrame` into ``fd.outputs["depth"]`` (sinks may log the map) and, when the frame carries
``gt_depth``, scores it with :func:`harness.eval.depth.depth_metrics` (MS2/ViViD protocol: cap per
dataset, median scaling only for non-metric estimators, invalid ground truth masked, stereo holes
masked and reported as ``density``, or filled with ``holes: fill``). A sequence whose depth ground
truth has its own size (``resize_depth_prediction_to_gt``, ViViD as Shin et al. prepared it) is
scored at that size: the prediction is resized to it (:func:`harness.eval.depth.resize_depth_prediction`).

``summary()``: the image-averaged ``abs_rel, sq_rel, rmse, rmse_log, a1, a2, a3``, ``density``,
``depth_frames`` (frames scored), ``depth_skipped`` (frames with nothing to score), ``max_depth``,
``median_scaling``, ``depth_ms`` (estimator time per frame) and ``flicker``, the variant's
temporal instability against the clean frames on every frame, not only every ``every_n``-th
(:mod:`harness.eval.temporal`; NaN without clean frames).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from harness.depth.base import make_estimator
from harness.errors import HarnessError
from harness.eval.depth import (HOLE_MODES, MIN_DEPTH, DepthAccumulator, DepthMetrics, default_max_depth, depth_metrics,
                                 resize_depth_prediction)
from harness.eval.temporal import FlickerAccumulator
from harness.core.run_types import FrameData
from harness.stages.base import Stage, StageContext


@dataclass
class DepthStageConfig:
    """Which estimator, how often, and how it is scored."""

    estimator: str = "stereo-sgbm"
    """A name from harness.depth (stereo-sgbm, onnx-mono, torchscript-mono, depth-anything, or a plug-in)."""
    params: dict[str, Any] = field(default_factory=dict)
    """The estimator's own parameters (validated against its Config)."""
    every_n: int = 1
    """Estimate on every n-th frame only (frame index % n == 0), to save time."""
    max_depth: float | None = None
    """Evaluation cap (m); None: the dataset's (indoor 10 m, outdoor 80 m; harness.eval.depth)."""
    min_depth: float = MIN_DEPTH
    """Ground truth at or below this (m) is invalid; predictions are clamped to [min_depth, max_depth]."""
    median_scaling: str = "auto"
    """auto (only when the estimator is not metric), always or never."""
    holes: str = "mask"
    """mask (score valid predictions only, report density) or fill (row-wise background fill first)."""

    def __post_init__(self) -> None:
        if self.every_n < 1:
            raise ValueError(f"every_n must be >= 1, got {self.every_n}")
        if self.median_scaling not in ("auto", "always", "never"):
            raise ValueError(f"median_scaling must be auto, always or never, got {self.median_scaling!r}")
        if self.holes not in HOLE_MODES:
            raise ValueError(f"holes must be one of {', '.join(HOLE_MODES)}, got {self.holes!r}")
        if self.max_depth is not None and not self.max_depth > self.min_depth:
            raise ValueError(f"max_depth ({self.max_depth}) must exceed min_depth ({self.min_depth})")


@dataclass
class DepthFrame:
    """What the stage leaves in ``fd.outputs["depth"]`` for one estimated frame."""

    depth: np.ndarray  # float32 [H, W], metres (relative when not is_metric), 0 = invalid
    is_metric: bool
    max_depth: float  # the evaluation cap, handy as a colour-map range
    metrics: DepthMetrics | None  # None when the frame has no ground-truth depth
    ms: float  # estimator time


class DepthStage(Stage):
    name = "depth"
    Config = DepthStageConfig

    def __init__(self, config: DepthStageConfig, ctx: StageContext) -> None:
        super().__init__(config, ctx)
        self.estimator = make_estimator(config.estimator, config.params, where=f"stage depth ({ctx.variant})")
        seq = ctx.sequence
        self.max_depth = float(config.max_depth or default_max_depth(seq.dataset, seq.name))
        if config.median_scaling == "auto":
            self.median_scaling = not self.estimator.is_metric
        else:
            self.median_scaling = config.median_scaling == "always"
        if self.estimator.needs_stereo and seq.stereo is None:
            raise HarnessError(
                f"{seq.source or seq.name}: depth estimator {config.estimator!r} needs a stereo sequence "
                f"(no stereo calibration); try a monocular estimator or a stereo sequence"
            )
        self.acc = DepthAccumulator()
        self.ms: list[float] = []
        self.abs_rel_per_frame: list[float] = []
        self.frame_index: list[int] = []
        self.flicker = FlickerAccumulator()
        self.flicker_per_frame: list[float] = []

    @property
    def needs_right(self) -> bool:  # type: ignore[override]
        return self.estimator.needs_stereo

    def process(self, fd: FrameData) -> None:
        self.flicker_per_frame.append(self.flicker.update(fd.image8, fd.clean8))  # every frame
        if fd.frame.index % self.config.every_n:
            return
        if self.estimator.needs_stereo and fd.right8 is None:
            raise HarnessError("stage depth: no right image reached the stage (the runner sets FrameData.right8 for needs_right stages)")
        seq = self.ctx.sequence
        t0 = time.perf_counter()
        depth = self.estimator.estimate(fd.image8, fd.right8, seq.camera, seq.stereo)
        ms = (time.perf_counter() - t0) * 1e3
        self.ms.append(ms)
        depth = np.asarray(depth, dtype=np.float32)
        if depth.shape != fd.image8.shape:
            raise HarnessError(
                f"depth estimator {self.config.estimator!r} returned {list(depth.shape)} for a {list(fd.image8.shape)} frame"
            )
        metrics = None
        if fd.frame.gt_depth is not None:
            scored = depth
            if fd.frame.gt_depth.shape != depth.shape and getattr(seq, "resize_depth_prediction_to_gt", False):
                # ViViD (Shin et al.): GT depth at its own size; score at it, as eval_depth.py does
                scored = resize_depth_prediction(depth, fd.frame.gt_depth.shape)
            metrics = depth_metrics(scored, fd.frame.gt_depth, max_depth=self.max_depth, min_depth=self.config.min_depth,
                                    median_scaling=self.median_scaling, holes=self.config.holes)  # fmt: skip
            self.acc.add(metrics)
            self.abs_rel_per_frame.append(metrics.abs_rel)
            self.frame_index.append(fd.frame.index)
        fd.outputs["depth"] = DepthFrame(depth=depth, is_metric=self.estimator.is_metric, max_depth=self.max_depth,
                                         metrics=metrics, ms=ms)  # fmt: skip

    def summary(self) -> dict[str, Any]:
        m = self.acc.result()
        out = {k: getattr(m, k) for k in ("abs_rel", "sq_rel", "rmse", "rmse_log", "a1", "a2", "a3", "density")}
        out.update(
            depth_frames=len(self.acc.images),
            depth_skipped=self.acc.n_skipped,
            max_depth=self.max_depth,
            median_scaling=self.median_scaling,
            depth_estimator=self.config.estimator,
            depth_ms=float(np.mean(self.ms)) if self.ms else math.nan,
            flicker=self.flicker.result(),
        )
        return out

    def artifacts(self) -> dict[str, Any]:
        return {
            "depth_abs_rel_per_frame": np.asarray(self.abs_rel_per_frame),
            "depth_frame_index": np.asarray(self.frame_index, dtype=np.int64),
            "flicker_per_frame": np.asarray(self.flicker_per_frame, dtype=np.float64),
        }
