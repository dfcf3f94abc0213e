"""Thermal tone mapping: 14/16-bit raw counts (or any 2-D numeric image) -> uint8 [H, W].

* :func:`minmax`: the image's own min..max to 0..255.
* :func:`percentile`: the ``lo``..``hi`` percentiles to 0..255, values outside clipped.
* :func:`fixed_range`: a fixed count (or temperature-in-counts) window ``lo``..``hi``.
* :func:`fieldscale`: Fieldscale (Gil, Jeon, Kim, RA-L 2024): an 8x8 grid of patch minima and
  maxima, local-extrema suppression against the 5x5 neighbourhood (a grid maximum that exceeds
  its neighbours' mean by more than ``max_diff`` is pulled down to mean + ``max_diff``, minima
  likewise with ``min_diff``), 7 iterations of message passing (each cell takes the mean of its
  3x3 neighbourhood; the min field keeps ``min(mean, self)``, the max field ``max(mean, self)``),
  bilinear upsampling of both grids to full size, per-pixel rescaling between the two fields,
  gamma 1.5 and CLAHE (clip 2.0, 8x8 tiles).
* :class:`FieldscaleVideo`: the same with the fields smoothed over time
  (``0.1 * new + 0.9 * previous``) and CLAHE off, as upstream's video mode.

Monotonicity: the global maps are non-decreasing in the input. Fieldscale is locally adaptive:
it is increasing in the input wherever its two fields are constant, but across patch borders a
brighter pixel can come out a couple of levels darker than a dimmer one elsewhere (a ramp shows
small steps back before CLAHE), by design.

Flat inputs: where the range is zero (a flat image, or a flat neighbourhood for Fieldscale) the
denominator is floored at ``1e-6`` counts, so every pixel equal to the lower bound maps to 0 -
a flat image becomes all zeros, never NaN, and no warning is raised.

Differences from the upstream Python code, on purpose: (1) upstream applies its min-suppression
to the *max* grid (the min grid is never suppressed); here the max grid gets the max-suppression
and the min grid the min-suppression, as the paper describes. (2) Suppression is evaluated for all
cells at once from the unsuppressed grid (upstream updates cells in place in raster order, so the
result depends on the scan order). (3) The grid covers every pixel (the last patch row/column takes
the remainder when H or W is not a multiple of 8; upstream ignores those pixels). (4) In video mode
the 8x8 grids are smoothed instead of the full-size fields - identical, since bilinear upsampling
is linear. (5) Values are rounded, not truncated, to uint8.

Example:
    >>> import numpy as np
    >>> raw = (3000 + 400 * np.random.default_rng(0).random((512, 640))).astype(np.uint16)
    >>> fieldscale(raw).dtype, percentile(raw).shape
    (dtype('uint8'), (512, 640))
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from tidy.errors import TidyError

_EPS = 1e-6

ToneMap = Callable[[np.ndarray], np.ndarray]


def _as_float(raw: np.ndarray, name: str) -> np.ndarray:
    x = np.asarray(raw)
    if x.ndim != 2:
        raise TidyError(f"tonemap.{name}: expected a 2-D [H, W] image, got shape {x.shape}")
    if x.size == 0:
        raise TidyError(f"tonemap.{name}: empty image")
    if not (np.issubdtype(x.dtype, np.integer) or np.issubdtype(x.dtype, np.floating) or x.dtype == np.bool_):
        raise TidyError(f"tonemap.{name}: expected a numeric image, got dtype {x.dtype}")
    xf = x.astype(np.float32, copy=False) if x.dtype != np.float64 else x
    if np.issubdtype(x.dtype, np.floating) and not np.isfinite(xf).all():
        raise TidyError(f"tonemap.{name}: image contains NaN or infinite values")
    return xf


def _to_u8(x: np.ndarray, lo, hi) -> np.ndarray:
    """Map [lo, hi] (scalars or arrays) linearly to 0..255, clip, round; zero range -> 0."""
    rng = np.maximum(np.asarray(hi, dtype=np.float32) - np.asarray(lo, dtype=np.float32), np.float32(_EPS))
    y = (x - np.asarray(lo, dtype=x.dtype)) * (np.float32(255.0) / rng)
    return np.clip(np.rint(y), 0, 255).astype(np.uint8)


def minmax(raw: np.ndarray) -> np.ndarray:
    """Global min..max -> 0..255 (uint8 [H, W]); a flat image gives all zeros."""
    x = _as_float(raw, "minmax")
    return _to_u8(x, x.min(), x.max())


def _percentiles(x: np.ndarray, q: tuple[float, float], raw: np.ndarray) -> tuple[float, float]:
    """``np.percentile(x, q)`` (linear interpolation); via a histogram for 8/16-bit integers."""
    if raw.dtype in (np.uint8, np.uint16):
        counts = np.bincount(raw.ravel(), minlength=1)
        cum = np.cumsum(counts)
        out = []
        for p in q:
            r = p / 100.0 * (raw.size - 1)
            k = int(np.floor(r))
            lo = float(np.searchsorted(cum, k + 1))  # the k-th smallest value (0-based)
            hi = float(np.searchsorted(cum, min(k + 2, raw.size)))
            out.append(lo + (r - k) * (hi - lo))
        return out[0], out[1]
    a, b = np.percentile(x, q)
    return float(a), float(b)


def percentile(raw: np.ndarray, lo: float = 1.0, hi: float = 99.0) -> np.ndarray:
    """The ``lo``-th..``hi``-th percentiles -> 0..255, clipped outside (uint8 [H, W])."""
    if not 0.0 <= lo < hi <= 100.0:
        raise TidyError(f"tonemap.percentile: need 0 <= lo < hi <= 100, got lo={lo}, hi={hi}")
    x = _as_float(raw, "percentile")
    a, b = _percentiles(x, (lo, hi), np.asarray(raw))
    return _to_u8(x, a, b)


def fixed_range(raw: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """A fixed window ``lo``..``hi`` (same units as ``raw``) -> 0..255, clipped (uint8 [H, W])."""
    if not hi > lo:
        raise TidyError(f"tonemap.fixed_range: need hi > lo, got lo={lo}, hi={hi}")
    return _to_u8(_as_float(raw, "fixed_range"), lo, hi)


# ------------------------------------------------------------------------------------ Fieldscale


def _grid_edges(n: int, cells: int) -> np.ndarray:
    step = n // cells
    if step < 1:
        raise TidyError(f"tonemap.fieldscale: image side {n} is smaller than the {cells}-cell grid")
    return np.arange(cells) * step


def grid_min_max(x: np.ndarray, grid: tuple[int, int] = (8, 8)) -> tuple[np.ndarray, np.ndarray]:
    """Patch minima and maxima on a ``grid`` of patches, float64 ``[gh, gw]`` each.

    Patches are ``H // gh`` by ``W // gw``; the last row/column of patches takes the remainder.
    """
    gh, gw = grid
    h, w = x.shape
    ry, rx = _grid_edges(h, gh), _grid_edges(w, gw)
    if h % gh == 0 and w % gw == 0:  # the common case (640x512): a reshape, cheaper than reduceat
        v = x.reshape(gh, h // gh, gw, w // gw)
        return v.min(axis=(1, 3)).astype(np.float64), v.max(axis=(1, 3)).astype(np.float64)
    mn = np.minimum.reduceat(np.minimum.reduceat(x, ry, axis=0), rx, axis=1)
    mx = np.maximum.reduceat(np.maximum.reduceat(x, ry, axis=0), rx, axis=1)
    return mn.astype(np.float64), mx.astype(np.float64)


def _box3_mean(g: np.ndarray) -> np.ndarray:
    """Mean over each cell's 3x3 neighbourhood (itself included), truncated at the border."""

    def box3(a: np.ndarray) -> np.ndarray:
        p = np.pad(a, 1)
        r = p[:-2] + p[1:-1] + p[2:]
        return r[:, :-2] + r[:, 1:-1] + r[:, 2:]

    return box3(g) / box3(np.ones_like(g))


def _windows(g: np.ndarray, radius: int) -> np.ndarray:
    """[gh, gw, k, k] neighbourhoods of every cell, NaN outside the grid."""
    k = 2 * radius + 1
    p = np.pad(g, radius, mode="constant", constant_values=np.nan)
    return np.lib.stride_tricks.sliding_window_view(p, (k, k))


def suppress_local_extrema(g: np.ndarray, threshold: float, extrema: str, radius: int = 2) -> np.ndarray:
    """Local-extrema suppression on a grid (simultaneous for all cells).

    A cell that is the maximum (``extrema="max"``) of its ``(2r+1)^2`` neighbourhood and exceeds
    its neighbours' mean (itself excluded) by more than ``threshold`` is set to mean + threshold;
    minima (``"min"``) symmetrically. ``threshold <= 0`` or ``radius <= 0`` disables it.
    """
    if threshold <= 0 or radius <= 0:
        return g.copy()
    w = _windows(g, radius).copy()
    w[..., radius, radius] = np.nan  # neighbours only
    cnt = np.sum(~np.isnan(w), axis=(-2, -1))
    if np.any(cnt == 0):
        return g.copy()
    mean = np.nansum(w, axis=(-2, -1)) / cnt
    if extrema == "max":
        is_ext = g >= np.nanmax(w, axis=(-2, -1))
        return np.where(is_ext & (g - mean > threshold), mean + threshold, g)
    if extrema == "min":
        is_ext = g <= np.nanmin(w, axis=(-2, -1))
        return np.where(is_ext & (mean - g > threshold), mean - threshold, g)
    raise TidyError(f"tonemap: extrema must be 'max' or 'min', got {extrema!r}")


def message_passing(g: np.ndarray, direction: str, iterations: int = 7) -> np.ndarray:
    """``iterations`` rounds of: each cell takes the mean of its 3x3 neighbourhood (itself
    included, truncated at the border), then keeps ``max(mean, self)`` (``"increase"``, the max
    field) or ``min(mean, self)`` (``"decrease"``, the min field)."""
    if direction not in ("increase", "decrease"):
        raise TidyError(f"tonemap: direction must be 'increase' or 'decrease', got {direction!r}")
    keep = np.maximum if direction == "increase" else np.minimum
    out = g.astype(np.float64)
    for _ in range(iterations):
        out = keep(_box3_mean(out), out)
    return out


@dataclass(frozen=True)
class FieldscaleConfig:
    """Fieldscale parameters (defaults: the authors' repository)."""

    max_diff: float = 400.0
    """Local-maximum suppression threshold (counts; paper 100, repository 400)."""
    min_diff: float = 400.0
    """Local-minimum suppression threshold (counts)."""
    iterations: int = 7
    """Message-passing iterations."""
    gamma: float = 1.5
    """Gamma applied after rescaling: ``255 * (v / 255) ** gamma``; 0 or 1 disables it."""
    clahe: bool = True
    """Apply CLAHE (clip 2.0, 8x8 tiles) at the end."""
    grid: tuple[int, int] = (8, 8)
    """Grid of patches (rows, columns)."""
    suppression_radius: int = 2
    """Neighbourhood radius of the extrema suppression (2: 5x5)."""

    def __post_init__(self) -> None:
        if self.iterations < 0 or int(self.iterations) != self.iterations:
            raise TidyError(f"tonemap.fieldscale: iterations must be an integer >= 0, got {self.iterations}")
        if self.gamma < 0:
            raise TidyError(f"tonemap.fieldscale: gamma must be >= 0, got {self.gamma}")
        if self.max_diff < 0 or self.min_diff < 0:
            raise TidyError("tonemap.fieldscale: max_diff and min_diff must be >= 0")


def fieldscale_grids(x: np.ndarray, cfg: FieldscaleConfig) -> tuple[np.ndarray, np.ndarray]:
    """The 8x8 min and max grids after suppression and message passing (float64)."""
    mn, mx = grid_min_max(x, cfg.grid)
    mx = suppress_local_extrema(mx, cfg.max_diff, "max", cfg.suppression_radius)
    mn = suppress_local_extrema(mn, cfg.min_diff, "min", cfg.suppression_radius)
    return message_passing(mn, "decrease", cfg.iterations), message_passing(mx, "increase", cfg.iterations)


_GAMMA_LUTS: dict[float, np.ndarray] = {}


def _gamma_lut(gamma: float) -> np.ndarray:
    lut = _GAMMA_LUTS.get(gamma)
    if lut is None:
        v = np.arange(256, dtype=np.float64) / 255.0
        lut = np.clip(np.rint(255.0 * v**gamma), 0, 255).astype(np.uint8)
        _GAMMA_LUTS[gamma] = lut
    return lut


def _fieldscale_finish(x: np.ndarray, mn: np.ndarray, mx: np.ndarray, cfg: FieldscaleConfig, clahe: bool) -> np.ndarray:
    import cv2

    h, w = x.shape
    mn_f = cv2.resize(mn.astype(np.float32), (w, h), interpolation=cv2.INTER_LINEAR)
    mx_f = cv2.resize(mx.astype(np.float32), (w, h), interpolation=cv2.INTER_LINEAR)
    # y = clip((x - mn) / max(mx - mn, eps), 0, 1) * 255, in place; clipping y is the same as
    # clipping x to [mn, mx] first (upstream) because the map is increasing.
    d = np.subtract(mx_f, mn_f)
    np.maximum(d, np.float32(_EPS), out=d)
    np.divide(np.float32(255.0), d, out=d)
    y = np.subtract(x, mn_f, dtype=np.float32)
    y *= d
    np.clip(y, 0.0, 255.0, out=y)
    y += np.float32(0.5)
    out = y.astype(np.uint8)
    if cfg.gamma > 0 and cfg.gamma != 1:
        out = _gamma_lut(float(cfg.gamma))[out]
    if clahe:
        out = cv2.createCLAHE(clipLimit=2.0, tileGridSize=(8, 8)).apply(out)
    return out


def fieldscale(raw: np.ndarray, config: FieldscaleConfig | None = None, **overrides) -> np.ndarray:
    """Fieldscale tone mapping of one image (uint8 [H, W]); see the module docstring.

    Args:
        raw: [H, W] raw counts (uint16 / 14-bit in uint16 / float / uint8), H, W >= 8.
        config: parameters; keyword ``overrides`` replace single fields
            (``fieldscale(raw, clahe=False)``).
    """
    cfg = _fs_config(config, overrides)
    x = _as_float(raw, "fieldscale")
    if x.min() == x.max():  # flat: all zeros (CLAHE would lift a constant to an arbitrary grey)
        return np.zeros(x.shape, dtype=np.uint8)
    mn, mx = fieldscale_grids(x, cfg)
    return _fieldscale_finish(x, mn, mx, cfg, cfg.clahe)


def _fs_config(config: FieldscaleConfig | None, overrides: dict) -> FieldscaleConfig:
    cfg = config or FieldscaleConfig()
    if overrides:
        import dataclasses

        valid = {f.name for f in dataclasses.fields(FieldscaleConfig)}
        bad = sorted(set(overrides) - valid)
        if bad:
            raise TidyError(f"tonemap.fieldscale: unknown option(s) {bad}; valid: {sorted(valid)}")
        cfg = dataclasses.replace(cfg, **overrides)
    return cfg


class FieldscaleVideo:
    """Stateful Fieldscale for video: grids smoothed as ``alpha * new + (1 - alpha) * previous``.

    ``alpha = 0.1`` and CLAHE off by default, as the authors' video mode. A frame of a different
    size restarts the smoothing; :meth:`reset` does so explicitly.

    Example:
        >>> import numpy as np
        >>> fs = FieldscaleVideo()
        >>> frames = [np.full((64, 80), 3000 + i, np.uint16) for i in range(3)]
        >>> [fs(f).shape for f in frames][-1]
        (64, 80)
    """

    def __init__(self, config: FieldscaleConfig | None = None, alpha: float = 0.1, clahe: bool = False, **overrides):
        if not 0.0 < alpha <= 1.0:
            raise TidyError(f"tonemap.FieldscaleVideo: alpha must be in (0, 1], got {alpha}")
        self.config = _fs_config(config, overrides)
        self.alpha = float(alpha)
        self.clahe = bool(clahe)
        self._prev: tuple[np.ndarray, np.ndarray] | None = None
        self._shape: tuple[int, int] | None = None

    def reset(self) -> None:
        """Forget the smoothed fields (the next frame starts fresh)."""
        self._prev, self._shape = None, None

    def __call__(self, raw: np.ndarray) -> np.ndarray:
        x = _as_float(raw, "FieldscaleVideo")
        mn, mx = fieldscale_grids(x, self.config)
        if self.clahe and x.min() == x.max():
            self._prev, self._shape = (mn, mx), x.shape
            return np.zeros(x.shape, dtype=np.uint8)
        if self._prev is not None and self._shape == x.shape:
            a = self.alpha
            mn = a * mn + (1.0 - a) * self._prev[0]
            mx = a * mx + (1.0 - a) * self._prev[1]
        self._prev, self._shape = (mn, mx), x.shape
        return _fieldscale_finish(x, mn, mx, self.config, self.clahe)


# -------------------------------------------------------------------------------------- registry


def _minmax_factory() -> ToneMap:
    return minmax


def _percentile_factory(lo: float = 1.0, hi: float = 99.0) -> ToneMap:
    if not 0.0 <= lo < hi <= 100.0:
        raise TidyError(f"tonemap.percentile: need 0 <= lo < hi <= 100, got lo={lo}, hi={hi}")
    return lambda raw: percentile(raw, lo, hi)


def _fixed_factory(lo: float, hi: float) -> ToneMap:
    if not hi > lo:
        raise TidyError(f"tonemap.fixed_range: need hi > lo, got lo={lo}, hi={hi}")
    return lambda raw: fixed_range(raw, lo, hi)


def _fieldscale_factory(**options) -> ToneMap:
    cfg = _fs_config(None, options)
    return lambda raw: fieldscale(raw, cfg)


def _fieldscale_video_factory(alpha: float = 0.1, clahe: bool = False, **options) -> ToneMap:
    return FieldscaleVideo(alpha=alpha, clahe=clahe, **options)


TONEMAPS: dict[str, Callable[..., ToneMap]] = {
    "minmax": _minmax_factory,
    "percentile": _percentile_factory,
    "fixed": _fixed_factory,
    "fieldscale": _fieldscale_factory,
    "fieldscale_video": _fieldscale_video_factory,
}
"""Name -> factory; ``TONEMAPS[name](**options)`` returns a callable ``raw -> uint8 [H, W]``."""


def make_tonemap(name: str, **options) -> ToneMap:
    """The tone map called ``name`` with ``options`` (unknown names list the valid ones)."""
    try:
        factory = TONEMAPS[name]
    except KeyError:
        raise TidyError(f"tonemap: unknown tone map {name!r}; choose one of {sorted(TONEMAPS)}") from None
    try:
        return factory(**options)
    except TypeError as e:
        raise TidyError(f"tonemap: bad options for {name!r}: {e}") from None
