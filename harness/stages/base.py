"""What a pipeline stage is: plain data in, plain data out.

A :class:`Stage` runs inside one variant's branch (after that variant's denoiser), once per
trial: it reads and writes :class:`~harness.core.run_types.FrameData` (``klt`` writes
``outputs["klt"]``, ``odometry`` reads it). ``summary()`` returns the plain metrics the stage
contributes to ``metrics.json``. The other kind of component, which sees every variant of a frame
at once, is a sink (:mod:`harness.sinks.base`).

Each stage class declares a ``Config`` dataclass; its YAML ``params`` are validated against it.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from harness.core.run_types import FrameData
from harness.core.sequence import Sequence, Trajectory


@dataclass
class StageContext:
    """What a stage knows about the run it is part of."""

    sequence: Sequence
    variant: str
    trial: int
    seed: int
    ground_truth: Trajectory | None
    out_dir: Path | None = None

    def width_scale(self, reference_width: int) -> float:
        """Camera width / ``reference_width`` (1 when ``reference_width`` is 0): the factor by which
        a pixel threshold tuned for an image ``reference_width`` wide scales to this sequence."""
        return self.sequence.camera.width / reference_width if reference_width else 1.0


class Stage(abc.ABC):
    """A per-variant, per-trial stage."""

    name: ClassVar[str]
    Config: ClassVar[type]
    shared_across_trials: ClassVar[bool] = False
    """True for a stage whose output does not depend on the trial's seed: the runner then builds it
    once per variant, runs it in trial 0 only and hands its per-frame output to the other trials.
    A stage whose randomness or arithmetic another CPU may change must stay per trial (the ``tio``
    KLT tracker is: its trials differ in their seeds and input dither)."""
    needs_ground_truth: ClassVar[bool] = False
    """True for a stage whose metrics are computed against the ground-truth trajectory (odometry):
    ``harness regress`` then refuses a sequence without one, with the reader's reason."""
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

    def warnings(self) -> dict[str, int]:
        """Counts of events worth a user's attention (e.g. a non-finite motion prior dropped); the
        runner sums them over trials into the variant's metrics and the run's ``warnings``."""
        return {}
