"""What a run returns: per variant its combined metrics and trials, and the run around them.

:func:`harness.runner.run` builds a :class:`RunResult`; the report files, the recording sinks'
closing summaries and the CLI read it (:mod:`harness.sinks.report`, :meth:`harness.sinks.base.Sink.close`).
It sits in the bottom layer so that every reader can name the type without importing the runner.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harness.core.sequence import Trajectory


@dataclass
class VariantResult:
    """One variant's outcome: combined metrics over trials plus each trial's own."""

    name: str
    denoiser: str
    metrics: dict[str, Any]
    trials: list[dict[str, Any]]
    artifacts: dict[str, Any] = field(default_factory=dict)  # representative trial: trajectory, per-frame series


@dataclass
class RunResult:
    """One pipeline on one sequence: every variant's result, the ground truth and what the run saw."""

    pipeline: str
    dataset: str
    sequence: str
    n_frames: int
    variants: dict[str, VariantResult]
    ground_truth: Trajectory | None
    out_dir: Path | None = None
    warnings: dict[str, int] = field(default_factory=dict)
    config: dict[str, Any] = field(default_factory=dict)
    wall_s: float = 0.0
    gt_length_m: float | None = None
    """Ground-truth path length over the processed frames (``None`` without ground truth)."""
    gt_missing: str | None = None
    """Why there is no ground truth (the reader's ``gt_missing_reason``), when there is none."""
    image_size: tuple[int, int] | None = None
    """The frames' ``(width, height)``."""
    comparisons: list[Any] = field(default_factory=list)
    """The variants' ATE trials compared (:class:`harness.eval.compare.Comparison`, one per pair the
    pipeline's ``compare:`` names, Holm-corrected over them); empty with fewer than 2 trials."""

    def metrics(self) -> dict[str, Any]:
        """The content of ``metrics.json``."""
        return {
            "pipeline": self.pipeline,
            "dataset": self.dataset,
            "sequence": self.sequence,
            "frames": self.n_frames,
            "gt_length_m": self.gt_length_m,
            "gt_missing": self.gt_missing,
            "image_size": None if self.image_size is None else list(self.image_size),
            "warnings": dict(self.warnings),
            "wall_s": self.wall_s,
            "variants": {k: {"denoiser": v.denoiser, **v.metrics, "trials": v.trials} for k, v in self.variants.items()},
            "comparisons": [c.to_dict() for c in self.comparisons],
        }

    def table(self) -> str:
        """The plain-text table the CLI prints (:func:`harness.core.run_table.format_table`)."""
        from harness.core.run_table import format_table

        return format_table(self)
