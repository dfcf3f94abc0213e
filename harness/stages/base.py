"""What a pipeline stage is: plain data in, plain data out.

Two kinds of stage:

* :class:`Stage` - runs inside one variant's branch (after that variant's denoiser), once per
  trial: it reads and writes :class:`FrameData` (``klt`` writes ``outputs["klt"]``, ``odometry``
  reads it). ``summary()`` returns the plain metrics the stage contributes to ``metrics.json``.
* :class:`Sink` - sees every variant's data of one frame at once (Rerun, MCAP, reports). Sinks
  own file formats; the runner never does.

Each stage class declares a ``Config`` dataclass; its YAML ``params`` are validated against it.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from harness.datasets.base import Frame, Sequence, Trajectory


@dataclass
class StageContext:
    """What a stage knows about the run it is part of."""

    sequence: Sequence
    variant: str
    trial: int
    seed: int
    ground_truth: Trajectory | None
    out_dir: Path | None = None


@dataclass
class FrameData:
    """One frame as seen by one variant's branch."""

    frame: Frame
    input8: np.ndarray  # tone-mapped 8-bit input (noisy), [H, W] uint8
    image8: np.ndarray  # this variant's denoised 8-bit image, [H, W] uint8
    denoise_ms: float = 0.0  # time to denoise the left image (image8) only
    right8: np.ndarray | None = None  # right stereo image, tone-mapped and denoised like image8; set only
    # when a stage of the pipeline declares ``needs_right`` (else None), [H, W] uint8
    outputs: dict[str, Any] = field(default_factory=dict)  # stage name -> its per-frame output


@dataclass
class RunContext:
    """What a sink knows: the sequence, the variants, where the run writes."""

    sequence: Sequence
    pipeline: str
    variants: list[str]
    out_dir: Path
    ground_truth: Trajectory | None
    options: dict[str, Any] = field(default_factory=dict)


class Stage(abc.ABC):
    """A per-variant, per-trial stage."""

    name: ClassVar[str]
    Config: ClassVar[type]
    needs_right: ClassVar[bool] = False
    """True when the stage reads ``FrameData.right8``: the runner then tone-maps each frame's right
    image (sharing the left's range) and denoises it with the variant's own denoiser. A stage whose
    need depends on its config may override it with a property (the runner asks the instances)."""

    def __init__(self, config: Any, ctx: StageContext) -> None:
        self.config = config
        self.ctx = ctx

    @abc.abstractmethod
    def process(self, fd: FrameData) -> None:
        """Consume one frame; write this stage's output into ``fd.outputs[self.name]``."""

    def summary(self) -> dict[str, Any]:
        """Plain metrics for ``metrics.json`` (numbers, strings, lists)."""
        return {}

    def artifacts(self) -> dict[str, Any]:
        """Non-metric results the runner may save (e.g. ``{"trajectory": Trajectory}``)."""
        return {}


class Sink(abc.ABC):
    """A stage that observes all variants of each frame (logging, recording)."""

    name: ClassVar[str]
    Config: ClassVar[type]

    def __init__(self, config: Any, ctx: RunContext) -> None:
        self.config = config
        self.ctx = ctx

    @abc.abstractmethod
    def observe(self, frame: Frame, per_variant: dict[str, FrameData]) -> None:
        """Record one frame (trial 0 of each variant)."""

    def close(self, result: Any | None = None) -> None:
        """Flush and close; ``result`` is the RunResult when the run completed, else None."""
