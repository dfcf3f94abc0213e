"""A benchmark noise family made of *real* stripe patterns: ``realpattern`` (benchmark only).

The real stripe-noisy images of ``real_noisy/dls_nuc`` have no clean reference, so they can only
be scored with no-reference measures (WE, WDSI). This family borrows their column pattern and puts
it on clean held-out images, where PSNR can be measured:

* the pattern of a real image is its column-mean profile minus that profile smoothed by a Gaussian
  of ``SMOOTH_SIGMA`` columns (what stays constant down whole columns and varies across them, in
  the real image's own 8-bit units, amplitude untouched);
* a clean image gets the pattern of one real image, chosen by the SHA-256 of its file name; a
  pattern narrower than the image is extended by mirroring, a wider one is cut at an offset from
  the same digest; the sum is rounded and clipped to 8 bits; the target is the clean image.

Written from the real images alone: no code, statistics or ranges of the training generators
(:mod:`tidy.noise.camera`, :mod:`tidy.noise.stripes`, :mod:`tidy.noise.wide`) went into it, and it
must never make training data (an import-linter contract in ``pyproject.toml`` keeps it apart from
the training side).

Limits: the column mean of a real image also holds some of its scene (a tall warm object adds to
its columns), and the smoothing keeps only periods below about 60 columns; rows, gain stripes and
random noise are left out, so this family tests column offsets of real spectra and amplitudes
only.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

SMOOTH_SIGMA = 20.0
"""Gaussian (columns) that separates the pattern from the slow scene trend of the column means."""


def _digest(name: str) -> int:
    return int.from_bytes(hashlib.sha256(name.encode()).digest()[:8], "little")


def column_pattern(img: np.ndarray, sigma: float = SMOOTH_SIGMA) -> np.ndarray:
    """The high-passed column-mean profile of ``img`` (float64, length = its width, DN)."""
    from scipy.ndimage import gaussian_filter1d

    m = np.asarray(img, dtype=np.float64).mean(axis=0)
    return m - gaussian_filter1d(m, sigma, mode="reflect")


def load_patterns(folder: str | Path) -> list[tuple[str, np.ndarray]]:
    """``(file name, pattern)`` of every PNG in ``folder`` (sorted by name)."""
    import cv2

    out = []
    for f in sorted(Path(folder).glob("*.png")):
        img = cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise ValueError(f"{f}: not a readable image")
        out.append((f.name, column_pattern(img)))
    if not out:
        raise ValueError(f"{folder}: no .png images to take real stripe patterns from")
    return out


def _fit(pattern: np.ndarray, width: int, key: int) -> np.ndarray:
    p = pattern
    while p.size < width:  # mirror-extend: no jump at the seam
        p = np.concatenate([p, p[::-1]])
    start = key % (p.size - width + 1)
    return p[start : start + width]


def realpattern_pair(clean_u8: np.ndarray, patterns: list[tuple[str, np.ndarray]],
                     name: str) -> tuple[np.ndarray, np.ndarray, str]:
    """``(target_u8, noisy_u8, pattern source)`` for one clean image (see the module doc)."""
    if clean_u8.ndim != 2 or clean_u8.dtype != np.uint8:
        raise ValueError(f"{name}: expected a uint8 [H, W] image, got {clean_u8.dtype} {clean_u8.shape}")
    key = _digest(name)
    src, pat = patterns[key % len(patterns)]
    row = _fit(pat, clean_u8.shape[1], key >> 16)
    noisy = np.clip(np.rint(clean_u8.astype(np.float64) + row[None, :]), 0, 255).astype(np.uint8)
    return clean_u8.copy(), noisy, src


def realpattern_pairs(images: list[np.ndarray], names: list[str],
                      folder: str | Path) -> list[tuple[np.ndarray, np.ndarray]]:
    """``(target_u8, noisy_u8)`` for each clean image, with the patterns of the real images in ``folder``."""
    patterns = load_patterns(folder)
    return [realpattern_pair(img, patterns, name)[:2] for img, name in zip(images, names)]
