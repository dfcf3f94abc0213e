"""A static fixed pattern plus per-frame noise for frame sequences: the real-footage streams' own noise family.

Written apart from the training generators and never trained on, so that the temporal denoiser's
gain on real footage (:mod:`tidy.video_real`) is measured on a pattern it did not learn. The
pattern (:func:`video_pattern`): smoothed column offsets, row offsets, per-pixel offsets, hot and
dead pixels, and a per-column gain; :func:`add_noise` puts one such pattern on every frame of a
sequence, with fresh Gaussian noise per frame.
"""

from __future__ import annotations

import numpy as np


def video_pattern(h: int, w: int, seed: int, column: float = 8.0, row: float = 3.0, pixel: float = 3.0,
                  gain: float = 0.03, hot: int = 30) -> tuple[np.ndarray, np.ndarray]:
    """A static fixed pattern ``(offset [h, w], gain [w])``: smoothed column offsets (std ``column``),
    row offsets, per-pixel offsets, ``hot`` hot or dead pixels (+-80) and a per-column gain."""
    import cv2

    r = np.random.default_rng(seed)
    c = cv2.GaussianBlur(r.normal(0, 1, (1, w)).astype(np.float32), (0, 0), 0.7).ravel()
    c = column * c / (c.std() + 1e-9)
    p = c[None, :] + r.normal(0, row, h)[:, None] + r.normal(0, pixel, (h, w))
    idx = r.choice(h * w, hot, replace=False)
    p.flat[idx] += r.choice([-80.0, 80.0], hot)
    return p.astype(np.float32), (1.0 + r.normal(0, gain, w)).astype(np.float32)


def add_noise(clean: list[np.ndarray], seed: int, sigma: float) -> list[np.ndarray]:
    """``clean`` frames with one static :func:`video_pattern` and per-frame Gaussian noise, as uint8."""
    h, w = clean[0].shape
    offset, gain = video_pattern(h, w, seed)
    r = np.random.default_rng(seed + 1000)
    m = float(np.mean(clean[0]))
    return [np.clip(np.rint(m + gain[None, :] * (c - m) + offset + r.normal(0, sigma, c.shape)), 0, 255).astype(np.uint8)
            for c in clean]
