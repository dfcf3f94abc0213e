"""The wide 8-bit training noise family (``noise_mix`` kind ``wide8``).

A model fitted to one noise generator learns that generator and falls behind classical filters
on stripe models it has not seen. ``wide8`` draws every sample from a broad family instead, so
that stripe models written elsewhere fall inside it:

* **scene contrast** (p = ``low_contrast_p``): the clean crop is squeezed to a fraction
  ``c ~ logU(contrast)`` of its grey range around its mean (an indoor scene a few kelvin wide);
  after the noise, an AGC-like stretch maps the noisy image's ``stretch_pct`` percentiles to
  [0, 1], and the clean target goes through the *same* affine map (so the pair differs by the
  noise only, and the pattern ends up large against the scene, as in real low-contrast frames);
* **pattern strength** relative to the scene: ``A = r * std(scene)`` with ``r ~ logU(strength)``,
  from faint (1 % of the scene's spread) to twice the scene; ``A`` is shared out over the
  components below with random Dirichlet weights (:data:`SHARE_ALPHA`), each component present with probability 0.7;
* **column offsets**, one of five spectra: white; smooth (1/f-like, a random walk high-passed);
  blocks of 2-16 columns (shared readout channels); sparse strong columns; periodic (period 2-8);
* **column gain** ``(1 + g_col)`` around the scene mean, ``g_col ~ N(0, s)``, ``s ~ logU(col_gain)``;
* **row offsets**: white or smooth, at ``U(row_fraction)`` of their share of ``A`` (rows are weaker);
* **per-pixel offset** (white or blurred once) and **per-pixel gain** ``N(0, s)``, ``s ~ U(pixel_gain)``;
* **shading**: a radial bowl with a random centre and sign, or a plane (a drifting gradient);
* **dead/hot pixels** (p = ``defect_p``), density ``logU(defect_density)``, stuck at 0 or 1;
* **temporal noise**: Gaussian with ``sigma ~ logU(temporal_sigma)`` or (p = ``poisson_p``)
  Poisson-Gaussian, variance ``a * x + b`` with the same total at mid-grey;
* **8-bit quantisation** of the noisy image (the clean target is quantised too).

Everything is on [0, 1] floats; ``synth_wide8`` takes and returns uint8 ``[H, W]`` arrays and a
``numpy`` Generator, so a sample is a pure function of the generator's state (the trainer seeds it
by ``(seed, index)``). This module shares no code and no statistics with the evidence families
(:mod:`tidy.noise.heldout`, :mod:`tidy.noise.independent`, :mod:`tidy.noise.real_pattern`); those
are never trained on.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from tidy.errors import TidyError

COLUMN_SPECTRA = ("white", "smooth", "blocks", "sparse", "periodic")
SHARE_ALPHA = np.array([3.0, 1.0, 1.5, 1.0, 1.5, 0.7])
"""Dirichlet weights of the pattern's components: column offsets, row offsets, pixel offsets,
shading, column gain, pixel gain. Columns get the largest expected share (readout stripes run
along columns in real microbolometers)."""


@dataclass(frozen=True)
class WideNoiseConfig:
    """Ranges of the ``wide8`` family; ``(lo, hi)`` pairs are sampled log-uniformly unless noted."""

    low_contrast_p: float = 0.35
    contrast: tuple[float, float] = (0.06, 0.5)
    stretch_pct: tuple[float, float] = (0.5, 99.5)
    strength: tuple[float, float] = (0.01, 2.0)
    component_p: float = 0.7
    col_gain: tuple[float, float] = (0.002, 0.12)
    row_fraction: tuple[float, float] = (0.05, 0.6)
    pixel_gain: tuple[float, float] = (0.0, 0.04)  # uniform
    defect_p: float = 0.3
    defect_density: tuple[float, float] = (1e-5, 3e-3)
    temporal_sigma: tuple[float, float] = (0.3 / 255, 25.0 / 255)
    poisson_p: float = 0.4

    def __post_init__(self) -> None:
        for name in ("contrast", "strength", "col_gain", "row_fraction", "defect_density", "temporal_sigma"):
            lo, hi = getattr(self, name)
            if not 0 < lo <= hi:
                raise TidyError(f"tidy/noise/wide.py: {name} must be 0 < lo <= hi, got {(lo, hi)}")
        for name in ("low_contrast_p", "component_p", "defect_p", "poisson_p"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise TidyError(f"tidy/noise/wide.py: {name} must be in [0, 1], got {getattr(self, name)}")


def wide_noise_config(overrides: dict | None = None) -> WideNoiseConfig:
    """:class:`WideNoiseConfig` with ``overrides`` (plain data, e.g. from a YAML train config:
    lists become tuples); an unknown field or a bad range raises :class:`TidyError`."""
    overrides = dict(overrides or {})
    names = {f.name for f in fields(WideNoiseConfig)}
    bad = sorted(set(overrides) - names)
    if bad:
        raise TidyError(f"tidy/noise/wide.py: unknown wide8 option(s) {bad}; valid: {sorted(names)}")
    try:
        return WideNoiseConfig(**{k: tuple(float(x) for x in v) if isinstance(v, (list, tuple)) else float(v)
                                  for k, v in overrides.items()})
    except (TypeError, ValueError) as e:
        raise TidyError(f"tidy/noise/wide.py: bad wide8 option value in {overrides}: {e}") from None


def _logu(rng: np.random.Generator, lo_hi: tuple[float, float]) -> float:
    lo, hi = lo_hi
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


def _unit_std(v: np.ndarray) -> np.ndarray:
    v = v - v.mean()
    s = v.std()
    return v / s if s > 1e-12 else v


def column_profile(w: int, spectrum: str, rng: np.random.Generator) -> np.ndarray:
    """A zero-mean, unit-std column offset profile of length ``w`` with the given spectrum."""
    if spectrum == "white":
        v = rng.normal(size=w)
    elif spectrum == "smooth":  # random walk, minus a long moving average (1/f-like, no DC drift)
        walk = np.cumsum(rng.normal(size=w))
        k = int(rng.integers(8, 64))
        v = walk - np.convolve(walk, np.ones(k) / k, mode="same")
        v = v + 0.3 * rng.normal(size=w)
    elif spectrum == "blocks":
        size = int(rng.integers(2, 17))
        v = np.repeat(rng.normal(size=w // size + 1), size)[:w] + 0.3 * rng.normal(size=w)
    elif spectrum == "sparse":
        v = 0.2 * rng.normal(size=w)
        n = max(1, int(w * rng.uniform(0.005, 0.05)))
        idx = rng.choice(w, size=n, replace=False)
        v[idx] += rng.choice([-1.0, 1.0], size=n) * rng.uniform(2.0, 6.0, size=n)
    elif spectrum == "periodic":
        period = int(rng.integers(2, 9))
        v = np.tile(rng.normal(size=period), w // period + 1)[:w] + 0.3 * rng.normal(size=w)
    else:
        raise TidyError(f"tidy/noise/wide.py: unknown column spectrum {spectrum!r}; choose from {COLUMN_SPECTRA}")
    return _unit_std(v)


def _row_profile(h: int, rng: np.random.Generator) -> np.ndarray:
    if rng.random() < 0.5:
        return _unit_std(rng.normal(size=h))
    return column_profile(h, "smooth", rng)


def _shading(h: int, w: int, rng: np.random.Generator) -> np.ndarray:
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    if rng.random() < 0.6:  # radial bowl, random centre and sign
        cy, cx = rng.uniform(0.2, 0.8) * h, rng.uniform(0.2, 0.8) * w
        s = ((yy - cy) ** 2 + (xx - cx) ** 2) / (0.25 * (h * h + w * w))
        s = s * rng.choice([-1.0, 1.0])
    else:  # a plane: a gradient that drifts across the array
        a = rng.uniform(0, 2 * np.pi)
        s = np.cos(a) * xx / w + np.sin(a) * yy / h
    return _unit_std(s)


def _blur_once(v: np.ndarray) -> np.ndarray:
    p = np.pad(v, 1, mode="edge")
    return (p[:-2, 1:-1] + p[2:, 1:-1] + p[1:-1, :-2] + p[1:-1, 2:] + 2 * v) / 6.0


def synth_wide8(clean_u8: np.ndarray, rng: np.random.Generator,
                config: WideNoiseConfig = WideNoiseConfig()) -> tuple[np.ndarray, np.ndarray]:
    """One ``wide8`` pair: ``(clean_target_u8, noisy_u8)``, both uint8 ``[H, W]`` (see the module doc)."""
    if clean_u8.ndim != 2 or clean_u8.dtype != np.uint8:
        raise TidyError(f"tidy/noise/wide.py: expected a uint8 [H, W] image, got {clean_u8.dtype} {clean_u8.shape}")
    cfg = config
    h, w = clean_u8.shape
    x = clean_u8.astype(np.float64) / 255.0
    low = rng.random() < cfg.low_contrast_p
    if low:
        c = _logu(rng, cfg.contrast)
        m = float(x.mean())
        x = np.clip(m + c * (x - m), 0.0, 1.0)
    spread = max(float(x.std()), 2.0 / 255.0)
    amp = _logu(rng, cfg.strength) * spread
    present = rng.random(6) < cfg.component_p
    if not present.any():
        present[int(rng.integers(6))] = True
    share = rng.dirichlet(SHARE_ALPHA) * present
    share = share / share.sum()
    a_col, a_row, a_pix, a_shade, a_gain, a_pgain = amp * share

    y = x.copy()
    mean = float(x.mean())
    if a_gain > 0:  # column gain around the scene mean
        g = rng.normal(0.0, _logu(rng, cfg.col_gain), size=(1, w))
        y = y + g * (x - mean)
    if a_pgain > 0:
        y = y + rng.normal(0.0, rng.uniform(*cfg.pixel_gain), size=(h, w)) * (x - mean)
    if a_col > 0:
        spectrum = COLUMN_SPECTRA[int(rng.integers(len(COLUMN_SPECTRA)))]
        y = y + a_col * column_profile(w, spectrum, rng)[None, :]
    if a_row > 0:
        y = y + a_row * rng.uniform(*cfg.row_fraction) * _row_profile(h, rng)[:, None]
    if a_pix > 0:
        p = rng.normal(size=(h, w))
        if rng.random() < 0.5:
            p = _unit_std(_blur_once(p))
        y = y + a_pix * p
    if a_shade > 0:
        y = y + a_shade * _shading(h, w, rng)

    sigma = _logu(rng, cfg.temporal_sigma)
    if rng.random() < cfg.poisson_p:  # Poisson-Gaussian: var = a * x + b, total sigma^2 at mid-grey
        frac = rng.uniform(0.3, 0.9)
        a, b = 2.0 * frac * sigma**2, (1.0 - frac) * sigma**2
        y = y + rng.normal(size=(h, w)) * np.sqrt(np.clip(a * np.clip(x, 0, 1) + b, 0.0, None))
    else:
        y = y + rng.normal(0.0, sigma, size=(h, w))

    if rng.random() < cfg.defect_p:
        n = int(round(_logu(rng, cfg.defect_density) * h * w))
        if n:
            idx = rng.choice(h * w, size=min(n, h * w), replace=False)
            y.flat[idx] = rng.choice([0.0, 1.0], size=idx.size)

    if low:  # AGC: the noisy image's percentiles to [0, 1]; the clean target through the same map
        lo, hi = np.percentile(y, cfg.stretch_pct)
        if hi - lo < 1e-6:
            hi = lo + 1e-6
        y = (y - lo) / (hi - lo)
        x = (x - lo) / (hi - lo)
    return _q8(x), _q8(y)


def _q8(v: np.ndarray) -> np.ndarray:
    return np.clip(np.rint(v * 255.0), 0, 255).astype(np.uint8)
