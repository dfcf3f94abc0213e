"""``stereo-sgbm``: OpenCV semi-global matching on a rectified thermal stereo pair (MS2, synthetic stereo).

The disparity search range comes from the rig, not a fixed 64: a point at the nearest expected depth
``z_min`` has disparity ``f * B / z_min`` pixels (``f`` the focal length in pixels, ``B`` the baseline
in metres), so

    num_disparities = 16 * ceil(ceil(f * B / z_min) / 16)          (:func:`num_disparities_for`)

(OpenCV wants a positive multiple of 16). Too small a range silently mismatches everything nearer
than ``z_min``; too large costs time and invites far-off false matches in low texture.

Matching costs are tuned for low-texture thermal images: a 7x7 block by default, the usual
smoothness penalties ``P1 = 8 * ch * bs^2`` and ``P2 = 32 * ch * bs^2`` (``ch = 1``: single-channel
thermal), a uniqueness margin, speckle filtering, and a left-right consistency check
(``disp12MaxDiff``). Depth is ``z = f * B / d`` where ``d > 0``; everything else is ``0`` (invalid),
including the left border strip of ``num_disparities`` columns that SGBM cannot match.

The images must be rectified (rows are epipolar lines) with the right camera along ``+x`` of the left
one: ``X_right = R X_left + t`` with ``t ~ (-B, 0, 0)``. The reader promises rectification; this
module checks the translation's direction and refuses anything else with a one-line error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harness.core.sequence import CameraModel, StereoExtrinsics
from harness.depth.base import DepthEstimator, check_image
from harness.errors import HarnessError

MODES = ("sgbm", "hh", "sgbm_3way", "hh4")


@dataclass
class StereoSGBMConfig:
    """Semi-global matching parameters (OpenCV ``StereoSGBM``)."""

    min_depth: float = 1.0
    """Nearest depth expected in the scene (m); sets the disparity range (see the module docstring)."""
    num_disparities: int | None = None
    """Override the derived disparity range (a positive multiple of 16)."""
    block_size: int = 7
    """Matching block size (odd, pixels); larger is steadier on low-texture thermal, blurrier at edges."""
    p1_factor: int = 8
    """P1 = p1_factor * channels * block_size^2 (penalty for a disparity change of 1 between neighbours)."""
    p2_factor: int = 32
    """P2 = p2_factor * channels * block_size^2 (penalty for larger changes; must exceed P1)."""
    uniqueness_ratio: int = 10
    """Margin (%) by which the best cost must beat the second best, else the pixel is invalid."""
    speckle_window_size: int = 100
    """Largest connected blob (pixels) treated as speckle noise and invalidated; 0 disables."""
    speckle_range: int = 2
    """Largest disparity variation (pixels) inside one connected component for speckle filtering."""
    disp12_max_diff: int = 1
    """Left-right consistency: largest difference (pixels) between left and right disparity maps; < 0 disables."""
    pre_filter_cap: int = 31
    """Clip of the x-derivative prefilter (OpenCV default 31 in its samples)."""
    mode: str = "sgbm"
    """sgbm (5 directions), hh (full 8-direction two-pass), sgbm_3way (fast) or hh4."""

    def __post_init__(self) -> None:
        if not self.min_depth > 0:
            raise ValueError(f"min_depth must be > 0 m, got {self.min_depth}")
        if self.num_disparities is not None and (self.num_disparities < 16 or self.num_disparities % 16):
            raise ValueError(f"num_disparities must be a positive multiple of 16, got {self.num_disparities}")
        if self.block_size < 1 or self.block_size % 2 == 0:
            raise ValueError(f"block_size must be odd and >= 1, got {self.block_size}")
        if self.p2_factor <= self.p1_factor:
            raise ValueError(f"p2_factor ({self.p2_factor}) must exceed p1_factor ({self.p1_factor})")
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, got {self.mode!r}")


def num_disparities_for(focal_px: float, baseline_m: float, min_depth_m: float) -> int:
    """Disparity range for the nearest depth ``min_depth_m``: ``ceil(f B / z_min)`` rounded up to a multiple of 16."""
    if not (focal_px > 0 and baseline_m > 0 and min_depth_m > 0):
        raise HarnessError(
            f"stereo-sgbm: focal length, baseline and min_depth must be positive, got {focal_px}, {baseline_m}, {min_depth_m}"
        )
    d_max = math.ceil(focal_px * baseline_m / min_depth_m - 1e-9)
    return max(16, 16 * math.ceil(d_max / 16))


def disparity_to_depth(disp: np.ndarray, focal_px: float, baseline_m: float) -> np.ndarray:
    """Disparity (pixels) [H, W] -> depth ``f B / d`` (metres) float32 [H, W]; ``0`` where ``d <= 0`` or not finite."""
    d = np.asarray(disp, dtype=np.float32)
    ok = np.isfinite(d) & (d > 0)
    out = np.zeros(d.shape, np.float32)
    out[ok] = np.float32(focal_px * baseline_m) / d[ok]
    return out


def check_rectified(stereo: StereoExtrinsics | None, where: str = "stereo-sgbm") -> float:
    """The baseline (m) of a rectified, horizontal pair with the right camera on +x; HarnessError otherwise."""
    if stereo is None:
        raise HarnessError(f"{where}: the sequence has no stereo calibration (needs a rectified right camera)")
    t = np.asarray(stereo.t, dtype=np.float64).reshape(3)
    b = float(np.linalg.norm(t))
    if not b > 0:
        raise HarnessError(f"{where}: the stereo baseline is zero (t = {t.tolist()})")
    if t[0] >= 0 or abs(t[0]) < 0.95 * b:
        raise HarnessError(
            f"{where}: needs a horizontal pair with the right camera on +x (t = X_right - R X_left ~ (-B, 0, 0)); "
            f"got t = {np.round(t, 4).tolist()} m"
        )
    return b


class StereoSGBM(DepthEstimator):
    """Metric depth from a rectified stereo pair by semi-global matching (see the module docstring)."""

    name = "stereo-sgbm"
    Config = StereoSGBMConfig
    needs_stereo = True

    def __init__(self, config: StereoSGBMConfig) -> None:
        super().__init__(config)
        self._matchers: dict[int, object] = {}
        self.last_num_disparities: int | None = None

    @property
    def is_metric(self) -> bool:
        return True

    def num_disparities(self, camera: CameraModel, baseline_m: float) -> int:
        c = self.config
        return c.num_disparities or num_disparities_for(camera.fx, baseline_m, c.min_depth)

    def _matcher(self, nd: int):
        if nd not in self._matchers:
            import cv2

            c = self.config
            bs = c.block_size
            mode = {"sgbm": cv2.STEREO_SGBM_MODE_SGBM, "hh": cv2.STEREO_SGBM_MODE_HH,
                    "sgbm_3way": cv2.STEREO_SGBM_MODE_SGBM_3WAY, "hh4": cv2.STEREO_SGBM_MODE_HH4}[c.mode]
            self._matchers[nd] = cv2.StereoSGBM_create(
                minDisparity=0, numDisparities=nd, blockSize=bs,
                P1=c.p1_factor * 1 * bs * bs, P2=c.p2_factor * 1 * bs * bs,
                disp12MaxDiff=c.disp12_max_diff, preFilterCap=c.pre_filter_cap,
                uniquenessRatio=c.uniqueness_ratio, speckleWindowSize=c.speckle_window_size,
                speckleRange=c.speckle_range, mode=mode,
            )  # fmt: skip
        return self._matchers[nd]

    def disparity(self, left: np.ndarray, right: np.ndarray, num_disparities: int) -> np.ndarray:
        """Left-image disparity (pixels, 1/16 sub-pixel) float32 [H, W]; ``<= 0`` where invalid."""
        raw = self._matcher(num_disparities).compute(left, right)  # int16, disparity * 16
        return raw.astype(np.float32) / 16.0

    def estimate(self, left, right, camera, stereo):
        left = check_image(left, "stereo-sgbm left image")
        if right is None:
            raise HarnessError("stereo-sgbm: no right image (the sequence or the stage gave none)")
        right = check_image(right, "stereo-sgbm right image")
        if right.shape != left.shape:
            raise HarnessError(f"stereo-sgbm: left is {left.shape[1]}x{left.shape[0]}, right {right.shape[1]}x{right.shape[0]}")
        baseline = check_rectified(stereo)
        nd = self.num_disparities(camera, baseline)
        if nd >= left.shape[1]:
            raise HarnessError(
                f"stereo-sgbm: {nd} disparities (min_depth {self.config.min_depth} m, f {camera.fx:.1f} px, "
                f"B {baseline:.3f} m) do not fit a {left.shape[1]} px wide image; raise min_depth"
            )
        self.last_num_disparities = nd
        return disparity_to_depth(self.disparity(left, right, nd), camera.fx, baseline)
