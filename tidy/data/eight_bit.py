"""A pair in the network's 8-bit input space: one linear tone map for a raw pair, rounding for [0, 1] images."""

from __future__ import annotations

import numpy as np

from tidy.errors import TidyError


def tonemap_pair(
    clean_raw: np.ndarray,
    noisy_raw: np.ndarray,
    source: str = "noisy",
    lo_pct: float = 0.5,
    hi_pct: float = 99.5,
    align_dc: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Tone-map a raw pair to 8-bit with ONE linear mapping; returns ``(clean_u8, noisy_u8)``.

    The range is the ``lo_pct``/``hi_pct`` percentiles of the noisy (``source="noisy"``) or the
    clean (``source="clean"``) raw image, applied to both with :func:`tidy.tonemap.fixed_range`.
    ``align_dc``: first shift the clean raw image by ``median(noisy) - median(clean)``. A global
    offset drift cannot be seen in a single frame (a warmer scene looks the same), so the target
    keeps the noisy frame's overall level and the network is asked to remove only what is
    observable: stripes, fixed pattern, shading and temporal noise. Without it, a drift that is large
    against a low-contrast indoor scene would darken (and clip) a good part of the target.
    """
    from tidy.tonemap import fixed_range

    if source not in ("noisy", "clean"):
        raise TidyError(f"tidy/data/eight_bit.py: tone_source must be 'noisy' or 'clean', got {source!r}")
    clean_f = clean_raw.astype(np.float64)
    noisy_f = noisy_raw.astype(np.float64)
    if align_dc:
        clean_f = clean_f + (float(np.median(noisy_f)) - float(np.median(clean_f)))
    ref = noisy_f if source == "noisy" else clean_f
    lo, hi = np.percentile(ref, [lo_pct, hi_pct])
    if hi <= lo:  # flat crop: any non-empty range keeps fixed_range well defined
        hi = lo + 1.0
    return fixed_range(clean_f, float(lo), float(hi)), fixed_range(noisy_f, float(lo), float(hi))


def to_u8(img01: np.ndarray) -> np.ndarray:
    """[0, 1] float -> uint8 with rounding and clipping (the network's input quantisation)."""
    return np.clip(np.round(np.asarray(img01, dtype=np.float64) * 255.0), 0, 255).astype(np.uint8)
