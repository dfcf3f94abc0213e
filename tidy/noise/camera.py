"""Uncooled microbolometer noise on raw counts: a seeded camera, its fixed pattern constant, its drift evolving.

Raw-count model (per frame at sensor time ``t``; all terms in counts)::

    y = g * (x - x_ref) + x_ref + o + c_col + r_row + v + d(t) + n(t)

* ``g``: per-pixel gain (responsivity) non-uniformity, ``1 + N(0, gain_sigma)`` times a per-column
  gain ``1 + N(0, col_gain_sigma)``. It acts around the reference level ``x_ref`` (the counts at
  ``gain_ref_celsius``, where the factory two-point calibration is exact), so a small gain error
  does not turn into a large offset at high counts; written as ``g * x + o`` it has
  ``(1 - g) * x_ref`` folded into ``o``.
* ``o``: per-pixel offset, ``N(0, offset_sigma)``.
* ``c_col``, ``r_row``: column (readout amplifier) offsets ``N(0, col_offset_sigma)`` and weaker
  row offsets ``N(0, row_offset_sigma)`` - the stripes.
* ``v``: vignetting / housing radiation, ``vignette_counts * (r / r_max)^2`` around a slightly
  off-centre point (additive, counts; negative = darker edges).
* ``d(t)``: offset drift since the last NUC/FFC. Three parts, each a Gauss-Markov process (or a
  random walk) that restarts from 0 at every NUC: one global scalar, one independent process per
  column (column-structured drift: stripes grow while the NUC is off) and ``LOWFREQ_MODES``
  processes weighting smooth random cosine fields (low-frequency spatial drift); plus a linear term
  ``(t - t_nuc) * (drift_rate + drift_rate_col_j)`` with a fixed random per-column rate.
* ``n(t)``: temporal white noise with std ``NETD * dcounts/dT`` at each pixel's own scene
  temperature (:func:`tidy.radiometry.counts_per_kelvin_at_raw`), plus optional temporal row noise
  ``N(0, row_temporal_sigma)`` per row and frame.
* dead pixels (gain 0: stuck at ``x_ref + o``) and hot pixels (offset +300..3000 counts).

The fixed pattern (``g``, ``o``, ``c_col``, ``r_row``, ``v``, defects, the drift's spatial maps)
belongs to a :class:`SimulatedCamera` and is drawn once from its seed: constant across the frames
of a sequence, different between seeds. Only ``d(t)`` and ``n(t)`` change from frame to frame.

Gauss-Markov drift is propagated exactly between frame times:
``z <- z * exp(-dt/tau) + sigma * sqrt(1 - exp(-2 dt/tau)) * N(0, 1)`` (stationary std
``sigma``); a random walk uses ``z <- z + sigma * sqrt(dt) * N(0, 1)`` (``sigma`` in counts per
sqrt(second)).

Example:
    >>> import numpy as np
    >>> from tidy.radiometry import celsius_to_raw
    >>> clean = np.round(celsius_to_raw(np.full((64, 80), 24.0))).astype(np.uint16)
    >>> cam = SimulatedCamera("indoor_severe", 64, 80, seed=0)
    >>> noisy = cam.apply(clean, t_s=0.0)
    >>> noisy.dtype, noisy.shape
    (dtype('uint16'), (64, 80))
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Literal

import numpy as np

from tidy.errors import TidyError
from tidy.radiometry import celsius_to_raw, counts_per_kelvin_at_raw

DriftModel = Literal["gauss_markov", "random_walk"]

LOWFREQ_MODES = 6
"""Number of smooth random cosine fields carrying the low-frequency part of the drift."""


@dataclass(frozen=True)
class NoiseConfig:
    """Parameters of the microbolometer model (counts unless stated otherwise)."""

    netd_mk: float = 50.0
    """Temporal noise-equivalent temperature difference in millikelvin."""
    row_temporal_sigma: float = 0.0
    """Std of a per-row, per-frame temporal offset (counts)."""
    gain_sigma: float = 0.0
    """Std of the relative per-pixel gain error (0.01 = 1 %)."""
    col_gain_sigma: float = 0.0
    """Std of the relative per-column gain error."""
    gain_ref_celsius: float = 25.0
    """Temperature where the gain error vanishes (factory calibration point)."""
    offset_sigma: float = 0.0
    """Std of the per-pixel offset (counts)."""
    col_offset_sigma: float = 0.0
    """Std of the per-column offset (counts)."""
    row_offset_sigma: float = 0.0
    """Std of the per-row offset (counts)."""
    vignette_counts: float = 0.0
    """Additive radial term at the image corners (counts; negative darkens the edges)."""
    dead_fraction: float = 0.0
    """Fraction of dead pixels (stuck at the reference level)."""
    hot_fraction: float = 0.0
    """Fraction of hot pixels (+300..3000 counts)."""
    drift_model: DriftModel = "gauss_markov"
    """'gauss_markov' (sigma = stationary std) or 'random_walk' (sigma in counts/sqrt(s))."""
    drift_tau_s: float = 1800.0
    """Gauss-Markov correlation time in seconds."""
    drift_global: float = 0.0
    """Drift amplitude of the global (whole-frame) offset."""
    drift_column: float = 0.0
    """Drift amplitude of each column's independent offset process."""
    drift_lowfreq: float = 0.0
    """Drift amplitude of the smooth low-frequency spatial field."""
    drift_rate: float = 0.0
    """Linear drift of the global offset (counts per second since the last NUC)."""
    drift_rate_col: float = 0.0
    """Std over columns of a per-column linear drift rate (counts per second)."""
    initial_time_since_nuc_s: float = 0.0
    """Time since the last NUC when the camera's first frame is taken (seconds)."""
    nuc_period_s: float | None = None
    """Automatic NUC/FFC every this many seconds (None: NUC off, only explicit ``nuc()``)."""
    bit_depth: int = 16
    """Output word size: counts are clipped to [0, 2**bit_depth - 1]."""

    def __post_init__(self) -> None:
        if self.drift_model not in ("gauss_markov", "random_walk"):
            raise TidyError(f"noise: drift_model {self.drift_model!r}; choose 'gauss_markov' or 'random_walk'")
        if self.bit_depth not in (8, 10, 12, 14, 16):
            raise TidyError(f"noise: bit_depth {self.bit_depth}; choose 8, 10, 12, 14 or 16")
        if self.drift_tau_s <= 0:
            raise TidyError(f"noise: drift_tau_s must be > 0, got {self.drift_tau_s}")
        if self.nuc_period_s is not None and self.nuc_period_s <= 0:
            raise TidyError(f"noise: nuc_period_s must be > 0 or None, got {self.nuc_period_s}")
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and f.name not in ("gain_ref_celsius", "vignette_counts", "drift_rate"):
                if v < 0:
                    raise TidyError(f"noise: {f.name} must be >= 0, got {v}")
        if self.dead_fraction + self.hot_fraction > 0.5:
            raise TidyError("noise: dead_fraction + hot_fraction must be <= 0.5")

    def scaled(self, factor: float) -> "NoiseConfig":
        """The same camera with every fixed-pattern and drift amplitude multiplied by ``factor``."""
        keys = (
            "row_temporal_sigma", "gain_sigma", "col_gain_sigma", "offset_sigma", "col_offset_sigma",
            "row_offset_sigma", "vignette_counts", "drift_global", "drift_column", "drift_lowfreq",
            "drift_rate", "drift_rate_col",
        )  # fmt: skip
        return dataclasses.replace(self, **{k: getattr(self, k) * factor for k in keys})


NOISE_PRESETS: dict[str, NoiseConfig] = {
    # No noise at all: apply() returns the clean counts (rounded, clipped).
    "clean": NoiseConfig(netd_mk=0.0),
    # A well-behaved camera a minute after its FFC (Lepton-like: FFC every 3 min).
    "mild": NoiseConfig(
        netd_mk=40.0, gain_sigma=0.003, offset_sigma=1.5, col_offset_sigma=1.5, row_offset_sigma=0.4,
        vignette_counts=-8.0, dead_fraction=2e-5, hot_fraction=2e-5,
        drift_tau_s=600.0, drift_global=4.0, drift_column=0.3, drift_lowfreq=1.5,
        initial_time_since_nuc_s=60.0, nuc_period_s=180.0,
    ),  # fmt: skip
    # Outdoor driving: higher scene contrast, FFC every 5 min, moderate stripes.
    "outdoor": NoiseConfig(
        netd_mk=50.0, row_temporal_sigma=0.5, gain_sigma=0.006, col_gain_sigma=0.002, offset_sigma=3.0,
        col_offset_sigma=4.0, row_offset_sigma=1.0, vignette_counts=-20.0, dead_fraction=5e-5,
        hot_fraction=5e-5, drift_tau_s=900.0, drift_global=15.0, drift_column=1.5, drift_lowfreq=6.0,
        drift_rate=0.01, drift_rate_col=0.002, initial_time_since_nuc_s=120.0, nuc_period_s=300.0,
    ),  # fmt: skip
    # Hours with the NUC off indoors: strong column FPN and drift over a low-contrast scene.
    # Calibrated with bench/calibrate_noise.py: after Fieldscale or percentile tone mapping, the
    # wavelet entropy and WDSI of simulated frames (8-bit clean frames with their 1..99 % range
    # mapped to 20..28 C, plus MS2 raw16) fall in the range of the real NUC-less DLS-NUC images.
    # Mapping the full 8-bit range to 20..28 C instead over-stripes low-contrast scenes.
    "indoor_severe": NoiseConfig(
        netd_mk=60.0, row_temporal_sigma=1.0, gain_sigma=0.01, col_gain_sigma=0.004, offset_sigma=4.0,
        col_offset_sigma=14.0, row_offset_sigma=2.5, vignette_counts=-40.0, dead_fraction=1e-4,
        hot_fraction=3e-5, drift_tau_s=3600.0, drift_global=80.0, drift_column=6.0, drift_lowfreq=25.0,
        drift_rate=0.02, drift_rate_col=0.0015, initial_time_since_nuc_s=7200.0, nuc_period_s=None,
    ),  # fmt: skip
}


def get_noise_config(config_or_preset: NoiseConfig | str) -> NoiseConfig:
    """A :class:`NoiseConfig` from itself or a preset name (unknown names list the choices)."""
    if isinstance(config_or_preset, NoiseConfig):
        return config_or_preset
    if isinstance(config_or_preset, str):
        try:
            return NOISE_PRESETS[config_or_preset]
        except KeyError:
            raise TidyError(
                f"noise: unknown preset {config_or_preset!r}; choose one of {sorted(NOISE_PRESETS)}"
            ) from None
    raise TidyError(f"noise: expected a NoiseConfig or preset name, got {type(config_or_preset).__name__}")


# --------------------------------------------------------------------------------------------------
# Drift processes


def drift_step(
    z: np.ndarray, dt: float, sigma: float, model: DriftModel, tau_s: float, rng: np.random.Generator
) -> np.ndarray:
    """Propagate drift states ``z`` (any shape, counts) by ``dt`` seconds (exact discretisation).

    Gauss-Markov: ``z * a + sigma * sqrt(1 - a^2) * N``, ``a = exp(-dt / tau_s)``;
    random walk: ``z + sigma * sqrt(dt) * N``. ``dt = 0`` returns ``z`` unchanged.
    """
    if dt < 0:
        raise TidyError(f"noise: drift cannot run backwards (dt = {dt} s)")
    if dt == 0 or sigma == 0:
        return z
    eps = rng.standard_normal(np.shape(z))
    if model == "gauss_markov":
        a = np.exp(-dt / tau_s)
        return z * a + sigma * np.sqrt(max(0.0, 1.0 - a * a)) * eps
    return z + sigma * np.sqrt(dt) * eps


def drift_std_since_nuc(elapsed_s, sigma: float, model: DriftModel, tau_s: float) -> np.ndarray:
    """Std of a drift state ``elapsed_s`` seconds after a NUC reset it to 0 (analytic).

    Gauss-Markov: ``sigma * sqrt(1 - exp(-2 t / tau))``; random walk: ``sigma * sqrt(t)``.
    """
    t = np.asarray(elapsed_s, dtype=np.float64)
    if model == "gauss_markov":
        return sigma * np.sqrt(1.0 - np.exp(-2.0 * t / tau_s))
    return sigma * np.sqrt(t)


def _lowfreq_fields(h: int, w: int, k: int, rng: np.random.Generator) -> np.ndarray:
    """``k`` smooth random cosine fields [k, H, W] (float32), each of unit std, scaled by 1/sqrt(k)."""
    yy = (np.arange(h, dtype=np.float64)[:, None] + 0.5) / h
    xx = (np.arange(w, dtype=np.float64)[None, :] + 0.5) / w
    out = np.empty((k, h, w), dtype=np.float32)
    for i in range(k):
        f = np.zeros((h, w))
        for _ in range(3):
            u, v = rng.uniform(-1.5, 1.5, size=2)
            f += np.cos(2 * np.pi * (u * xx + v * yy) + rng.uniform(0, 2 * np.pi))
        f -= f.mean()
        s = f.std()
        out[i] = f / (s if s > 1e-12 else 1.0) / np.sqrt(k)
    return out


# --------------------------------------------------------------------------------------------------
# The camera

_CPK_TABLE: np.ndarray | None = None


def _cpk_table() -> np.ndarray:
    """Counts per kelvin for every integer count 0..65535 (A65 constants), float32; built once.

    A table lookup replaces evaluating the log/exp per pixel and per frame; the sensitivity barely
    changes between neighbouring counts.
    """
    global _CPK_TABLE
    if _CPK_TABLE is None:
        cpk = counts_per_kelvin_at_raw(np.arange(65536, dtype=np.float64))
        _CPK_TABLE = np.nan_to_num(cpk, nan=float(np.nanmax(cpk))).astype(np.float32)
    return _CPK_TABLE


class SimulatedCamera:
    """One simulated uncooled camera: a seeded fixed pattern plus drift that evolves with time.

    Args:
        config_or_preset: a :class:`NoiseConfig` or a name in :data:`NOISE_PRESETS`.
        height, width: frame size in pixels.
        seed: seeds the fixed pattern and the temporal noise; equal seeds give equal cameras and,
            for the same sequence of calls, equal frames.

    The camera clock starts at the first :meth:`apply` (or :meth:`nuc`) call; at that moment
    ``config.initial_time_since_nuc_s`` seconds have already passed since the last NUC. Times must
    not decrease between calls (equal times are fine, e.g. for several images of one instant).
    """

    def __init__(self, config_or_preset: NoiseConfig | str, height: int, width: int, seed: int = 0):
        self.config = get_noise_config(config_or_preset)
        if height < 1 or width < 1:
            raise TidyError(f"noise: camera size must be positive, got {height}x{width}")
        self.height, self.width = int(height), int(width)
        self.seed = int(seed)
        c = self.config
        h, w = self.height, self.width
        ss = np.random.SeedSequence(self.seed)
        pattern_rng, self._rng = (np.random.default_rng(s) for s in ss.spawn(2))
        r = pattern_rng
        self.x_ref = float(celsius_to_raw(c.gain_ref_celsius))
        # Fixed pattern (always drawn in the same order so that presets share structure by seed).
        gain = 1.0 + c.gain_sigma * r.standard_normal((h, w))
        gain *= 1.0 + c.col_gain_sigma * r.standard_normal(w)[None, :]
        offset = c.offset_sigma * r.standard_normal((h, w))
        self.col_offset = (c.col_offset_sigma * r.standard_normal(w)).astype(np.float32)
        self.row_offset = (c.row_offset_sigma * r.standard_normal(h)).astype(np.float32)
        cy, cx = (h - 1) / 2 + r.uniform(-0.05, 0.05) * h, (w - 1) / 2 + r.uniform(-0.05, 0.05) * w
        yy, xx = np.mgrid[0:h, 0:w]
        rr = (yy - cy) ** 2 + (xx - cx) ** 2
        self.vignette = (c.vignette_counts * rr / max(rr.max(), 1.0)).astype(np.float32)
        u = r.random((h, w))
        self.dead_mask = u < c.dead_fraction
        self.hot_mask = (u >= c.dead_fraction) & (u < c.dead_fraction + c.hot_fraction)
        gain[self.dead_mask] = 0.0
        offset[self.hot_mask] += r.uniform(300, 3000, size=int(self.hot_mask.sum()))
        self.gain = gain.astype(np.float32)
        self.offset = offset.astype(np.float32)
        self.lowfreq_fields = _lowfreq_fields(h, w, LOWFREQ_MODES, r)
        self.drift_rate_col = (c.drift_rate_col * r.standard_normal(w)).astype(np.float64)
        # Static part of the offset, precomputed: x_ref * (1 - g) + o + c_col + r_row + v.
        self._static = (
            self.x_ref * (1.0 - self.gain) + self.offset + self.col_offset[None, :] + self.row_offset[:, None]
            + self.vignette
        ).astype(np.float32)  # fmt: skip
        # Drift state: global scalar, one per column, one per low-frequency mode.
        self.z_global = np.zeros(())
        self.z_column = np.zeros(w)
        self.z_lowfreq = np.zeros(LOWFREQ_MODES)
        self.t_last: float | None = None
        self.t_nuc: float | None = None

    # -- time ------------------------------------------------------------------------------------
    def _start(self, t_s: float) -> None:
        c = self.config
        self.t_last = t_s
        self.t_nuc = t_s - c.initial_time_since_nuc_s
        if c.nuc_period_s is not None:
            # Put the most recent periodic NUC before t_s.
            self.t_nuc = t_s - (c.initial_time_since_nuc_s % c.nuc_period_s)
        elapsed = t_s - self.t_nuc
        for name, sigma in (("z_global", c.drift_global), ("z_column", c.drift_column), ("z_lowfreq", c.drift_lowfreq)):
            z = getattr(self, name)
            s = drift_std_since_nuc(elapsed, sigma, c.drift_model, c.drift_tau_s)
            setattr(self, name, s * self._rng.standard_normal(np.shape(z)))

    def _reset_drift(self, t_s: float) -> None:
        self.z_global = np.zeros(())
        self.z_column = np.zeros(self.width)
        self.z_lowfreq = np.zeros(LOWFREQ_MODES)
        self.t_nuc = t_s
        self.t_last = t_s

    def _propagate(self, t_s: float) -> None:
        c = self.config
        dt = t_s - self.t_last
        self.z_global = drift_step(self.z_global, dt, c.drift_global, c.drift_model, c.drift_tau_s, self._rng)
        self.z_column = drift_step(self.z_column, dt, c.drift_column, c.drift_model, c.drift_tau_s, self._rng)
        self.z_lowfreq = drift_step(self.z_lowfreq, dt, c.drift_lowfreq, c.drift_model, c.drift_tau_s, self._rng)
        self.t_last = t_s

    def advance(self, t_s: float) -> None:
        """Move the camera clock to ``t_s`` seconds, running periodic NUCs on the way."""
        t_s = float(t_s)
        if self.t_last is None:
            self._start(t_s)
            return
        if t_s < self.t_last:
            raise TidyError(f"noise: camera time went backwards ({t_s} s after {self.t_last} s)")
        p = self.config.nuc_period_s
        if p is not None and t_s - self.t_nuc >= p:
            t_n = self.t_nuc + np.floor((t_s - self.t_nuc) / p) * p
            self._reset_drift(float(t_n))
        self._propagate(t_s)

    def nuc(self, t_s: float) -> None:
        """A NUC / flat-field event at ``t_s``: the drift restarts from zero (the fixed pattern stays)."""
        t_s = float(t_s)
        if self.t_last is not None and t_s < self.t_last:
            raise TidyError(f"noise: NUC at {t_s} s is before the camera's last frame at {self.t_last} s")
        self._reset_drift(t_s)

    # -- frames ----------------------------------------------------------------------------------
    def drift_field(self) -> np.ndarray:
        """The current drift ``d(t)`` in counts, float32 [H, W] (zero before the first frame)."""
        if self.t_last is None:
            return np.zeros((self.height, self.width), dtype=np.float32)
        c = self.config
        el = self.t_last - self.t_nuc
        col = self.z_column + el * self.drift_rate_col
        d = np.tensordot(self.z_lowfreq.astype(np.float32), self.lowfreq_fields, axes=1)
        d += np.float32(float(self.z_global) + el * c.drift_rate)
        d += col.astype(np.float32)[None, :]
        return d

    def temporal_std(self, clean_raw: np.ndarray) -> np.ndarray:
        """Per-pixel temporal noise std in counts from NETD at each pixel's scene level, float32 [H, W]."""
        if self.config.netd_mk == 0:
            return np.zeros(np.shape(clean_raw), dtype=np.float32)
        idx = np.clip(np.rint(np.asarray(clean_raw, dtype=np.float32)), 0, 65535).astype(np.intp)
        return (np.float32(self.config.netd_mk * 1e-3) * _cpk_table()[idx]).astype(np.float32, copy=False)

    def apply(self, clean_raw: np.ndarray, t_s: float) -> np.ndarray:
        """Noisy raw counts at sensor time ``t_s`` (seconds) from clean counts.

        Args:
            clean_raw: [H, W] clean radiometric counts (uint16 or float), the camera's size.
            t_s: sensor time in seconds; must not decrease between calls.

        Returns:
            uint16 [H, W], rounded and clipped to ``[0, 2**bit_depth - 1]``.
        """
        x = np.asarray(clean_raw)
        if x.shape != (self.height, self.width):
            raise TidyError(f"noise: image shape {x.shape} does not match the camera's {(self.height, self.width)}")
        self.advance(t_s)
        c = self.config
        xf = x.astype(np.float32)
        y = self.gain * xf + self._static + self.drift_field()
        if c.netd_mk > 0:
            y += self.temporal_std(xf) * self._rng.standard_normal(x.shape, dtype=np.float32)
        if c.row_temporal_sigma > 0:
            y += (c.row_temporal_sigma * self._rng.standard_normal(self.height, dtype=np.float32))[:, None]
        hi = float(2**c.bit_depth - 1)
        return np.clip(np.rint(y), 0.0, hi).astype(np.uint16)
