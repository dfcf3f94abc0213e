"""Small isolated blobs (dead and hot pixels, their clusters) found and filled after the network.

A microbolometer's defective pixels sit still on the sensor. In one image they look like fine scene
detail, so a single-frame denoiser keeps them, and on its smooth output they are among the strongest
corners: a feature tracker picks them and they never move. Under a forward motion (the camera
translating along its axis) such static points satisfy every epipolar constraint of a pure
translation, so RANSAC keeps them and the odometry reads them as points at infinity that forbid
rotation (``bench/tracking_error.py`` measures the share of such tracks).

A *blob* is what an opening by a short line removes in both directions: a structure narrower than
``size`` pixels both across and along (a point, a pair of pixels), which no straight edge or thin
line of the scene is (a line survives the opening along it). Where the bright blob (``y -
max(open_h, open_v)``) or the dark one (``min(close_h, close_v) - y``) stands out by more than ``k``
times the image's own fine-scale noise (a robust deviation of ``y - box3(y)``), and by at least
``floor`` grey levels, the pixel takes the opened (closed) value. A scene's own
spots that small go too (a far lamp); ``size`` 3 keeps every spot of 3 pixels and more (wider
settings cost real images' PSNR: ``bench/tracking_error.py`` prints both sides).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tidy.errors import TidyError


@dataclass(frozen=True)
class BlobFilterConfig:
    """Parameters of :func:`fill_blobs` (grey levels on the 0..255 scale)."""

    size: int = 3
    """Length of the line openings: blobs narrower than this both ways are filled (px)."""
    k: float = 9.0
    """Contrast a blob needs, in robust deviations of the image's fine-scale residual."""
    floor: float = 4.0
    """... and at least this many grey levels (a smooth image's deviation is near zero) ..."""
    local_k: float = 8.0
    """... and this many times the mean fine-scale deviation around it (``ring`` x ``ring``)."""
    ring: int = 7
    """Side of the neighbourhood whose texture a blob must stand out of (px)."""

    def __post_init__(self) -> None:
        if self.size < 2 or self.k <= 0 or self.floor < 0:
            raise TidyError(f"BlobFilterConfig: size >= 2, k > 0 and floor >= 0 needed, got {self}")


def fill_blobs(image: np.ndarray, config: BlobFilterConfig | None = None, scale: float = 255.0) -> tuple[np.ndarray, np.ndarray]:
    """``(filled, mask)`` for one ``[H, W]`` float image whose grey range is ``scale`` (255 for 8-bit
    values, 1 for [0, 1]); ``mask`` marks the pixels that changed."""
    import cv2

    c = config or BlobFilterConfig()
    y = np.ascontiguousarray(image, dtype=np.float32)
    if y.ndim != 2:
        raise TidyError(f"fill_blobs: expected an [H, W] image, got shape {y.shape}")
    h_se = cv2.getStructuringElement(cv2.MORPH_RECT, (c.size, 1))
    v_se = cv2.getStructuringElement(cv2.MORPH_RECT, (1, c.size))
    opened = np.maximum(cv2.morphologyEx(y, cv2.MORPH_OPEN, h_se), cv2.morphologyEx(y, cv2.MORPH_OPEN, v_se))
    closed = np.minimum(cv2.morphologyEx(y, cv2.MORPH_CLOSE, h_se), cv2.morphologyEx(y, cv2.MORPH_CLOSE, v_se))
    fine = y - cv2.blur(y, (3, 3), borderType=cv2.BORDER_REFLECT)
    sigma = 1.4826 * float(np.median(np.abs(fine[::2, ::2])))
    # and against its surroundings: a textured neighbourhood has peaks of its own (scene detail)
    local = cv2.blur(np.abs(fine), (c.ring, c.ring), borderType=cv2.BORDER_REFLECT)
    th = np.maximum(max(c.k * sigma, c.floor * scale / 255.0), c.local_k * local)
    bright = y - opened > th
    dark = closed - y > th
    out = y.copy()
    out[bright] = opened[bright]
    out[dark] = closed[dark]
    return out, bright | dark
