"""What the runner hands each stage and sink: one frame as one variant sees it, and the run.

Stages (:mod:`harness.stages`) fill :class:`FrameData`; sinks (:mod:`harness.sinks`) read it with
the :class:`RunContext` of the run, so both types sit below either layer. Each stage leaves its
per-frame output in ``FrameData.outputs`` under its output name; a reader asks for it with the type
it expects (:meth:`FrameData.output`). The built-in stages' outputs:

* ``klt``: :class:`~harness.core.tracks.TrackFrame`, from the ``klt`` stage;
* ``odometry``: :class:`~harness.stages.odometry_stage.PoseFrame`, from the ``odometry`` or ``vio`` stage;
* ``depth``: :class:`~harness.stages.depth_stage.DepthFrame`, from the ``depth`` stage on the frames it
  estimates.

A plug-in stage puts whatever it likes under its own name.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from harness.core.sequence import Frame, Sequence, Trajectory
from harness.errors import HarnessError

OutputT = TypeVar("OutputT")


@dataclass
class FrameData:
    """One frame as seen by one variant's branch."""

    frame: Frame
    input8: np.ndarray  # tone-mapped 8-bit input (noisy), [H, W] uint8
    image8: np.ndarray  # this variant's denoised 8-bit image, [H, W] uint8
    denoise_ms: float = 0.0  # time to denoise the left image (image8) only
    right8: np.ndarray | None = None  # right stereo image, tone-mapped and denoised like image8; set only
    # when a stage of the pipeline declares ``needs_right`` (else None), [H, W] uint8
    clean8: np.ndarray | None = None  # the noise-free frame of the same instant (``Frame.clean``), tone-mapped to
    # 8 bits as the runner maps the oracle's clean frames (their own stream and range); None when the
    # sequence has no clean frames. The reference of the flicker metric (harness.eval.temporal), [H, W] uint8
    outputs: dict[str, Any] = field(default_factory=dict)  # output name -> a stage's per-frame output

    def output(self, name: str, kind: type[OutputT]) -> OutputT | None:
        """The output stored under ``name`` for this frame, checked to be a ``kind``; None when there
        is none (no such stage in the pipeline, or it skipped this frame).

        A value of another type is a :class:`HarnessError` naming the output and both types: a plug-in
        stage that took a built-in's output name, or a reader that expects another stage's output.
        """
        value = self.outputs.get(name)
        if value is None or isinstance(value, kind):
            return value
        raise HarnessError(f"stage output {name!r} is a {type(value).__module__}.{type(value).__qualname__}, "
                           f"expected a {kind.__module__}.{kind.__qualname__}")


@dataclass
class RunContext:
    """What a sink knows: the sequence, the variants, where the run writes."""

    sequence: Sequence
    pipeline: str
    variants: list[str]
    out_dir: Path
    ground_truth: Trajectory | None
    options: dict[str, Any] = field(default_factory=dict)
