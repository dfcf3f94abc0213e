"""Temporal stability of a variant's output: the flicker metric.

Definition. For a sequence with noise-free frames (synthetic: ``Frame.clean``) let ``d_t`` be the
variant's 8-bit output (``FrameData.image8``) and ``c_t`` the clean frame tone-mapped to 8 bits the
way the runner maps the oracle's clean frames (``FrameData.clean8``: its own stream and range). The
variant's error is ``e_t = d_t - c_t`` (in grey levels, signed) and

    flicker_t = mean over pixels of |e_t - e_{t-1}|        (grey levels, t >= 1)

how much the variant's error changes from one frame to the next: temporal instability that is not
scene motion (the scene's motion is in both ``d_t`` and ``c_t`` and cancels). A run's ``flicker``
is the mean of ``flicker_t`` over the frames ``t >= 1`` that have a predecessor with a clean frame.

What it does and does not see:

* independent noise of standard deviation ``sigma`` in every frame gives
  ``E|N(0, 2 sigma^2)| = 2 sigma / sqrt(pi)`` (about 1.13 sigma; plus a hair from 8-bit rounding);
* a static residual pattern (fixed-pattern stripes left in, a constant offset) gives 0: that
  failure is what the static-feature ratio of the ``klt`` stage measures;
* the oracle (``d_t = c_t``) gives exactly 0;
* without clean frames there is no reference: ``flicker_t`` and ``flicker`` are NaN (``-`` in the
  tables, ``null`` in ``metrics.json``). A frame without a clean image also breaks the chain: the
  next frame has no predecessor to compare with.

Note that the variant's output and the clean frame are tone-mapped by separate mappers: with the
``fixed_sequence`` method both ranges are fixed after ``calib_frames`` frames, so their offset is a
static error and cancels; a tone mapper that adapts over time adds its own changes to the flicker.

:class:`FlickerAccumulator` is plain numpy with constant memory (the previous frame's error only).
"""

from __future__ import annotations

import math

import numpy as np


def frame_error(image8: np.ndarray, clean8: np.ndarray) -> np.ndarray:
    """``image8 - clean8`` as signed integers (``int16``; exact for 8-bit images)."""
    d, c = np.asarray(image8), np.asarray(clean8)
    if d.shape != c.shape:
        raise ValueError(f"flicker: the variant's image is {d.shape}, its clean frame {c.shape}")
    return d.astype(np.int16) - c.astype(np.int16)


class FlickerAccumulator:
    """Per-frame and run-level flicker (see the module docstring), fed one frame at a time.

    ``update(image8, clean8)`` returns this frame's ``flicker_t`` (NaN on the first frame, when
    ``clean8`` is None, or after a frame without one); ``result()`` the mean over the frames that
    had a value (NaN when none did). ``last`` is the latest per-frame value, ``n`` how many frames
    contributed.
    """

    def __init__(self) -> None:
        self._prev: np.ndarray | None = None
        self._sum = 0.0
        self.n = 0
        self.last = math.nan

    def update(self, image8: np.ndarray, clean8: np.ndarray | None) -> float:
        if clean8 is None:
            self._prev = None
            self.last = math.nan
            return self.last
        err = frame_error(image8, clean8)
        prev, self._prev = self._prev, err
        if prev is None or prev.shape != err.shape:
            self.last = math.nan
            return self.last
        # |e_t - e_{t-1}| fits int16 (at most 510); the mean accumulates in float64.
        self.last = float(np.abs(err - prev).mean(dtype=np.float64))
        self._sum += self.last
        self.n += 1
        return self.last

    def result(self) -> float:
        return self._sum / self.n if self.n else math.nan
