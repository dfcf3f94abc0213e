"""Column and row offsets a few lines wide, estimated robustly from one image and removed.

A microbolometer's readout gives each column (and row) an offset; neighbouring columns often share
an amplifier, so the pattern also has clusters a few columns wide. TIDY-lite removes single-column
stripes but passes clusters a few to a few tens of columns wide almost whole when the image is
otherwise clean (``bench/tracking_error.py --transfer`` shows them): to one image they look like
scene shading. They stay on the
sensor while the scene moves, and in a flat region a feature tracker's window locks onto them, so the
tracks lag behind the scene; along a forward motion the lag lies on the epipolar line, RANSAC keeps
such tracks, and the odometry reads a shorter step than the IMU's.

The estimate is the classic one with the robust statistic: the offset step between neighbouring
columns is the **median over the column** of the difference between them (a scene edge changes it
only where it crosses more than half the column; a mean, as in moment-matching destripers, takes in
every vertical edge), summed across the image into a profile; only its part narrower than ``scale``
lines is taken out (a Gaussian high-pass), so the scene's shading and the slow vignetting stay. Rows
the same, after the columns.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tidy.errors import TidyError


@dataclass(frozen=True)
class LineOffsetConfig:
    """Parameters of :func:`remove_line_offsets`."""

    scale: float = 8.0
    """Gaussian sigma (lines) of the high-pass: offsets varying faster across the lines than this go."""
    rows: bool = True
    """Rows too (after the columns)."""
    before: bool = False
    """In :class:`tidy.Denoiser`: on the network's input (True) or on its output (False)."""

    def __post_init__(self) -> None:
        if not self.scale > 0:
            raise TidyError(f"LineOffsetConfig: scale must be > 0, got {self.scale}")


def line_profile(image: np.ndarray, scale: float) -> np.ndarray:
    """The column offsets ``[W]`` of ``image [H, W]`` narrower than ``scale`` columns."""
    from scipy.ndimage import gaussian_filter1d

    steps = np.median(np.diff(image, axis=1), axis=0)
    p = np.concatenate([[0.0], np.cumsum(steps, dtype=np.float64)])
    # extended by point reflection about its ends, so that a ramp (shading) passes the high-pass exactly
    n = min(len(p) - 1, int(4 * scale) + 1)
    ext = np.concatenate([2 * p[0] - p[n:0:-1], p, 2 * p[-1] - p[-2:-n - 2:-1]])
    smooth = gaussian_filter1d(ext, scale, mode="nearest")[n:n + len(p)]
    return (p - smooth).astype(np.float32)


def remove_line_offsets(image: np.ndarray, config: LineOffsetConfig | None = None) -> np.ndarray:
    """``image [H, W]`` (float, any scale) without its narrow column (and row) offsets, float32."""
    c = config or LineOffsetConfig()
    y = np.array(image, dtype=np.float32)
    if y.ndim != 2 or min(y.shape) < 2:
        raise TidyError(f"remove_line_offsets: expected an [H, W] image, got shape {y.shape}")
    y -= line_profile(y, c.scale)[None, :]
    if c.rows:
        y -= line_profile(y.T, c.scale)[:, None]
    return y
