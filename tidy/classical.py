"""Classical denoisers a user would otherwise pick, on 8-bit thermal frames.

Every function takes a ``uint8 [H, W]`` image and returns ``uint8 [H, W]``; they are the
baselines of ``bench/denoise_quality.py`` and the non-learned variants of the harness.

* :func:`median` - OpenCV median filter (5x5 by default).
* :func:`bilateral` - OpenCV bilateral filter.
* :func:`nlm` - OpenCV fast non-local means.
* :func:`wavelet_bayes` - wavelet BayesShrink soft thresholding (scikit-image).
* :func:`bm3d` - BM3D (the ``bm3d`` package; slow: seconds per 640x512 frame).
* :func:`destripe` - moment-matching destriper (Gadallah et al. 2000 with a local reference):
  each column's mean and standard deviation are matched to a smoothed version across columns,
  which removes column offset and gain non-uniformity while keeping scene structure; rows too.
* :func:`destripe_bm3d` - :func:`destripe` followed by :func:`bm3d`.

``CLASSICAL`` maps names to functions; ``get(name, **params)`` returns a one-argument callable.
"""

from __future__ import annotations

import functools
from typing import Callable

import numpy as np

from tidy.errors import TidyError


def _check(img: np.ndarray) -> np.ndarray:
    if not isinstance(img, np.ndarray) or img.ndim != 2 or img.dtype != np.uint8:
        shape = getattr(img, "shape", None)
        dtype = getattr(img, "dtype", type(img).__name__)
        raise TidyError(f"classical denoisers take a uint8 [H, W] image, got {dtype} with shape {shape}")
    if img.size == 0:
        raise TidyError("classical denoisers got an empty image")
    return img


def _to_u8(x: np.ndarray) -> np.ndarray:
    return np.clip(np.rint(x), 0, 255).astype(np.uint8)


def none(img: np.ndarray) -> np.ndarray:
    """Identity (the ``none`` variant)."""
    return _check(img).copy()


def median(img: np.ndarray, ksize: int = 5) -> np.ndarray:
    import cv2

    return cv2.medianBlur(_check(img), int(ksize))


def gaussian(img: np.ndarray, sigma: float = 1.0) -> np.ndarray:
    import cv2

    return cv2.GaussianBlur(_check(img), (0, 0), float(sigma))


def bilateral(img: np.ndarray, d: int = 9, sigma_color: float = 30.0, sigma_space: float = 5.0) -> np.ndarray:
    import cv2

    return cv2.bilateralFilter(_check(img), int(d), float(sigma_color), float(sigma_space))


def nlm(img: np.ndarray, h: float = 10.0, template: int = 7, search: int = 21) -> np.ndarray:
    import cv2

    return cv2.fastNlMeansDenoising(_check(img), None, float(h), int(template), int(search))


def _sigma_mad(img01: np.ndarray) -> float:
    """Robust noise sigma from the finest diagonal Haar band (Donoho's MAD estimator)."""
    x = img01[: img01.shape[0] // 2 * 2, : img01.shape[1] // 2 * 2]
    cD = (x[0::2, 0::2] - x[0::2, 1::2] - x[1::2, 0::2] + x[1::2, 1::2]) / 2.0
    return float(np.median(np.abs(cD)) / 0.6745)


def wavelet_bayes(img: np.ndarray, wavelet: str = "db2", levels: int | None = None) -> np.ndarray:
    from skimage.restoration import denoise_wavelet

    x = _check(img).astype(np.float64) / 255.0
    y = denoise_wavelet(x, wavelet=wavelet, mode="soft", method="BayesShrink", wavelet_levels=levels,
                        rescale_sigma=True)
    return _to_u8(y * 255.0)


def bm3d(img: np.ndarray, sigma: float | None = None) -> np.ndarray:
    """BM3D with the noise sigma estimated by MAD when not given (sigma on the 0..255 scale)."""
    import bm3d as _bm3d

    x = _check(img).astype(np.float64) / 255.0
    s = _sigma_mad(x) if sigma is None else float(sigma) / 255.0
    s = max(s, 1e-3)
    return _to_u8(_bm3d.bm3d(x, sigma_psd=s) * 255.0)


def _smooth1d(v: np.ndarray, sigma: float) -> np.ndarray:
    from scipy.ndimage import gaussian_filter1d

    return gaussian_filter1d(v, sigma, mode="reflect")


def destripe(img: np.ndarray, sigma: float = 6.0, rows: bool = True, gain: bool = True) -> np.ndarray:
    """Moment-matching destriper: match each column's (and row's) mean and std to a smoothed
    reference across neighbouring columns (Gaussian of ``sigma`` columns)."""
    x = _check(img).astype(np.float64)

    def _cols(a: np.ndarray) -> np.ndarray:
        m = a.mean(axis=0)
        m_ref = _smooth1d(m, sigma)
        if gain:
            s = a.std(axis=0)
            s_ref = _smooth1d(s, sigma)
            s = np.where(s > 1e-6, s, 1.0)
            return (a - m) * (s_ref / s) + m_ref
        return a - m + m_ref

    y = _cols(x)
    if rows:
        y = _cols(y.T).T
    return _to_u8(y)


def destripe_bm3d(img: np.ndarray, sigma: float | None = None) -> np.ndarray:
    return bm3d(destripe(img), sigma=sigma)


CLASSICAL: dict[str, Callable[..., np.ndarray]] = {
    "none": none,
    "median": median,
    "gaussian": gaussian,
    "bilateral": bilateral,
    "nlm": nlm,
    "wavelet": wavelet_bayes,
    "bm3d": bm3d,
    "destripe": destripe,
    "destripe_bm3d": destripe_bm3d,
}


def get(name: str, **params) -> Callable[[np.ndarray], np.ndarray]:
    """The classical denoiser ``name`` with ``params`` bound; unknown names list the valid ones."""
    if name not in CLASSICAL:
        raise TidyError(f"unknown classical denoiser {name!r}; valid: {', '.join(sorted(CLASSICAL))}")
    fn = CLASSICAL[name]
    return functools.partial(fn, **params) if params else fn
