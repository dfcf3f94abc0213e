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
times the image's own fine-scale noise (a robust deviation of ``y - box3(y)``), by at least
``floor`` grey levels, and by ``local_k`` times the mean fine-scale deviation around it (a textured
neighbourhood has peaks of its own), the pixel takes the opened (closed) value. A scene's own spots
that small on a smooth background go too (a far lamp); ``size`` 3 keeps every spot of 3 pixels and
more (a wider or looser setting also takes real scene detail, and with it image quality).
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
        if self.size < 2 or self.k <= 0 or self.floor < 0 or self.local_k < 0 or self.ring < 1:
            raise TidyError(f"BlobFilterConfig: size >= 2, k > 0, floor >= 0, local_k >= 0 and ring >= 1 needed, got {self}")


def fill_blobs(image: np.ndarray, config: BlobFilterConfig | None = None, scale: float = 255.0) -> tuple[np.ndarray, np.ndarray]:
    """``(filled, mask)`` for one ``[H, W]`` float image whose grey range is ``scale`` (255 for 8-bit
    values, 1 for [0, 1]); ``mask`` marks the pixels that changed.

    The detection runs on the image rounded to 8 bits (so that OpenCV's morphology takes its fast
    integer paths); only the pixels found are written, with the opened (closed) 8-bit value."""
    import cv2

    c = config or BlobFilterConfig()
    y = np.asarray(image)
    if y.ndim != 2:
        raise TidyError(f"fill_blobs: expected an [H, W] image, got shape {y.shape}")
    y = np.array(y, dtype=np.float32)
    u8 = cv2.convertScaleAbs(y, alpha=255.0 / scale)  # rounded and saturated to 0..255
    h_se = cv2.getStructuringElement(cv2.MORPH_RECT, (c.size, 1))
    v_se = cv2.getStructuringElement(cv2.MORPH_RECT, (1, c.size))
    opened = cv2.max(cv2.morphologyEx(u8, cv2.MORPH_OPEN, h_se), cv2.morphologyEx(u8, cv2.MORPH_OPEN, v_se))
    closed = cv2.min(cv2.morphologyEx(u8, cv2.MORPH_CLOSE, h_se), cv2.morphologyEx(u8, cv2.MORPH_CLOSE, v_se))
    fine = cv2.absdiff(u8, cv2.blur(u8, (3, 3), borderType=cv2.BORDER_REFLECT))
    counts = np.cumsum(np.bincount(fine[::2, ::2].ravel(), minlength=256))
    sigma = 1.4826 * float(np.searchsorted(counts, counts[-1] / 2.0))  # the median absolute residual
    # and against its surroundings: a textured neighbourhood has peaks of its own (scene detail)
    local = cv2.blur(fine, (c.ring, c.ring), borderType=cv2.BORDER_REFLECT)
    base = int(min(255.0, max(c.k * sigma, c.floor)))
    th = cv2.max(cv2.convertScaleAbs(local, alpha=c.local_k), np.full_like(local, base))
    bright = cv2.compare(cv2.subtract(u8, opened), th, cv2.CMP_GT)  # saturating: 0 where nothing stands out
    dark = cv2.compare(cv2.subtract(closed, u8), th, cv2.CMP_GT)
    mask = cv2.bitwise_or(bright, dark) > 0
    idx = np.flatnonzero(mask)
    if len(idx):
        value = np.where(bright.reshape(-1)[idx] > 0, opened.reshape(-1)[idx], closed.reshape(-1)[idx])
        y.reshape(-1)[idx] = value.astype(np.float32) * np.float32(scale / 255.0)
    return y, mask
