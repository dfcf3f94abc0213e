"""The synthetic noise of one training crop, per noise kind: ``raw16``, ``stripe8`` and ``gaussian``.

``raw16``
    The microbolometer model of :mod:`tidy.noise.camera`. An 8-bit clean crop is mapped to a
    plausible scene temperature range (:func:`sample_scene_range`: an indoor or an outdoor span),
    converted to raw counts with :func:`tidy.radiometry.celsius_to_raw`, and a fresh
    :class:`~tidy.noise.camera.SimulatedCamera` of the crop's size with
    :func:`tidy.noise.random_camera.random_noise_config` adds the noise at a random time since the
    last NUC. A 16-bit clean image is used as raw counts directly. Both raw images are then
    tone-mapped with the SAME linear mapping (:func:`tidy.data.eight_bit.tonemap_pair`): the
    0.5/99.5 percentiles of the *noisy* raw crop, by default. Why one mapping: if clean and noisy
    were tone-mapped separately (e.g. Fieldscale on each) the pair would differ by a tone curve as
    well as by the noise, and the network would have to learn to guess the clean image's curve.
    Why from the noisy image: that is the only image available at inference, so the input's tone
    statistics match what the deployed model sees, and the target is the clean scene in that same
    tone space. ``tone_source="clean"`` is the alternative. (At inference the Denoiser tone-maps
    16-bit input with Fieldscale, a local, non-linear curve; a linear curve at training time is a
    known mismatch, softened by the random scene ranges; see ``tidy/weights/README.md``.)
``stripe8``
    The 8-bit destriping-paper models (:func:`tidy.noise.stripes.stripe_noise_8bit`, kinds
    column_offset, column_gain_offset, periodic, mixed) on [0, 1], then weak row offsets (p = 0.5)
    and Gaussian pixel noise with sigma ~ U(0, 0.03).
``gaussian``
    Additive Gaussian noise, sigma ~ U(2, 30) / 255.

Each function takes a numpy Generator and returns ``(clean_u8, noisy_u8)``, both [H, W]; a pair is
a pure function of the crop and the generator's state.
"""

from __future__ import annotations

import numpy as np

from tidy.data.eight_bit import to_u8, tonemap_pair
from tidy.noise.camera import SimulatedCamera
from tidy.noise.random_camera import random_noise_config
from tidy.noise.stripes import STRIPE_KINDS, stripe_noise_8bit
from tidy.radiometry import celsius_to_raw


def sample_scene_range(rng: np.random.Generator) -> tuple[float, float]:
    """A random scene temperature range ``(lo_C, hi_C)``: indoor (p=0.5) or outdoor."""
    if rng.random() < 0.5:  # indoor: low contrast
        centre, span = rng.uniform(18.0, 30.0), rng.uniform(2.0, 8.0)
    else:  # outdoor: wider span, any season
        centre, span = rng.uniform(-5.0, 35.0), rng.uniform(8.0, 40.0)
    return centre - span / 2, centre + span / 2


def u8_to_raw(img_u8: np.ndarray, lo_c: float, hi_c: float) -> np.ndarray:
    """Map an 8-bit image linearly onto ``[lo_c, hi_c]`` Celsius, then to raw counts (uint16)."""
    t = lo_c + (img_u8.astype(np.float64) / 255.0) * (hi_c - lo_c)
    return np.clip(np.round(celsius_to_raw(t)), 0, 65535).astype(np.uint16)


def synth_raw16(
    clean: np.ndarray,
    rng: np.random.Generator,
    config=None,
    scene_range: tuple[float, float] | None = None,
    t_s: float = 0.0,
    tone_source: str = "noisy",
) -> tuple[np.ndarray, np.ndarray]:
    """16-bit microbolometer noise on one crop; returns ``(clean_u8, noisy_u8)``, both [H, W].

    ``clean``: uint8 (mapped to raw through ``scene_range``, random when None) or uint16 raw.
    ``config``: a :class:`tidy.noise.camera.NoiseConfig` or preset name (random when None).
    ``t_s``: camera time of the (first and only) frame; the time since the last NUC at that
    frame is the config's ``initial_time_since_nuc_s`` (randomised by ``random_noise_config``).
    """
    if clean.dtype == np.uint8:
        lo, hi = scene_range if scene_range is not None else sample_scene_range(rng)
        clean_raw = u8_to_raw(clean, lo, hi)
    else:
        clean_raw = clean.astype(np.uint16, copy=False)
    if config is None:
        config = random_noise_config(rng)
    h, w = clean_raw.shape
    cam = SimulatedCamera(config, h, w, seed=int(rng.integers(0, 2**31 - 1)))
    noisy_raw = cam.apply(clean_raw, t_s)
    return tonemap_pair(clean_raw, noisy_raw, source=tone_source)


def row_offsets(h: int, w: int, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """Row stripes: one Gaussian offset per row (std ``sigma`` on [0, 1]), tiled along the row."""
    return np.repeat(rng.normal(0.0, sigma, size=(h, 1)), w, axis=1)


def synth_stripe8(clean_u8: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """8-bit stripe models (random kind) + optional row stripes + pixel noise; ``(clean, noisy)`` u8."""
    x = clean_u8.astype(np.float64) / 255.0
    kind = STRIPE_KINDS[int(rng.integers(len(STRIPE_KINDS)))]
    y = np.asarray(stripe_noise_8bit(x, kind, rng), dtype=np.float64)
    if rng.random() < 0.5:
        y = y + row_offsets(*y.shape, sigma=rng.uniform(0.0, 0.02), rng=rng)
    y = y + rng.normal(0.0, rng.uniform(0.0, 0.03), size=y.shape)
    return clean_u8, to_u8(y)


def synth_gaussian(clean_u8: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Additive Gaussian noise with sigma ~ U(2, 30)/255; ``(clean, noisy)`` u8."""
    sigma = rng.uniform(2.0, 30.0) / 255.0
    x = clean_u8.astype(np.float64) / 255.0
    return clean_u8, to_u8(x + rng.normal(0.0, sigma, size=x.shape))
