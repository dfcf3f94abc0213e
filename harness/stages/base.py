"""What a pipeline stage is: plain data in, plain data out.

A :class:`Stage` runs inside one variant's branch (after that variant's denoiser), once per
trial: it reads and writes :class:`~harness.core.run_types.FrameData` (``klt`` writes a
:class:`~harness.core.tracks.TrackFrame` to ``outputs["klt"]``, ``odometry`` reads it with
``fd.output("klt", TrackFrame)``). ``summary()`` returns the plain metrics the stage
contributes to ``metrics.json``. The other kind of component, which sees every variant of a frame
at once, is a sink (:mod:`harness.sinks.base`).

Each stage class declares a ``Config`` dataclass; its YAML ``params`` are validated against it.

Trials: the runner merges each trial's stage summaries into one dict per trial and asks every stage
class, in pipeline order, two questions about that list: :meth:`Stage.representative_trial` (whose
files stand for the variant) and :meth:`Stage.combine` (its own combination of keys); every key no
stage combined is combined by :func:`combine_trials`.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from harness.core.run_types import FrameData
from harness.core.sequence import Sequence, Trajectory


def combine_trials(summaries: list[dict[str, Any]]) -> dict[str, Any]:
    """Generic combination: numbers -> median of finite values (ints that are None in some trials:
    median of the others), bools -> majority, else trial 0."""
    if not summaries:
        return {}
    out: dict[str, Any] = {}
    for key in summaries[0]:
        vals = [s.get(key) for s in summaries]
        if all(isinstance(v, bool) for v in vals):
            out[key] = sum(vals) * 2 > len(vals)
        elif all(v is None or (isinstance(v, int) and not isinstance(v, bool)) for v in vals) and any(
            v is not None for v in vals
        ):  # e.g. init_frame: None where a trial never initialised
            ints = [v for v in vals if v is not None]
            out[key] = int(round(float(np.median(ints))))
        elif all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
            finite = [float(v) for v in vals if math.isfinite(float(v))]
            med = float(np.median(finite)) if finite else math.nan
            out[key] = int(round(med)) if all(isinstance(v, int) for v in vals) and finite else med
        else:
            out[key] = vals[0]
    return out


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
        """Consume one frame; write this stage's output (a dataclass) into ``fd.outputs[self.name]``,
        where later stages and the sinks read it with :meth:`FrameData.output`."""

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

    @classmethod
    def combine(cls, summaries: list[dict[str, Any]]) -> dict[str, Any]:
        """This stage's own combination of the trials' summaries (one merged dict per trial, all
        stages' keys), for keys the generic rule gets wrong (e.g. an ATE that is the median of the
        non-failed trials only). Default: ``{}``, nothing of its own; the runner combines every key
        no stage returned with :func:`combine_trials`. Where two stages return a key, the later
        stage in the pipeline wins."""
        return {}

    @classmethod
    def representative_trial(cls, summaries: list[dict[str, Any]]) -> int | None:
        """The trial whose files (trajectory, per-frame series) stand for the variant, given the
        trials' merged summaries. Default: ``None``, no preference; the first stage in pipeline
        order that names a trial decides, trial 0 when none does."""
        return None
