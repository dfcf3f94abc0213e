"""Fixed benchmark pairs: one noisy image per clean image and preset, the same on every run and machine.

The presets (:data:`VALIDATION_PRESETS`) have fixed parameters rather than random strengths, so
their scores can be read: ``gaussian15`` (sigma 15/255), ``stripes`` (column offsets + column gain
+ weaker row offsets + pixel noise, :data:`STRIPES_PRESET`), ``indoor_severe`` (the 16-bit preset
of :mod:`tidy.noise.camera` on an indoor scene span, tone-mapped like ``raw16`` training pairs),
``gaussian2`` and ``wide8``. Each pair is drawn with a seed derived from the preset name and a
caller's seed (the file name, for the validation set), so the noise does not depend on the order
of the files or the machine.
"""

from __future__ import annotations

import hashlib

import numpy as np

from tidy.data.eight_bit import to_u8
from tidy.data.synth import row_offsets, synth_raw16
from tidy.errors import TidyError
from tidy.noise.wide import synth_wide8

BENCHMARK_PRESETS = ("gaussian15", "stripes", "indoor_severe")
VALIDATION_PRESETS = BENCHMARK_PRESETS + ("gaussian2", "wide8")
"""Every preset :func:`benchmark_pair` knows: the three benchmarks, ``gaussian2`` (sigma 2/255, the
nearly clean frames the network sees after the temporal correction of :mod:`tidy.video`) and
``wide8`` (one fixed draw of :mod:`tidy.noise.wide` per image, a training family)."""

STRIPES_PRESET = dict(column_offset=0.04, column_gain=0.04, row_offset=0.015, pixel_sigma=0.02)
"""The ``stripes`` benchmark on [0, 1]: y = (1 + g_col) * x + o_col + r_row + n, with
g_col ~ N(0, 0.04), o_col ~ N(0, 0.04) (about 10/255), r_row ~ N(0, 0.015), n ~ N(0, 0.02)."""
INDOOR_SEVERE_RANGE = (20.0, 26.0)
"""Scene range (Celsius) onto which 8-bit images are mapped for the ``indoor_severe`` benchmark."""


def _seed_of(*parts: object) -> int:
    """A stable 63-bit seed from strings/ints (independent of Python's hash randomisation)."""
    h = hashlib.sha1("|".join(str(p) for p in parts).encode("utf-8")).hexdigest()
    return int(h[:16], 16) & ((1 << 63) - 1)


def benchmark_noisy(clean: np.ndarray, preset: str, seed: int | str) -> np.ndarray:
    """The fixed noisy version of a clean image for a benchmark preset; uint8 [H, W].

    ``clean``: uint8 [H, W]. ``seed``: an int or a string (e.g. the file name); the noise is a
    deterministic function of (preset, seed) and the image. Presets: :data:`BENCHMARK_PRESETS`.
    For ``indoor_severe`` the clean reference is itself re-quantised through the raw path; use
    :func:`benchmark_pair` to get the matching clean image.
    """
    return benchmark_pair(clean, preset, seed)[1]


def benchmark_pair(clean: np.ndarray, preset: str, seed: int | str) -> tuple[np.ndarray, np.ndarray]:
    """``(clean_u8, noisy_u8)`` for a benchmark preset (see :func:`benchmark_noisy`)."""
    if clean.ndim != 2 or clean.dtype != np.uint8:
        raise TidyError(f"tidy/data/benchmark.py: benchmark images must be uint8 [H, W], got {clean.dtype} "
                        f"{clean.shape}")
    rng = np.random.default_rng(_seed_of("benchmark", preset, seed))
    x = clean.astype(np.float64) / 255.0
    h, w = clean.shape
    if preset == "gaussian15":
        return clean, to_u8(x + rng.normal(0.0, 15.0 / 255.0, size=x.shape))
    if preset == "stripes":
        p = STRIPES_PRESET
        g = rng.normal(0.0, p["column_gain"], size=(1, w))
        o = rng.normal(0.0, p["column_offset"], size=(1, w))
        y = (1.0 + g) * x + o + row_offsets(h, w, p["row_offset"], rng) + rng.normal(0.0, p["pixel_sigma"], (h, w))
        return clean, to_u8(y)
    if preset == "indoor_severe":
        return synth_raw16(
            clean, rng, config="indoor_severe", scene_range=INDOOR_SEVERE_RANGE)
    if preset == "gaussian2":
        return clean, to_u8(x + rng.normal(0.0, 2.0 / 255.0, size=x.shape))
    if preset == "wide8":
        return synth_wide8(clean, rng)
    raise TidyError(f"tidy/data/benchmark.py: unknown benchmark preset {preset!r}; "
                    f"choose one of {list(VALIDATION_PRESETS)}")
