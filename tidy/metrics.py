"""Image-quality metrics on numpy images: PSNR, SSIM, Wavelet Entropy (WE) and WDSI.

All functions take 2-D images ``[H, W]`` of dtype uint8, uint16 (or another integer type) or float,
and return a Python ``float``. They are the reference (non-differentiable) versions of the torch
losses in :mod:`tidy.losses`; both follow the paper's Sec. III-B and agree to 1e-6 in float64.

* :func:`psnr`, :func:`ssim`: full-reference, against a clean image. ``data_range`` defaults by the
  reference's dtype: 255 for uint8, 65535 for uint16, 1.0 for float.
* :func:`wavelet_entropy` (paper Eq. WE) and :func:`wdsi` (paper Eqs. WDSI_h/WDSI_v and WDSI):
  no-reference noise indicators in ``[0, 1]``, lower is cleaner. Both are invariant to the image's
  scale (a ratio of L1 masses / of standard deviations), so 8-bit, 16-bit and [0, 1] float versions
  of one image give the same value.

The wavelet is the orthonormal Haar transform of :mod:`tidy.wavelets` in PyWavelets' convention
(``cH``: horizontal-detail band, where row stripes show; ``cV``: vertical-detail band, where column
stripes show). It is re-implemented here with numpy slicing in float64 because the 2x2 Haar steps are
plain sums and differences of neighbouring pixels, which slicing does in a pass where torch's
float64 CPU convolution is a slow general path; a test pins the two to each other and to PyWavelets.

Example:
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> round(wavelet_entropy(rng.normal(size=(256, 256))), 2)  # white noise: bands equally loaded
    1.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tidy.errors import TidyError

Bands = tuple[np.ndarray, np.ndarray, np.ndarray]

#: SSIM constants (Wang et al. 2004): Gaussian window sigma 1.5, truncated to 11x11 (radius 5).
SSIM_SIGMA = 1.5
SSIM_TRUNCATE = 3.5
SSIM_K1 = 0.01
SSIM_K2 = 0.03


# --------------------------------------------------------------------------------------- input


def default_data_range(dtype: np.dtype) -> float:
    """255 for uint8, 65535 for uint16, the type's max for other integer types, 1.0 otherwise."""
    dtype = np.dtype(dtype)
    if dtype == np.uint8:
        return 255.0
    if dtype == np.uint16:
        return 65535.0
    if np.issubdtype(dtype, np.integer):
        return float(np.iinfo(dtype).max)
    return 1.0


def as_image(img: np.ndarray, name: str = "image") -> np.ndarray:
    """Validate a 2-D image and return it as float64 (values unscaled)."""
    arr = np.asarray(img)
    if arr.ndim != 2:
        raise TidyError(f"{name}: expected a 2-D [H, W] image, got shape {arr.shape}")
    if not (np.issubdtype(arr.dtype, np.number) or arr.dtype == np.bool_):
        raise TidyError(f"{name}: expected a numeric image, got dtype {arr.dtype}")
    out = arr.astype(np.float64, copy=False)
    if np.issubdtype(arr.dtype, np.floating) and not np.isfinite(out).all():
        raise TidyError(f"{name}: image contains NaN or infinite values")
    return out


def min_size_for_levels(levels: int) -> int:
    """Smallest height/width the wavelet metrics accept: ``2 ** (levels + 1)``, so that the coarsest
    detail bands are at least 2x2 (a row/column mean needs two rows/columns to vary)."""
    return 2 ** (int(levels) + 1)


def check_levels(height: int, width: int, levels: int, name: str = "image") -> None:
    """Raise :class:`TidyError` unless ``levels >= 1`` and the image is big enough for them."""
    if int(levels) != levels or levels < 1:
        raise TidyError(f"levels must be an integer >= 1, got {levels}")
    need = min_size_for_levels(levels)
    if height < need or width < need:
        raise TidyError(
            f"{name}: {height}x{width} is too small for {levels} wavelet levels (need at least {need}x{need})"
        )


# ------------------------------------------------------------------------------------- wavelets


def haar_dwt2(x: np.ndarray) -> tuple[np.ndarray, Bands]:
    """One level of the orthonormal Haar DWT of :mod:`tidy.wavelets` (PyWavelets' ``'haar'``).

    ``x``: float ``[H, W]``; odd sizes are extended by repeating the last row/column. Returns
    ``(cA, (cH, cV, cD))``, each ``[ceil(H/2), ceil(W/2)]``.
    """
    h, w = x.shape
    if h % 2 or w % 2:
        x = np.pad(x, ((0, h % 2), (0, w % 2)), mode="edge")
    a, b = x[0::2, 0::2], x[0::2, 1::2]
    c, d = x[1::2, 0::2], x[1::2, 1::2]
    top, bot, dtop, dbot = a + b, c + d, a - b, c - d
    return 0.5 * (top + bot), (0.5 * (top - bot), 0.5 * (dtop + dbot), 0.5 * (dtop - dbot))


def haar_wavedec2(x: np.ndarray, levels: int) -> tuple[np.ndarray, list[Bands]]:
    """Multi-level Haar DWT, ``(cA_J, [(cH, cV, cD) per level, coarsest first])`` like
    :func:`tidy.wavelets.wavedec2` and ``pywt.wavedec2(x, 'haar', level=levels)``."""
    details: list[Bands] = []
    a = x
    for _ in range(levels):
        a, d = haar_dwt2(a)
        details.append(d)
    return a, details[::-1]


def _details(img: np.ndarray, levels: int, name: str) -> list[Bands]:
    x = as_image(img, name)
    check_levels(x.shape[0], x.shape[1], levels, name)
    return haar_wavedec2(x, int(levels))[1]


# ------------------------------------------------------------------------------ wavelet metrics


def band_entropy(cH: np.ndarray, cV: np.ndarray, cD: np.ndarray) -> float:
    """Entropy (nats) of the 3-bin distribution of L1 masses ``p_k = sum|c_k| / sum_k' sum|c_k'|``.

    ``0 log 0 = 0``; a level with no detail at all (all three bands zero, a flat image) has entropy
    0, the value of a perfectly clean image.
    """
    m = np.array([np.abs(cH).sum(), np.abs(cV).sum(), np.abs(cD).sum()])
    total = m.sum()
    if total <= 0.0:
        return 0.0
    p = m[m > 0] / total
    return float(-(p * np.log(p)).sum())


def wavelet_entropy(img: np.ndarray, levels: int = 3, gamma: float = 1.0) -> float:
    """Wavelet Entropy (paper Sec. III-B-1, Eq. WE), in ``[0, 1]``; higher means more noise-like.

    ``WE = ( 1 / (J log 3) * sum_j [ -sum_{k in H,V,D} p_j^k log p_j^k ] ) ** gamma`` with
    ``p_j^k = sum|c_j^k| / sum_{k'} sum|c_j^k'|`` the share of level ``j``'s L1 detail mass in band
    ``k``. White noise loads the three bands equally (``WE -> 1``); natural images put less mass in
    the diagonal band. A flat image gives 0 (see :func:`band_entropy`).

    Args:
        img: ``[H, W]`` uint8 / uint16 / float image; the value does not depend on its scale.
        levels: ``J``, the number of Haar levels (paper: 3). ``H, W >= 2 ** (J + 1)``.
        gamma: the power transform. The paper uses one but does not give its value; 1 (no
            transform) is our default.
    """
    return _we_of(_details(img, levels, "image"), gamma)


def _we_of(details: list[Bands], gamma: float) -> float:
    mean_entropy = sum(band_entropy(*d) for d in details) / (len(details) * math.log(3.0))
    return float(mean_entropy**gamma)


def stripe_ratio(band: np.ndarray, axis: int) -> float:
    """``std(mean of band along axis) / std(band)`` (population std); 0 when the band is constant.

    ``axis=1`` averages along each row (one value per row, then std across rows): the paper's
    ``sigma(mu_row(cH)) / sigma(cH)``, which a per-row offset (row stripes) drives towards 1.
    ``axis=0`` averages down each column: ``sigma(mu_col(cV)) / sigma(cV)``, for column stripes.
    By the law of total variance the ratio lies in ``[0, 1]``.
    """
    sd = band.std()
    if sd <= 0.0:
        return 0.0
    return float(band.mean(axis=axis).std() / sd)


def wdsi(img: np.ndarray, levels: int = 3) -> float:
    """Wavelet Directional Stripe Index (paper Sec. III-B-2, Eqs. WDSI_h, WDSI_v and WDSI).

    ``WDSI = 1/J sum_j 1/2 (WDSI_h(j) + WDSI_v(j))`` with ``WDSI_h(j) = sigma(mu_row(cH_j)) /
    sigma(cH_j)`` (mean along each row of the horizontal-detail band, std across rows: row stripes)
    and ``WDSI_v(j) = sigma(mu_col(cV_j)) / sigma(cV_j)`` (mean down each column of the
    vertical-detail band, std across columns: column stripes). Population standard deviations;
    a constant band contributes 0 (see :func:`stripe_ratio`). In ``[0, 1]``; white noise on an
    ``H x W`` image gives roughly ``(1/sqrt(H_j) + 1/sqrt(W_j)) / 2`` averaged over levels.

    Args:
        img: ``[H, W]`` uint8 / uint16 / float image; the value does not depend on its scale.
        levels: ``J`` (paper: 3). ``H, W >= 2 ** (J + 1)``.
    """
    return _wdsi_of(_details(img, levels, "image"))


def _wdsi_of(details: list[Bands]) -> float:
    total = 0.0
    for cH, cV, _ in details:
        total += 0.5 * (stripe_ratio(cH, axis=1) + stripe_ratio(cV, axis=0))
    return float(total / len(details))


# ------------------------------------------------------------------------- full-reference metrics


def _pair(x: np.ndarray, ref: np.ndarray, data_range: float | None) -> tuple[np.ndarray, np.ndarray, float]:
    xa, ra = np.asarray(x), np.asarray(ref)
    xf, rf = as_image(xa, "image"), as_image(ra, "reference")
    if xf.shape != rf.shape:
        raise TidyError(f"image shape {xf.shape} does not match reference shape {rf.shape}")
    rng = default_data_range(ra.dtype) if data_range is None else float(data_range)
    if not rng > 0:
        raise TidyError(f"data_range must be > 0, got {data_range}")
    return xf, rf, rng


def psnr(x: np.ndarray, ref: np.ndarray, data_range: float | None = None) -> float:
    """Peak signal-to-noise ratio in dB: ``10 log10(data_range^2 / mean((x - ref)^2))``.

    ``data_range`` defaults by the reference's dtype (255 u8, 65535 u16, 1.0 float). Identical
    images give ``inf``.
    """
    xf, rf, rng = _pair(x, ref, data_range)
    mse = float(np.mean((xf - rf) ** 2))
    if mse == 0.0:
        return math.inf
    return 10.0 * math.log10(rng * rng / mse)


def ssim(x: np.ndarray, ref: np.ndarray, data_range: float | None = None) -> float:
    """Mean structural similarity (Wang et al. 2004) with an 11x11 Gaussian window, sigma 1.5.

    Same as ``skimage.metrics.structural_similarity(x, ref, data_range=..., gaussian_weights=True,
    sigma=1.5, use_sample_covariance=False)``: local statistics by Gaussian filtering with
    reflected borders, ``C1 = (0.01 L)^2``, ``C2 = (0.03 L)^2``, and the SSIM map averaged over the
    pixels at least 5 from the border. Images must be at least 11x11.
    """
    import cv2  # separable Gaussian filtering in float64 (cv2.sepFilter2D), faster than scipy.ndimage

    xf, rf, rng = _pair(x, ref, data_range)
    radius = int(SSIM_TRUNCATE * SSIM_SIGMA + 0.5)
    if min(xf.shape) < 2 * radius + 1:
        raise TidyError(f"image {xf.shape[0]}x{xf.shape[1]} is too small for SSIM (need at least 11x11)")
    # The kernel scipy.ndimage.gaussian_filter (and so skimage) uses; BORDER_REFLECT is its 'reflect'.
    t = np.arange(-radius, radius + 1, dtype=np.float64)
    kernel = np.exp(-0.5 * (t / SSIM_SIGMA) ** 2)
    kernel /= kernel.sum()

    def blur(a: np.ndarray) -> np.ndarray:
        return cv2.sepFilter2D(a, cv2.CV_64F, kernel, kernel, borderType=cv2.BORDER_REFLECT)

    ux, uy = blur(xf), blur(rf)
    vx = blur(xf * xf) - ux * ux
    vy = blur(rf * rf) - uy * uy
    vxy = blur(xf * rf) - ux * uy
    c1, c2 = (SSIM_K1 * rng) ** 2, (SSIM_K2 * rng) ** 2
    s = ((2 * ux * uy + c1) * (2 * vxy + c2)) / ((ux * ux + uy * uy + c1) * (vx + vy + c2))
    return float(s[radius:-radius, radius:-radius].mean())


# ----------------------------------------------------------------------------- one image at once


@dataclass(frozen=True)
class ImageMetrics:
    """WE and WDSI of one image, plus PSNR (dB) and SSIM when a reference was given."""

    we: float
    wdsi: float
    psnr: float | None = None
    ssim: float | None = None


def measure(img: np.ndarray, ref: np.ndarray | None = None, levels: int = 3, gamma: float = 1.0,
            data_range: float | None = None) -> ImageMetrics:
    """All metrics of one ``[H, W]`` image (PSNR/SSIM only when ``ref`` is given)."""
    details = _details(img, levels, "image")  # one transform for both wavelet metrics
    we, wd = _we_of(details, gamma), _wdsi_of(details)
    if ref is None:
        return ImageMetrics(we=we, wdsi=wd)
    return ImageMetrics(we=we, wdsi=wd, psnr=psnr(img, ref, data_range), ssim=ssim(img, ref, data_range))
