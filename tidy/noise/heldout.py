"""Held-out noise families for 8-bit thermal images (benchmark only, never for training).

Independence
------------
This module was written WITHOUT reading the project's training noise generators
(:mod:`tidy.noise.camera`, :mod:`tidy.noise.stripes`, :mod:`tidy.noise.wide`, :mod:`tidy.data`)
or the independent camera (:mod:`tidy.noise.independent`), and without copying any statistics
from them. It is built from general knowledge of uncooled microbolometer focal-plane arrays
(FPAs) and their readout electronics. It exists so that the quality benchmark can score
denoisers on a noise family they were never trained on. **It must never be used to make
training data** (nor to tune a model's training noise); doing so would void its use as a
held-out family. An import-linter contract in ``pyproject.toml`` keeps it apart from the
training side in both directions.

Conventions
-----------
All work is in float64 on the 8-bit grey scale (1 DN = one 8-bit step). "Unit" patterns below
are zero-mean with standard deviation 1 before they are scaled. Every random draw comes from one
``numpy.random.Generator`` seeded from (seed, family), so the output is a pure function of
(image, family, seed). A string seed is turned into an int with SHA-256 (stable across runs and
machines, unlike ``hash()``). ``R`` is the clean image's grey range, ``p99.5 - p0.5``, floored
at 40 DN so that near-flat images still get a visible pattern.

Family ``readout`` (target = the input image)
---------------------------------------------
Fixed pattern ``P`` = responsivity (gain) part + offset part, scaled so that ``std(P) = A`` with
``A = R * LogUniform(0.05, 0.15)`` (before the bad-column defects, which add a little more).

* Gain part: ``(s - m_ref) * (G - 1)``; ``m_ref ~ U(p0.5, p99.5)`` is the level of the last
  one-point (shutter) NUC where residual gain errors vanish, so the gain FPN grows with the
  scene's distance from the shutter temperature. ``G - 1`` = column-amplifier gain
  ``N(0, U(0.01, 0.05))`` + ADC-channel gain ``N(0, U(0.005, 0.02))`` (columns multiplexed onto
  ``n_ch in {2, 4, 8}`` output channels, column ``c`` -> channel ``c % n_ch``) + per-detector
  responsivity ``LogNormal(0, U(0.01, 0.03)) - 1``. Its variance is capped at 45 % of ``A**2``.
* Offset part (variance fractions ``f`` drawn per image, then renormalised):
  column offsets ``f_col ~ U(0.55, 0.80)``, themselves a random Dirichlet(2,2,2,1.5) mix of
  white per-column-amplifier offsets, a 1/f**beta profile across columns (``beta ~ U(0.8, 1.6)``:
  1/f noise of the column amplifiers/bias DACs frozen into the frame), interleaved ADC-channel
  offsets, and offsets of contiguous blocks of ``{16, 32, 64}`` columns sharing a bias line;
  row offsets ``f_row ~ U(0.01, 0.04)`` with a 1/f**beta spectrum, ``beta ~ U(1.0, 2.0)`` (rows
  are read at successive times, so bias-supply 1/f noise shows as row streaks); a smooth
  substrate-temperature offset ``f_sub ~ U(0.02, 0.08)`` (random plane + bowl, from uneven
  thermal coupling of the FPA to its substrate); per-detector offsets with the rest, drawn from
  a Student-t with 5 degrees of freedom (a heavy tail of high-offset detectors).
* Bad columns: ``Poisson(1.5)`` of them (at most ``W // 16``), each 1 or (p = 0.2) 2 adjacent
  columns, of one type: offset (``+-U(3, 6)`` times the column-offset std), low gain
  (gain ``U(0.5, 0.85)``), or noisy (temporal noise times ``U(2.5, 5)``).
* Defective pixels: density ``U(0, 2e-4)``; half hot (``+U(40, 120)`` DN), half dead (stuck at
  ``m_ref``).
* Temporal noise: Gaussian with variance ``sr**2 + ss**2 * (s - p0.5) / R`` (read/Johnson noise
  ``sr ~ U(0.8, 2.5)`` DN plus a shot-like signal-dependent term, ``ss ~ U(0.5, 2.0)`` DN at the
  top of the range), correlated along each row by a first-order IIR with ``rho ~ U(0, 0.35)``
  (finite bandwidth of the multiplexer/output buffer, which scans along a row).
* Quantisation: the raw signal goes through an ADC of step ``255 / 2**b``, ``b in {10..13}``,
  then is rounded and clipped to 8 bits.

Family ``lowcontrast`` (target = the clean image mapped by the same AGC)
------------------------------------------------------------------------
An indoor scene with little temperature spread under a camera whose fixed pattern is strong
compared with the scene, then a percentile AGC.

* Scene: the clean image linearly compressed so its ``p0.5..p99.5`` span is
  ``Wc = 255 * U(0.10, 0.25)`` DN, around a base level ``U(0.3, 0.7) * 255``.
* Columns: offsets with std ``U(0.05, 0.12) * Wc`` (same 4-way mix as above) and gain errors
  ``N(0, U(0.01, 0.04))`` about a reference level inside the scene range; weak 1/f row offsets,
  std ``U(0.01, 0.025) * Wc``.
* 2-D low-frequency pattern, std ``U(0.05, 0.12) * Wc``: spectrum ``(f**2 + f0**2)**(-beta/2)``,
  ``beta ~ U(2.0, 3.0)``, ``f0 ~ U(0.01, 0.04)`` cycles/px (residual non-uniformity drift since
  the last shutter).
* Optics shading, peak-to-peak ``U(0.35, 0.9) * Wc``: a weighted sum (Dirichlet(2,2,2)) of a
  cos**4 fall-off ``1 - cos(theta)**4`` (half field of view ``U(12, 30)`` degrees; the lens
  housing fills in where the optics lose throughput, so the sign is random: housing warmer or
  colder than the scene), a narcissus blob (Gaussian, radius ``U(0.15, 0.4)`` of the half
  diagonal, usually dark: the detector sees its own cold reflection), and lens-housing radiation
  (a linear ramp in a random direction plus a radial r**2 term). The optical centre is
  off-centre by up to ``+-30 %`` of each dimension, and the narcissus centre is a further
  ``+-10 %`` away from it.
* Per-detector offsets, std ``U(0.02, 0.05) * Wc``; per-detector responsivity LogNormal
  ``sigma ~ U(0.01, 0.03)``.
* Temporal noise: variance ``sr**2 + ss**2 * (s - lo) / Wc`` with ``sr ~ U(0.02, 0.05) * Wc``,
  ``ss ~ U(0.01, 0.03) * Wc``, row-correlated by ``rho ~ U(0, 0.3)``.
* ADC step ``255 / 2**b``, ``b in {9, 10, 11}``.
* AGC: ``lo, hi`` = percentiles ``U(0.5, 2)`` and ``U(98, 99.5)`` of the noisy raw frame; both the
  noisy raw frame and the clean compressed scene are mapped by ``255 * (x - lo) / (hi - lo)``,
  rounded and clipped. The target is therefore pixel-aligned with the noisy image (same gain and
  level); it need not span the full 8-bit range because the noisy frame's range also holds the
  shading.

API: ``FAMILIES``, ``heldout_pair(clean_u8, family, seed) -> (target_u8, noisy_u8)`` and
``heldout_noisy(clean_u8, family, seed) -> noisy_u8``.
"""

from __future__ import annotations

import hashlib

import numpy as np

FAMILIES = ("readout", "lowcontrast")

_TAG = 0x48454C44  # "HELD": keeps these streams apart from any other use of the same seed


# --------------------------------------------------------------------------------------------
# seeding and checks


def _seed_int(seed: int | str) -> int:
    if isinstance(seed, (bool, np.bool_)):
        raise ValueError(f"seed must be an int or a str, got {type(seed).__name__}")
    if isinstance(seed, str):
        return int.from_bytes(hashlib.sha256(seed.encode("utf-8")).digest()[:8], "little")
    if isinstance(seed, (int, np.integer)):
        return int(seed) & ((1 << 64) - 1)
    raise ValueError(f"seed must be an int or a str, got {type(seed).__name__}")


def _rng(family: str, seed: int | str) -> np.random.Generator:
    return np.random.default_rng([_seed_int(seed), FAMILIES.index(family), _TAG])


def _check(clean_u8: np.ndarray, family: str) -> None:
    if family not in FAMILIES:
        raise ValueError(f"unknown held-out noise family {family!r}; expected one of {FAMILIES}")
    if not isinstance(clean_u8, np.ndarray):
        raise ValueError(f"expected a numpy array, got {type(clean_u8).__name__}")
    if clean_u8.ndim != 2:
        raise ValueError(f"expected a 2-D single-channel image, got shape {clean_u8.shape}")
    if clean_u8.dtype != np.uint8:
        raise ValueError(f"expected a uint8 image, got dtype {clean_u8.dtype}")
    if clean_u8.shape[0] < 2 or clean_u8.shape[1] < 2:
        raise ValueError(f"image too small for the held-out noise model: shape {clean_u8.shape}")


# --------------------------------------------------------------------------------------------
# pattern helpers (all return zero-mean, unit-std arrays unless stated)


def _unit(x: np.ndarray) -> np.ndarray:
    x = x - x.mean()
    sd = x.std()
    return x / sd if sd > 1e-12 else np.zeros_like(x)


def _pink1d(n: int, beta: float, rng: np.random.Generator) -> np.ndarray:
    """1/f**beta noise of length n (spectral synthesis, DC removed)."""
    spec = np.fft.rfft(rng.standard_normal(n))
    f = np.fft.rfftfreq(n)
    amp = np.zeros_like(f)
    amp[1:] = f[1:] ** (-beta / 2.0)
    return _unit(np.fft.irfft(spec * amp, n))


def _lowfreq2d(h: int, w: int, beta: float, f0: float, rng: np.random.Generator) -> np.ndarray:
    """Smooth 2-D field with spectrum (f^2 + f0^2)^(-beta/2)."""
    spec = np.fft.rfft2(rng.standard_normal((h, w)))
    fy = np.fft.fftfreq(h)[:, None]
    fx = np.fft.rfftfreq(w)[None, :]
    amp = (fy * fy + fx * fx + f0 * f0) ** (-beta / 2.0)
    amp[0, 0] = 0.0
    return _unit(np.fft.irfft2(spec * amp, s=(h, w)))


def _column_offsets(w: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, int]:
    """Column-offset profile from the column-parallel readout: white + 1/f + ADC channel + block.

    Returns (unit profile of length w, channel index per column, number of channels)."""
    n_ch = int(rng.choice([2, 4, 8]))
    ch = np.arange(w) % n_ch
    block = int(rng.choice([16, 32, 64]))
    blk = np.arange(w) // block
    white = rng.standard_normal(w)
    pink = _pink1d(w, rng.uniform(0.8, 1.6), rng)
    chan = rng.standard_normal(n_ch)[ch]
    blocks = rng.standard_normal(int(blk.max()) + 1)[blk]
    wts = rng.dirichlet([2.0, 2.0, 2.0, 1.5])
    prof = sum(np.sqrt(a) * _unit(p) for a, p in zip(wts, (white, pink, chan, blocks)))
    return _unit(prof), ch, n_ch


def _substrate(h: int, w: int, rng: np.random.Generator) -> np.ndarray:
    """Smooth offset from the substrate temperature: random plane plus a weak bowl."""
    y = np.linspace(-1.0, 1.0, h)[:, None]
    x = np.linspace(-1.0, 1.0, w)[None, :]
    cy, cx = rng.uniform(-0.5, 0.5, 2)
    field = rng.normal() * x + rng.normal() * y + 0.5 * rng.normal() * ((x - cx) ** 2 + (y - cy) ** 2)
    return _unit(field)


def _shading(h: int, w: int, rng: np.random.Generator) -> np.ndarray:
    """Optics shading: cos^4 fall-off, narcissus, lens-housing radiation; off-centre; p-p = 1."""
    half_diag = 0.5 * np.hypot(h, w)
    cy = (0.5 + rng.uniform(-0.3, 0.3)) * h
    cx = (0.5 + rng.uniform(-0.3, 0.3)) * w
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    r = np.hypot(yy - cy, xx - cx) / half_diag  # 1 at a corner of a centred image
    # cos^4: theta from the half field of view; the housing fills in the lost throughput.
    tan_half = np.tan(np.deg2rad(rng.uniform(12.0, 30.0)))
    cos4 = np.cos(np.arctan(r * tan_half)) ** 4
    vign = (1.0 - cos4) * rng.choice([-1.0, 1.0])
    # narcissus: the detector sees its own (cold) reflection near the optical axis.
    ny = cy + rng.uniform(-0.1, 0.1) * h
    nx = cx + rng.uniform(-0.1, 0.1) * w
    rad = rng.uniform(0.15, 0.4)
    rn = np.hypot(yy - ny, xx - nx) / half_diag
    sign_n = -1.0 if rng.random() < 0.8 else 1.0
    narc = sign_n * np.exp(-0.5 * (rn / rad) ** 2)
    # lens-housing radiation: one side of the housing warmer, plus a radial term.
    ang = rng.uniform(0.0, 2.0 * np.pi)
    ramp = (np.cos(ang) * (xx - cx) + np.sin(ang) * (yy - cy)) / half_diag
    house = ramp + rng.uniform(-1.0, 1.0) * r * r
    parts = [_unit(vign), _unit(narc), _unit(house)]
    wts = rng.dirichlet([2.0, 2.0, 2.0])
    field = sum(np.sqrt(a) * p for a, p in zip(wts, parts))
    ptp = float(field.max() - field.min())
    return (field - field.mean()) / ptp if ptp > 1e-12 else np.zeros((h, w))


def _row_correlated(noise: np.ndarray, rho: float) -> np.ndarray:
    """First-order IIR along each row (readout bandwidth), variance preserved."""
    if rho <= 0.0:
        return noise
    out = np.empty_like(noise)
    out[:, 0] = noise[:, 0]
    k = np.sqrt(1.0 - rho * rho)
    for j in range(1, noise.shape[1]):
        out[:, j] = rho * out[:, j - 1] + k * noise[:, j]
    return out


def _adc(x: np.ndarray, bits: int) -> np.ndarray:
    q = 255.0 / float(2**bits)
    return np.round(x / q) * q


def _to_u8(x: np.ndarray) -> np.ndarray:
    return np.clip(np.rint(x), 0, 255).astype(np.uint8)


# --------------------------------------------------------------------------------------------
# families


def _readout(clean_u8: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    h, w = clean_u8.shape
    s = clean_u8.astype(np.float64)
    lo, hi = (float(v) for v in np.percentile(s, [0.5, 99.5]))
    grey = max(hi - lo, 40.0)
    amp = grey * float(np.exp(rng.uniform(np.log(0.05), np.log(0.15))))
    m_ref = rng.uniform(lo, hi) if hi > lo else lo

    # responsivity (gain) non-uniformity about the NUC reference level
    col_prof, ch, n_ch = _column_offsets(w, rng)
    g_col = rng.normal(0.0, rng.uniform(0.01, 0.05), w)
    g_ch = rng.normal(0.0, rng.uniform(0.005, 0.02), n_ch)[ch]
    g_pix = rng.lognormal(0.0, rng.uniform(0.01, 0.03), (h, w)) - 1.0
    gain_part = (s - m_ref) * (g_col[None, :] + g_ch[None, :] + g_pix)
    gvar = float(gain_part.var())
    if gvar > 0.45 * amp * amp:
        gain_part *= np.sqrt(0.45 * amp * amp / gvar)

    # offset non-uniformity: columns >> rows; substrate; per-detector (heavy-tailed)
    f_col = rng.uniform(0.55, 0.80)
    f_row = rng.uniform(0.01, 0.04)
    f_sub = rng.uniform(0.02, 0.08)
    f_pix = max(1.0 - f_col - f_row - f_sub, 0.05)
    tot = f_col + f_row + f_sub + f_pix
    rows = _pink1d(h, rng.uniform(1.0, 2.0), rng)
    pix = _unit(rng.standard_t(5.0, (h, w)))
    offs = (
        np.sqrt(f_col / tot) * col_prof[None, :]
        + np.sqrt(f_row / tot) * rows[:, None]
        + np.sqrt(f_sub / tot) * _substrate(h, w, rng)
        + np.sqrt(f_pix / tot) * pix
    )
    # scale the offsets so that std(gain_part + t * offs) = amp
    a = float(offs.var())
    b = float(np.mean((gain_part - gain_part.mean()) * (offs - offs.mean())))
    c = float(gain_part.var()) - amp * amp
    t = (-b + np.sqrt(max(b * b - a * c, 0.0))) / a if a > 0 else 0.0
    pattern = gain_part + t * offs
    col_sd = t * np.sqrt(f_col / tot)

    # bad columns
    gain_bad = np.ones(w)
    noise_bad = np.ones(w)
    n_bad = min(int(rng.poisson(1.5)), w // 16)
    for _ in range(n_bad):
        c0 = int(rng.integers(0, w))
        cols = slice(c0, min(c0 + (2 if rng.random() < 0.2 else 1), w))
        kind = int(rng.integers(0, 3))
        if kind == 0:
            pattern[:, cols] += rng.choice([-1.0, 1.0]) * rng.uniform(3.0, 6.0) * max(col_sd, 1.0)
        elif kind == 1:
            gain_bad[cols] = rng.uniform(0.5, 0.85)
        else:
            noise_bad[cols] = rng.uniform(2.5, 5.0)
    raw = m_ref + (s - m_ref) * gain_bad[None, :] + pattern

    # defective pixels
    dens = rng.uniform(0.0, 2e-4)
    n_def = int(rng.poisson(dens * h * w))
    if n_def:
        idx = rng.integers(0, h * w, n_def)
        hot = rng.random(n_def) < 0.5
        flat = raw.reshape(-1)
        flat[idx[hot]] += rng.uniform(40.0, 120.0, int(hot.sum()))
        flat[idx[~hot]] = m_ref

    # temporal noise: read + shot-like, row-correlated by the readout bandwidth
    sr = rng.uniform(0.8, 2.5)
    ss = rng.uniform(0.5, 2.0)
    var = sr * sr + ss * ss * np.clip((raw - lo) / grey, 0.0, None)
    rho = rng.uniform(0.0, 0.35)
    tn = _row_correlated(rng.standard_normal((h, w)), rho) * np.sqrt(var) * noise_bad[None, :]
    raw = _adc(raw + tn, int(rng.integers(10, 14)))
    return _to_u8(raw)


def _lowcontrast(clean_u8: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    h, w = clean_u8.shape
    c = clean_u8.astype(np.float64)
    c_lo, c_hi = (float(v) for v in np.percentile(c, [0.5, 99.5]))
    span = max(c_hi - c_lo, 1.0)
    wc = 255.0 * rng.uniform(0.10, 0.25)
    base = 255.0 * rng.uniform(0.3, 0.7)
    scene = base + (c - 0.5 * (c_lo + c_hi)) * (wc / span)
    lo = base - 0.5 * wc
    m_ref = base + rng.uniform(-0.5, 0.5) * wc

    col_prof, _, _ = _column_offsets(w, rng)
    g_col = rng.normal(0.0, rng.uniform(0.01, 0.04), w)
    g_pix = rng.lognormal(0.0, rng.uniform(0.01, 0.03), (h, w)) - 1.0
    raw = m_ref + (scene - m_ref) * (1.0 + g_col[None, :] + g_pix)
    raw += rng.uniform(0.05, 0.12) * wc * col_prof[None, :]
    raw += rng.uniform(0.01, 0.025) * wc * _pink1d(h, rng.uniform(1.0, 2.0), rng)[:, None]
    raw += rng.uniform(0.05, 0.12) * wc * _lowfreq2d(h, w, rng.uniform(2.0, 3.0), rng.uniform(0.01, 0.04), rng)
    raw += rng.uniform(0.35, 0.9) * wc * _shading(h, w, rng)
    raw += rng.uniform(0.02, 0.05) * wc * _unit(rng.standard_normal((h, w)))

    sr = rng.uniform(0.02, 0.05) * wc
    ss = rng.uniform(0.01, 0.03) * wc
    var = sr * sr + ss * ss * np.clip((raw - lo) / wc, 0.0, None)
    rho = rng.uniform(0.0, 0.3)
    raw = raw + _row_correlated(rng.standard_normal((h, w)), rho) * np.sqrt(var)
    raw = _adc(raw, int(rng.integers(9, 12)))

    # camera AGC: percentile stretch of the noisy frame; the same map for the clean target
    p_lo, p_hi = rng.uniform(0.5, 2.0), rng.uniform(98.0, 99.5)
    a_lo, a_hi = (float(v) for v in np.percentile(raw, [p_lo, p_hi]))
    if a_hi - a_lo < 1e-6:
        a_hi = a_lo + 1e-6
    gain = 255.0 / (a_hi - a_lo)
    return _to_u8((scene - a_lo) * gain), _to_u8((raw - a_lo) * gain)


# --------------------------------------------------------------------------------------------
# public API


def heldout_pair(clean_u8: np.ndarray, family: str, seed: int | str) -> tuple[np.ndarray, np.ndarray]:
    """(clean target, noisy) uint8 pair for a held-out family; deterministic in (image, family, seed).

    ``readout``: the target is the input image itself. ``lowcontrast``: the target is the clean
    image compressed and re-stretched by the same AGC map as the noisy image."""
    _check(clean_u8, family)
    rng = _rng(family, seed)
    if family == "readout":
        return clean_u8.copy(), _readout(clean_u8, rng)
    return _lowcontrast(clean_u8, rng)


def heldout_noisy(clean_u8: np.ndarray, family: str, seed: int | str) -> np.ndarray:
    """The noisy uint8 image of ``heldout_pair`` (same shape as the input)."""
    return heldout_pair(clean_u8, family, seed)[1]
