"""What the runner hands each stage and sink: one frame as one variant sees it, and the run.

Stages (:mod:`harness.stages`) fill :class:`FrameData`; sinks (:mod:`harness.sinks`) read it with
the :class:`RunContext` of the run, so both types sit below either layer.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harness.core.sequence import Frame, Sequence, Trajectory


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
