"""An independent uncooled-microbolometer noise family, written apart from the training families on purpose.

Evidence rule: the denoiser was trained on :class:`tidy.noise.camera.SimulatedCamera`, so a claim
about it needs test data from a noise family that was *not* written from that generator. This
module was written from general knowledge of microbolometer fixed-pattern noise (FPN), without
reading the training generator beyond its public interface, and it uses its own pattern
statistics, drift law, temporal noise and random streams. Keep it that way: do not "align" it with
the training generator (an import-linter contract in ``pyproject.toml`` forbids importing it).

The model (all strengths in raw counts of the uint16 frame; the defaults suit clean indoor frames
of a few thousand counts with a few hundred counts of scene contrast). One frame at time ``t``
(seconds on the camera clock, power-on at ``t = 0``)::

    noisy = clip(round(ref + G * (clean - ref) + s(t) * O + b(t) + row(t) + col(t) + w(t)))

with defect pixels then overwritten, where

* ``O`` is the static offset pattern (spatial mean exactly 0), the sum of

  - column amplifier offsets: a 1/f^alpha spectrum across columns (``col_spectrum_exponent``)
    mixed with a white column-to-column part (``col_white_share``), scaled to ``col_offset_std``,
    plus a few clusters of 1-``col_cluster_max_width`` adjacent bright or dark columns
    (``col_cluster_rate`` per 640 columns, amplitude up to ``col_cluster_amp``);
  - static row offsets (white, ``row_offset_std``);
  - per-pixel offsets (white, ``pixel_offset_std``);
  - low-frequency shading: a radial bowl ``shading_radial_counts * (r / r_corner)^2`` (positive:
    edges read warm, as from a warm housing) plus a random field of low-order 2-D cosine modes
    (``shading_lowfreq_std``, orders up to ``shading_modes``).

* ``G`` is the gain map: ``1 + pixel_gain_std * N + col_gain_std * N_col - vignette_gain * (r /
  r_corner)^2``, applied around the level ``gain_ref_counts`` (where the NUC was taken), so gain
  errors show up as contrast errors, not as a constant offset.

* Drift is driven by the focal-plane temperature ``T(t)``, relative to its value at the last NUC::

      T(t)  = interp(t, fpa_knots_s, fpa_knots_k) + fpa_sine_amp_k * sin(2 pi t / fpa_sine_period_s + fpa_sine_phase_rad)
      d(t)  = T(t) - T(t_nuc(t))        t_nuc(t) = the latest of 0 and the nuc_times_s <= t
      b(t)  = drift_global_counts_per_k * d(t)              (global offset)
      s(t)  = max(0, 1 + drift_pattern_per_k * d(t))        (the offset pattern grows with d)

  ``interp`` is piecewise linear between the knots and constant outside them (a warm-up ramp that
  levels off), so the law is deterministic and closed-form, not a Gauss-Markov process.
  :meth:`IndependentCamera.fpa_delta_k`, :meth:`~IndependentCamera.global_offset` and
  :meth:`~IndependentCamera.pattern_scale` evaluate it.

* A NUC (flat-field correction) at each of ``nuc_times_s`` re-references the drift (``d`` jumps
  back to 0) and re-draws part of the offset pattern: each of the column field, row offsets,
  pixel offsets and low-frequency field becomes ``sqrt(1 - nuc_redraw) * old + sqrt(nuc_redraw) *
  fresh`` (same variance, correlation ``sqrt(1 - nuc_redraw)`` with the old one). Column
  clusters, radial shading, gains and defects are hardware and survive NUCs. The re-draws come
  from their own random stream, so they depend on the seed and the NUC's index only.

* Temporal noise, redrawn every frame: white per-pixel noise (``temporal_std``; exact Gaussian
  quantiles at 2^16 levels via a lookup table, cheaper than drawing normals per pixel),
  white per-row flicker (``row_flicker_std``), and 1/f flicker, global (``flicker_global_std``)
  and per column (``flicker_col_std``): each a sum of ``flicker_poles`` equal-variance first-order
  processes with time constants log-spaced in ``[flicker_tau_min_s, flicker_tau_max_s]`` (which has a
  1/f spectrum between the corners), advanced exactly over the real time step between calls.

* Defects: a ``defect_fraction`` of the pixels, in clusters grown by random 8-neighbour steps
  (geometric sizes, mean ``defect_cluster_mean``); a ``hot_share`` of the clusters are hot (scene
  plus all noise plus ``hot_offset_counts * U(0.5, 1.5)``), the rest dead (a constant
  ``dead_level_counts * U(0.8, 1.2)``, no response and no noise).

Everything is deterministic in ``seed`` and the sequence of ``apply`` times (which must not
decrease). Pure numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tidy.errors import TidyError

_SEED_TAG = 0x1DE9  # mixed into every seed so this family's streams differ from anything else's


@dataclass(frozen=True)
class IndepCameraConfig:
    """Strengths and laws of :class:`IndependentCamera` (raw counts unless stated; see the module docstring)."""

    # -- static offset pattern -------------------------------------------------------------------
    col_offset_std: float = 20.0
    """Std of the column amplifier offsets (1/f + white part, clusters not counted), counts."""
    col_spectrum_exponent: float = 1.0
    """alpha of the 1/f^alpha power spectrum of the column offsets across columns."""
    col_white_share: float = 0.25
    """Share of the column offset variance that is white (column-to-column independent)."""
    col_cluster_rate: float = 4.0
    """Mean number of bright/dark column clusters per 640 columns (Poisson)."""
    col_cluster_max_width: int = 4
    """Widest cluster, columns (widths uniform in 1..max)."""
    col_cluster_amp: float = 60.0
    """Largest cluster offset, counts (each cluster: random sign times U(0.5, 1) times this)."""
    row_offset_std: float = 3.0
    """Std of the static row offsets, counts."""
    pixel_offset_std: float = 6.0
    """Std of the static white per-pixel offsets, counts."""
    shading_radial_counts: float = 35.0
    """Radial offset bowl, counts at the image corners relative to the centre (before zero-meaning)."""
    shading_lowfreq_std: float = 8.0
    """Std of the random low-order cosine offset field, counts."""
    shading_modes: int = 3
    """Highest cosine order (per axis) of the low-frequency field."""
    # -- gain ------------------------------------------------------------------------------------
    pixel_gain_std: float = 0.015
    """Std of the per-pixel relative gain."""
    col_gain_std: float = 0.01
    """Std of the per-column relative gain."""
    vignette_gain: float = 0.04
    """Relative gain loss at the image corners ((r / r_corner)^2 law)."""
    gain_ref_counts: float = 3000.0
    """Level the gain errors act around (the NUC reference flux), counts."""
    # -- defects ---------------------------------------------------------------------------------
    defect_fraction: float = 3e-4
    """Fraction of defective pixels (approximate: clusters are drawn until it is reached)."""
    defect_cluster_mean: float = 3.0
    """Mean defect cluster size, pixels (geometric)."""
    hot_share: float = 0.5
    """Fraction of the defect clusters that are hot (the rest are dead)."""
    dead_level_counts: float = 600.0
    """Dead pixels read a constant dead_level_counts * U(0.8, 1.2)."""
    hot_offset_counts: float = 900.0
    """Hot pixels read the scene plus noise plus hot_offset_counts * U(0.5, 1.5)."""
    # -- temporal noise --------------------------------------------------------------------------
    temporal_std: float = 6.0
    """Std of the white per-pixel temporal noise, counts."""
    row_flicker_std: float = 2.0
    """Std of the white per-frame row offsets, counts."""
    flicker_global_std: float = 2.0
    """Std of the frame-wide 1/f flicker, counts."""
    flicker_col_std: float = 1.5
    """Std of the per-column 1/f flicker, counts."""
    flicker_tau_min_s: float = 0.05
    """Shortest time constant of the 1/f synthesis, seconds."""
    flicker_tau_max_s: float = 30.0
    """Longest time constant of the 1/f synthesis, seconds."""
    flicker_poles: int = 6
    """Number of first-order processes summed for 1/f flicker."""
    # -- drift -----------------------------------------------------------------------------------
    fpa_knots_s: tuple[float, ...] = (0.0, 2.0, 6.0, 12.0)
    """Times of the focal-plane temperature ramp knots, seconds (increasing)."""
    fpa_knots_k: tuple[float, ...] = (0.0, 0.7, 1.0, 1.1)
    """Focal-plane temperature at the knots, kelvin (relative); constant outside the knots."""
    fpa_sine_amp_k: float = 0.12
    """Amplitude of the slow focal-plane temperature sinusoid, kelvin."""
    fpa_sine_period_s: float = 5.0
    """Period of the sinusoid, seconds."""
    fpa_sine_phase_rad: float = 0.0
    """Phase of the sinusoid at t = 0, radians."""
    drift_global_counts_per_k: float = 40.0
    """Global offset per kelvin of focal-plane drift since the last NUC, counts/K."""
    drift_pattern_per_k: float = 0.25
    """Relative growth of the offset pattern per kelvin of drift since the last NUC, 1/K."""
    # -- NUC -------------------------------------------------------------------------------------
    nuc_times_s: tuple[float, ...] = ()
    """Camera-clock times of flat-field corrections (NUC jumps), seconds, non-decreasing."""
    nuc_redraw: float = 0.6
    """Variance share of the offset pattern re-drawn at a NUC (0: none, 1: all of it)."""
    # -- output ----------------------------------------------------------------------------------
    adc_max_counts: int = 65535
    """Output clip level (uint16 range by default; 16383 mimics a 14-bit ADC)."""

    def __post_init__(self) -> None:
        nonneg = ("col_offset_std", "col_cluster_rate", "col_cluster_amp", "row_offset_std", "pixel_offset_std",
                  "shading_lowfreq_std", "pixel_gain_std", "col_gain_std", "defect_fraction", "temporal_std",
                  "row_flicker_std", "flicker_global_std", "flicker_col_std")  # fmt: skip
        for name in nonneg:
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise TidyError(f"indep camera: {name} must be a finite number >= 0, got {v!r}")
        for name in ("col_white_share", "hot_share", "nuc_redraw"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise TidyError(f"indep camera: {name} must be in [0, 1], got {v!r}")
        if self.col_cluster_max_width < 1 or self.shading_modes < 1 or self.flicker_poles < 1:
            raise TidyError("indep camera: col_cluster_max_width, shading_modes and flicker_poles must be >= 1")
        if self.defect_cluster_mean < 1:
            raise TidyError(f"indep camera: defect_cluster_mean must be >= 1, got {self.defect_cluster_mean}")
        if not 0 < self.flicker_tau_min_s <= self.flicker_tau_max_s:
            raise TidyError("indep camera: need 0 < flicker_tau_min_s <= flicker_tau_max_s")
        if not self.fpa_sine_period_s > 0:
            raise TidyError(f"indep camera: fpa_sine_period_s must be > 0, got {self.fpa_sine_period_s}")
        ks, kk = tuple(self.fpa_knots_s), tuple(self.fpa_knots_k)
        if len(ks) < 1 or len(ks) != len(kk) or any(b <= a for a, b in zip(ks, ks[1:])):
            raise TidyError("indep camera: fpa_knots_s must be increasing and as long as fpa_knots_k (>= 1 knot)")
        nt = tuple(self.nuc_times_s)
        if any(not math.isfinite(t) for t in nt) or any(b < a for a, b in zip(nt, nt[1:])):
            raise TidyError(f"indep camera: nuc_times_s must be finite and non-decreasing, got {nt}")
        if not 1 <= int(self.adc_max_counts) <= 65535:
            raise TidyError(f"indep camera: adc_max_counts must be in [1, 65535], got {self.adc_max_counts}")


INDEP_PRESETS: dict[str, IndepCameraConfig] = {
    "indep_v1": IndepCameraConfig(),
    "indep_v1_nuc": IndepCameraConfig(nuc_times_s=(4.0, 8.0)),
}
"""Named configurations (``SyntheticSequence(noise=...)`` accepts these keys)."""


def _unit(x: np.ndarray) -> np.ndarray:
    """``x`` with mean 0 and std 1 (zeros if it is constant)."""
    x = x - x.mean()
    s = float(x.std())
    return x / s if s > 0 else np.zeros_like(x)


# Gaussian quantiles at 2^16 equally likely levels: a 16-bit uniform index gives an exact (quantised)
# standard normal sample, cheaper for a full frame than numpy's normal generator.
_NORMAL_LUT: np.ndarray | None = None


def _normal_lut() -> np.ndarray:
    global _NORMAL_LUT
    if _NORMAL_LUT is None:
        from scipy.special import ndtri

        lut = ndtri((np.arange(65536, dtype=np.float64) + 0.5) / 65536.0)
        _NORMAL_LUT = (lut - lut.mean()).astype(np.float32)
    return _NORMAL_LUT


class IndependentCamera:
    """A simulated microbolometer of the independent family (see the module docstring).

    Args:
        height, width: frame size.
        seed: seeds the fixed pattern, the NUC re-draws and the temporal noise (separate streams).
        config: an :class:`IndepCameraConfig` or a key of :data:`INDEP_PRESETS`.
    """

    def __init__(self, height: int, width: int, seed: int = 0, config: IndepCameraConfig | str = IndepCameraConfig()):
        if isinstance(config, str):
            if config not in INDEP_PRESETS:
                raise TidyError(f"indep camera: unknown preset {config!r}; choose one of {sorted(INDEP_PRESETS)}")
            config = INDEP_PRESETS[config]
        if not isinstance(config, IndepCameraConfig):
            raise TidyError(f"indep camera: config must be an IndepCameraConfig, got {type(config).__name__}")
        self.height, self.width = h, w = int(height), int(width)
        if h < 2 or w < 2:
            raise TidyError(f"indep camera: frame size {w}x{h} is too small")
        self.config = c = config
        self.seed = int(seed)
        ss_static, ss_nuc, ss_temporal = np.random.SeedSequence([self.seed, _SEED_TAG]).spawn(3)
        rs = np.random.default_rng(ss_static)
        self._rng_nuc = np.random.default_rng(ss_nuc)
        self._rng_t = np.random.default_rng(ss_temporal)

        yy = (np.arange(h, dtype=np.float64) - (h - 1) / 2.0)[:, None]
        xx = (np.arange(w, dtype=np.float64) - (w - 1) / 2.0)[None, :]
        r2 = (yy**2 + xx**2) / ((h - 1) ** 2 / 4.0 + (w - 1) ** 2 / 4.0)  # (r / r_corner)^2, 1 at the corners

        # static offset components (the re-drawable ones are kept apart for NUCs)
        self._col_field = self._draw_col_field(rs)
        self._row_off = self._draw_row(rs)
        self._pix_off = self._draw_pix(rs)
        self._low_off = self._draw_low(rs)
        self._clusters = self._draw_clusters(rs)
        radial = c.shading_radial_counts * r2
        self._radial = (radial - radial.mean()).astype(np.float32)

        # gain
        gain = 1.0 - c.vignette_gain * r2
        if c.pixel_gain_std > 0:
            gain = gain + c.pixel_gain_std * rs.standard_normal((h, w))
        if c.col_gain_std > 0:
            gain = gain + c.col_gain_std * rs.standard_normal(w)[None, :]
        self.gain = np.ascontiguousarray(np.broadcast_to(gain, (h, w)), dtype=np.float32)
        self._has_gain = bool(np.any(self.gain != 1.0))
        self._gain_bias = (c.gain_ref_counts * (1.0 - self.gain)).astype(np.float32)

        # defects
        self.dead_mask, self.hot_mask = self._draw_defects(rs)
        self._dead_idx = np.flatnonzero(self.dead_mask)
        self._hot_idx = np.flatnonzero(self.hot_mask)
        self._dead_val = (c.dead_level_counts * rs.uniform(0.8, 1.2, len(self._dead_idx))).astype(np.float32)
        self._hot_val = (c.hot_offset_counts * rs.uniform(0.5, 1.5, len(self._hot_idx))).astype(np.float32)

        # 1/f flicker state
        k = c.flicker_poles
        self._tau = np.geomspace(c.flicker_tau_min_s, c.flicker_tau_max_s, k) if k > 1 else np.array([c.flicker_tau_min_s])
        self._glob_state: np.ndarray | None = None
        self._col_state: np.ndarray | None = None

        self._nuc_done = 0
        self._t_last: float | None = None
        self._lut = _normal_lut()
        self._buf = np.empty((h, w), np.float32)
        self._rebuild_offsets()

    # -- pattern draws -----------------------------------------------------------------------------
    def _draw_col_field(self, rng: np.random.Generator) -> np.ndarray:
        c, w = self.config, self.width
        f = np.fft.rfftfreq(w)
        amp = np.zeros_like(f)
        amp[1:] = f[1:] ** (-c.col_spectrum_exponent / 2.0)
        pink = _unit(np.fft.irfft(np.fft.rfft(rng.standard_normal(w)) * amp, n=w))
        white = _unit(rng.standard_normal(w))
        field = math.sqrt(1.0 - c.col_white_share) * pink + math.sqrt(c.col_white_share) * white
        return c.col_offset_std * _unit(field)

    def _draw_row(self, rng: np.random.Generator) -> np.ndarray:
        return self.config.row_offset_std * _unit(rng.standard_normal(self.height))

    def _draw_pix(self, rng: np.random.Generator) -> np.ndarray:
        p = rng.standard_normal((self.height, self.width), dtype=np.float32)
        p -= p.mean()
        p *= np.float32(self.config.pixel_offset_std)
        return p

    def _draw_low(self, rng: np.random.Generator) -> np.ndarray:
        c, h, w = self.config, self.height, self.width
        m = c.shading_modes
        ky, kx = np.meshgrid(np.arange(m + 1), np.arange(m + 1), indexing="ij")
        coef = rng.standard_normal((m + 1, m + 1)) / np.sqrt(1.0 + kx**2 + ky**2)
        coef[0, 0] = 0.0
        cy = np.cos(np.pi * np.arange(m + 1)[None, :] * (np.arange(h)[:, None] + 0.5) / h)  # [h, m+1]
        cx = np.cos(np.pi * np.arange(m + 1)[:, None] * (np.arange(w)[None, :] + 0.5) / w)  # [m+1, w]
        return (c.shading_lowfreq_std * _unit(cy @ coef @ cx)).astype(np.float32)

    def _draw_clusters(self, rng: np.random.Generator) -> np.ndarray:
        c, w = self.config, self.width
        out = np.zeros(w)
        for _ in range(int(rng.poisson(c.col_cluster_rate * w / 640.0))):
            width = int(rng.integers(1, c.col_cluster_max_width + 1))
            x0 = int(rng.integers(0, max(1, w - width + 1)))
            out[x0:x0 + width] += rng.choice((-1.0, 1.0)) * rng.uniform(0.5, 1.0) * c.col_cluster_amp
        return out - out.mean()

    def _draw_defects(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        c, h, w = self.config, self.height, self.width
        dead = np.zeros((h, w), bool)
        hot = np.zeros((h, w), bool)
        target = int(round(c.defect_fraction * h * w))
        steps = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)])
        n = 0
        while n < target:
            size = min(int(rng.geometric(1.0 / c.defect_cluster_mean)), target - n)
            pts = [(int(rng.integers(0, h)), int(rng.integers(0, w)))]
            for _ in range(4 * size):  # grow by random 8-neighbour steps from a random member
                if len(pts) >= size:
                    break
                y, x = pts[int(rng.integers(0, len(pts)))]
                dy, dx = steps[int(rng.integers(0, 8))]
                q = (min(max(y + int(dy), 0), h - 1), min(max(x + int(dx), 0), w - 1))
                if q not in pts:
                    pts.append(q)
            ys, xs = np.array(pts).T
            (hot if rng.random() < c.hot_share else dead)[ys, xs] = True
            n = int(dead.sum() + hot.sum())
        dead &= ~hot
        return dead, hot

    def _rebuild_offsets(self) -> None:
        o = (self._col_field + self._clusters)[None, :] + self._row_off[:, None] + self._radial
        o = o + self._pix_off + self._low_off
        self._offsets = (o - o.mean()).astype(np.float32)

    # -- the drift law -----------------------------------------------------------------------------
    def fpa_delta_k(self, t_s) -> np.ndarray | float:
        """Focal-plane temperature ``T(t)`` (kelvin, relative): ramp through the knots + sinusoid."""
        c = self.config
        t = np.asarray(t_s, dtype=np.float64)
        v = np.interp(t, c.fpa_knots_s, c.fpa_knots_k)
        v = v + c.fpa_sine_amp_k * np.sin(2.0 * np.pi * t / c.fpa_sine_period_s + c.fpa_sine_phase_rad)
        return float(v) if v.ndim == 0 else v

    def nuc_reference_s(self, t_s: float) -> float:
        """``t_nuc(t)``: the latest of 0 and the configured NUC times not after ``t_s``."""
        past = [x for x in self.config.nuc_times_s if x <= t_s]
        return max([0.0, *past])

    def drift_k(self, t_s: float) -> float:
        """``d(t) = T(t) - T(t_nuc(t))``: focal-plane drift since the last NUC, kelvin."""
        return float(self.fpa_delta_k(t_s)) - float(self.fpa_delta_k(self.nuc_reference_s(t_s)))

    def global_offset(self, t_s: float) -> float:
        """``b(t)``: the global drift offset at ``t_s``, counts."""
        return self.config.drift_global_counts_per_k * self.drift_k(t_s)

    def pattern_scale(self, t_s: float) -> float:
        """``s(t)``: the factor on the offset pattern at ``t_s``."""
        return max(0.0, 1.0 + self.config.drift_pattern_per_k * self.drift_k(t_s))

    @property
    def offset_pattern(self) -> np.ndarray:
        """The current static offset pattern ``O`` [H, W] float32 (mean 0, before ``s(t)``)."""
        return self._offsets.copy()

    @property
    def column_offsets(self) -> np.ndarray:
        """The current column part of ``O`` (1/f field + clusters) [W]."""
        return self._col_field + self._clusters

    @property
    def nucs_done(self) -> int:
        """How many NUCs have been applied so far."""
        return self._nuc_done

    # -- NUC and temporal ----------------------------------------------------------------------------
    def _nuc(self) -> None:
        r = self.config.nuc_redraw
        a, b = math.sqrt(1.0 - r), math.sqrt(r)
        rng = self._rng_nuc
        self._col_field = a * self._col_field + b * self._draw_col_field(rng)
        self._row_off = a * self._row_off + b * self._draw_row(rng)
        self._pix_off = a * self._pix_off + b * self._draw_pix(rng)
        self._low_off = a * self._low_off + b * self._draw_low(rng)
        self._rebuild_offsets()
        self._nuc_done += 1

    def _flicker(self, dt: float | None) -> tuple[float, np.ndarray | None]:
        c = self.config
        k = len(self._tau)
        rng = self._rng_t
        sg = c.flicker_global_std / math.sqrt(k)
        sc = c.flicker_col_std / math.sqrt(k)
        if dt is None:  # stationary start
            self._glob_state = sg * rng.standard_normal(k)
            self._col_state = sc * rng.standard_normal((k, self.width))
        elif dt > 0:
            a = np.exp(-dt / self._tau)
            q = np.sqrt(1.0 - a * a)
            self._glob_state = a * self._glob_state + q * sg * rng.standard_normal(k)
            self._col_state = a[:, None] * self._col_state + (q * sc)[:, None] * rng.standard_normal((k, self.width))
        glob = float(self._glob_state.sum()) if c.flicker_global_std > 0 else 0.0
        col = self._col_state.sum(axis=0) if c.flicker_col_std > 0 else None
        return glob, col

    # -- the frame -----------------------------------------------------------------------------------
    def apply(self, clean_raw: np.ndarray, t_s: float) -> np.ndarray:
        """The noisy uint16 [H, W] frame of the clean raw uint16 [H, W] frame ``clean_raw`` at time ``t_s``."""
        h, w, c = self.height, self.width, self.config
        if not isinstance(clean_raw, np.ndarray) or clean_raw.dtype != np.uint16 or clean_raw.shape != (h, w):
            got = f"{clean_raw.dtype} {clean_raw.shape}" if isinstance(clean_raw, np.ndarray) else type(clean_raw).__name__
            raise TidyError(f"indep camera: apply() needs a uint16 [{h}, {w}] frame, got {got}")
        t = float(t_s)
        if not math.isfinite(t):
            raise TidyError(f"indep camera: time must be finite, got {t_s!r}")
        if self._t_last is not None and t < self._t_last:
            raise TidyError(f"indep camera: time went backwards ({t:g} s after {self._t_last:g} s)")
        nt = c.nuc_times_s
        while self._nuc_done < len(nt) and nt[self._nuc_done] <= t:
            self._nuc()
        dt = None if self._t_last is None else t - self._t_last
        self._t_last = t

        glob, colf = self._flicker(dt)
        col = None if colf is None else colf.astype(np.float32)
        row = (c.row_flicker_std * self._rng_t.standard_normal(h)).astype(np.float32) if c.row_flicker_std > 0 else None

        x = clean_raw.astype(np.float32)
        if self._has_gain:
            x *= self.gain
            x += self._gain_bias
        buf = self._buf
        s = self.pattern_scale(t)
        if s != 0.0:
            np.multiply(self._offsets, np.float32(s), out=buf)
            x += buf
        x += np.float32(self.global_offset(t) + glob)
        if row is not None:
            x += row[:, None]
        if col is not None:
            x += col[None, :]
        if c.temporal_std > 0:
            idx = np.frombuffer(self._rng_t.bytes(2 * h * w), dtype=np.uint16).reshape(h, w)
            np.take(self._lut, idx, out=buf)
            buf *= np.float32(c.temporal_std)
            x += buf
        xf = x.reshape(-1)
        if len(self._hot_idx):
            xf[self._hot_idx] += self._hot_val
        if len(self._dead_idx):
            xf[self._dead_idx] = self._dead_val
        np.clip(x, 0.0, float(c.adc_max_counts), out=x)
        np.rint(x, out=x)
        return x.astype(np.uint16)
