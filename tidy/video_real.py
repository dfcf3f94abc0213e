"""Real thermal footage as test streams for the temporal denoiser, and their PSNR against the clean frames.

Two kinds of stream: a window panning over one real frame (:func:`pan_frames`: real content with
a known motion) and a real still-camera sequence read from a folder (:func:`still_frames`: things
move in front of a camera that stands still). Their noise comes from
:mod:`tidy.noise.video_pattern`; :func:`psnr` scores an 8-bit output against the float frames as
they were before that noise.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np


def pan_frames(image: np.ndarray, n: int = 40, size: tuple[int, int] = (360, 270), speed: float = 3.0,
               contrast: float = 1.0) -> list[np.ndarray]:
    """``n`` float32 windows of ``size`` (w, h) sliding over ``image`` (its contrast scaled about its mean)."""
    import cv2

    img = image.astype(np.float32)
    m = float(img.mean())
    img = m + contrast * (img - m)
    w, h = size
    out = []
    for k in range(n):
        x = 20.0 + speed * k * math.cos(0.3)
        y = 20.0 + 0.9 * speed * k * math.sin(k / 15.0)
        M = np.float32([[1, 0, -x], [0, 1, -y]])
        out.append(cv2.warpAffine(img, M, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT))
    return out


def still_frames(data: Path, name: str) -> list[np.ndarray]:
    """The frames of ``data/seq/<name>/*.png`` in name order, as float32 grey images."""
    import cv2

    files = sorted((data / "seq" / name).glob("*.png"))
    return [cv2.imread(str(f), cv2.IMREAD_GRAYSCALE).astype(np.float32) for f in files]


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    """PSNR in dB of the output ``b`` (clipped to [0, 255]) against the clean frame ``a`` (float or uint8)."""
    mse = float(np.mean((np.asarray(a, np.float64) - np.clip(b, 0, 255)) ** 2))
    return 10.0 * math.log10(255.0 ** 2 / max(mse, 1e-10))
