"""Temporally stable 16-bit -> 8-bit mapping for sequences.

KLT assumes brightness constancy, so a sequence must not be re-stretched frame by frame (a
per-frame stretch changes every grey level whenever the scene's range changes, and the tracker
reads that change as motion). Two stable choices (``TonemapSpec.method``):

* ``fixed_sequence`` - one range for the whole sequence, from the ``lo/hi`` percentiles of the first
  ``calib_frames`` frames, widened by ``margin`` of its span on both sides.
* ``fieldscale_video`` - :class:`tidy.tonemap.FieldscaleVideo` (fields smoothed 0.1 new + 0.9 old).

One :class:`StreamToneMapper` per image stream (noisy, clean, right): each has its own state, so
the clean stream's mapping never peeks at the noisy one and vice versa, except that the
``fixed_sequence`` range may be shared on purpose (``share_range_from``): a right stereo image takes
its left image's range, so the two land on the same 8-bit scale for matching. (The oracle's clean
frames do not share the noisy frames' range: the sensor's offset and drift shift the noisy range,
which would clip the clean frames.)
"""

from __future__ import annotations

import numpy as np

from harness.errors import HarnessError
from harness.pipeline import TonemapSpec


class StreamToneMapper:
    def __init__(self, spec: TonemapSpec, share_range_from: "StreamToneMapper | None" = None) -> None:
        self.spec = spec
        self._shared = share_range_from
        self._calib: list[np.ndarray] = []
        self.range: tuple[float, float] | None = None
        self._video = None

    def _fixed(self, raw: np.ndarray) -> np.ndarray:
        from tidy.tonemap import fixed_range

        if self._shared is not None and self._shared.range is not None:
            self.range = self._shared.range
        if self.range is None:
            self._calib.append(raw)
            if len(self._calib) < max(1, self.spec.calib_frames):
                lo, hi = self._range_of(self._calib)
                return fixed_range(raw, lo, hi)
            self.range = self._range_of(self._calib)
            self._calib = []
        return fixed_range(raw, *self.range)

    def _range_of(self, frames: list[np.ndarray]) -> tuple[float, float]:
        v = np.concatenate([f.reshape(-1)[:: max(1, f.size // 200_000)] for f in frames])
        lo, hi = np.percentile(v, [self.spec.lo_percentile, self.spec.hi_percentile])
        span = max(float(hi - lo), 1.0)
        return float(lo - self.spec.margin * span), float(hi + self.spec.margin * span)

    def __call__(self, image: np.ndarray) -> np.ndarray:
        if image.dtype == np.uint8:
            return image
        if image.dtype != np.uint16:
            raise HarnessError(f"frames must be uint8 or uint16, got {image.dtype}")
        if self.spec.method == "fixed_sequence":
            return self._fixed(image)
        if self._video is None:
            from tidy.tonemap import FieldscaleVideo

            self._video = FieldscaleVideo(**self.spec.params)
        return self._video(image)
