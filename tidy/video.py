"""Temporal TIDY: remove the sequence's fixed pattern with scene-based NUC, then denoise each frame.

An uncooled microbolometer's fixed-pattern noise (column and row amplifier offsets, per-pixel offsets,
dead and hot pixels) stays put in the image while the camera moves; the scene does not. That is
scene-based non-uniformity correction (NUC). This module combines two classic forms of it, restricted
to a structured pattern, with the guards a robot needs:

* **Pattern model**: ``P = (col + col_wide)[None, :] + (row + row_wide)[:, None] + pix`` on the input's
  scale (raw counts or 8-bit grey levels).
* **High-pass update** (the LMS form of Scribner et al. 1991): ``y = x - P``; ``r = y - box(y)``
  clipped at ``clip_sigma`` robust deviations; the column means of ``r``, then the row means of what is
  left, then the rest are the innovations of ``col``, ``row`` and ``pix``; each moves by
  ``1 / min(n, time_constant)`` of its innovation (a running mean, then an exponential average that
  follows drift). Columns and rows average the scene out within a frame already; the box filter
  makes this blind to offsets wider than ``smooth_px``, and its per-pixel part keeps some scene.
* **Registration** (the inter-frame form, as in Hardie et al. 2000): consecutive frames are
  registered by one global shift (phase correlation at quarter resolution, column and row means
  removed). Where the shift *explains* the change (:meth:`FpnEstimator._register`: a 4x4 grid of
  tiles, each changed by more than the noise and fitted by the shift), the scene cancels in the
  registered difference, and (``register_pixels``) the per-pixel innovation comes from it instead of
  the high-pass residual (:meth:`FpnEstimator._registered_pixels`), and (``register_profiles``) the
  column and row offsets wider than the box filter are fitted to it by least squares
  (:class:`SmoothProfile`): without them the network takes the wide offsets left after the correction
  for the scene's shading.
* **Motion gating**: the estimate updates only when the camera moved: a registered shift explains
  at least ``motion_tiles`` of the tiles, which sees a low-contrast pan under strong noise and does
  not open for smoke, a helicopter or people moving before a still camera (they move a few tiles). A
  caller with a gyro passes ``rotation_px`` (:meth:`VideoDenoiser.__call__`; the harness does, where a
  sequence has an IMU): under ``still_px`` the frame is still whatever the image shows, from
  ``move_px`` on it moves (a forward motion that no one shift explains updates from the high-pass
  residual). ``block_gate`` adds a second gate (8x8 blocks changed coherently in most tiles),
  which also opens for real still-camera footage with haze and low sensor noise. ``moving=``
  overrides all of it.
* **Check**: on each registered frame, before learning from it, the estimate must shrink the
  registered difference (a right one removes the pattern's part of it; one that holds a burnt-in
  scene adds its own); :class:`VideoDenoiser` applies it only while the running ratio stays under
  ``trust_ratio``.
* **Jumps** (a flat-field correction re-draws the offsets): when the column innovation's energy stays
  above ``jump_ratio`` times its running level for ``jump_frames`` moving frames in a row, the pattern
  is re-learnt: the step size goes back to that of a fresh estimate (not the pattern itself: most of it
  usually survives), and the frames of the re-convergence count in ``jumps``.
* **Warm-up**: until ``warmup_frames`` moving frames were seen, :class:`VideoDenoiser` passes the
  frame through uncorrected (its network then works alone, as single-frame TIDY).

Everything is deterministic given the frames; the state is plain arrays (:meth:`state_dict`,
:meth:`save`, :meth:`load`, :meth:`reset`), so a robot that restarts mid-run continues where it was.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from tidy.errors import TidyError

STATE_FORMAT = "tidy-fpn-state-v1"


def _demean(a: np.ndarray) -> np.ndarray:
    """``a`` without its column means, then without its row means."""
    a = a - a.mean(axis=0, keepdims=True)
    return a - a.mean(axis=1, keepdims=True)


def _solve_spd(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``M^-1 b`` for a small symmetric positive-definite ``M`` (Cholesky: LAPACK's dposv, which at this
    size leaves BLAS's worker threads asleep; a general solve wakes them, and on a busy machine waking them
    costs far more than the arithmetic)."""
    from scipy.linalg import lapack  # imported once by SmoothProfile(): the first solve pays nothing

    _, x, info = lapack.dposv(M, b)
    if info != 0:
        return np.linalg.lstsq(M, b, rcond=None)[0]
    return x


class SmoothProfile:
    """A smooth 1-D offset profile (columns or rows) fitted to the differences a known shift shows.

    The profile is linear between knots ``spacing`` px apart. A registered difference shows, per
    column ``j``, ``C(j) - C(j - s)`` for the frame's shift ``s``; the least-squares fit over every
    frame seen (an exponential average of the normal equations with ``time_constant`` frames, after
    a running mean) recovers ``C`` at the scales a high-pass estimate cannot see: a column pattern
    wider than its filter. Its mean and slope show in no difference (they are the scene's shading)
    and stay zero. The applied ``value`` follows each fit by ``follow`` of the way. Cost: O(n x
    knots^2) a frame, and a solve (O(knots^3)) every frame for the first 8, then every ``solve_every``.
    """

    def __init__(self, n: int, spacing: int = 4, time_constant: int = 150, ridge: float = 1e-3,
                 follow: float = 0.5, solve_every: int = 3) -> None:
        import scipy.linalg.lapack  # noqa: F401  (for _solve_spd: its slow first import, not in a frame)

        self.n, self.time_constant, self.ridge, self.follow = int(n), int(time_constant), float(ridge), float(follow)
        self.solve_every = int(solve_every)
        knots = np.arange(0.0, n - 1 + spacing, spacing)
        pos = np.arange(n, dtype=np.float64)
        k = np.minimum(np.searchsorted(knots, pos, side="right") - 1, len(knots) - 2)
        f = (pos - knots[k]) / (knots[k + 1] - knots[k])
        # the basis, two hats a row: knot ``_knot[p]`` with weight ``1 - _frac[p]``, the next with ``_frac[p]``
        self.knots = len(knots)
        self._knot, self._frac = k, f
        self.reset()

    def reset(self) -> None:
        m = self.knots
        self.A = np.zeros((m, m))
        self.b = np.zeros(m)
        self.count = 0
        self.value = np.zeros(self.n, np.float32)

    def _at(self, c: np.ndarray) -> np.ndarray:
        """The profile with knot values ``c`` at every position (``basis @ c``), float32."""
        return (c[self._knot] * (1.0 - self._frac) + c[self._knot + 1] * self._frac).astype(np.float32)

    def add(self, shift: float, diff: np.ndarray, seen: np.ndarray) -> None:
        """``diff[j] = C(j) - C(j - shift)`` observed where ``seen[j]``; refit ``value``."""
        k = int(math.floor(shift))
        f = shift - k
        j = np.flatnonzero(seen)
        j = j[(j - k - 1 >= 0) & (j - k < self.n)]
        if len(j) < 8:
            return
        # the rows of K = B[j] - (1 - f) B[j - k] - f B[j - k - 1] hold six entries (two hats each),
        # so K^T K and K^T d are sums of 6x6 outer products: bincounts, no dense product
        m = self.knots
        cols = np.empty((len(j), 6), np.int64)
        vals = np.empty((len(j), 6))
        for t, (p, wgt) in enumerate(((j, 1.0), (j - k, -(1.0 - f)), (j - k - 1, -f))):
            cols[:, 2 * t], cols[:, 2 * t + 1] = self._knot[p], self._knot[p] + 1
            vals[:, 2 * t], vals[:, 2 * t + 1] = wgt * (1.0 - self._frac[p]), wgt * self._frac[p]
        d = diff[j].astype(np.float64)
        d = d - d.mean()  # a constant in the differences (the rows' share) is not C: K's column means go too
        KtK = np.bincount((cols[:, :, None] * m + cols[:, None, :]).ravel(),
                          weights=(vals[:, :, None] * vals[:, None, :]).ravel(), minlength=m * m).reshape(m, m)
        mu = np.bincount(cols.ravel(), weights=vals.ravel(), minlength=m) / len(j)
        Ktd = np.bincount(cols.ravel(), weights=(vals * d[:, None]).ravel(), minlength=m)
        self.count += 1
        a = 1.0 / min(self.count, self.time_constant)
        self.A *= 1.0 - a
        self.b *= 1.0 - a
        self.A += (a / len(j)) * KtK - a * np.outer(mu, mu)  # (K - mean)^T (K - mean) / N
        self.b += (a / len(j)) * Ktd
        if self.count > 8 and self.count % self.solve_every:
            return  # the normal equations keep every frame; the solve (O(knots^3)) can wait a frame or two
        m = self.A.shape[0]
        reg = self.ridge * (np.trace(self.A) / m + 1e-12)
        M = self.A + reg * np.eye(m) + np.full((m, m), 1.0 / m)  # the last term: a zero mean
        c = _solve_spd(M, self.b)
        # the applied profile follows the fit half-way each frame: the early fits jump, and a
        # correction that jumps makes the output flicker
        self.value = (self.value + self.follow * (self._at(c) - self.value)).astype(np.float32)


@dataclass
class _Pair:
    """A registered pair: ``cor = y - prev_y(shifted)`` of the corrected frames, ``raw2`` the same of
    the raw frames on the half grid (``[::2, ::2]``: the check's statistics), ``weight`` (1 inside
    the explained tiles, off the borders the shift uncovers; ``inside`` as bool)."""

    cor: np.ndarray
    raw2: np.ndarray
    weight: np.ndarray
    inside: np.ndarray


@dataclass(frozen=True)
class FpnConfig:
    """Parameters of the scene-based pattern estimate (pixel sizes at the input's resolution)."""

    smooth_px: int = 9
    """Side of the box filter whose residual is the high-pass image (px, odd)."""
    time_constant: int = 150
    """Frames of the exponential average of the column and row parts (after a running mean)."""
    pixel_time_constant: int = 400
    """Frames of the per-pixel part's average (slower: one pixel sees less of the scene than a column)."""
    pixels: bool = True
    """Also estimate per-pixel offsets (dead/hot pixels); False: columns and rows only."""
    clip_sigma: float = 2.5
    """Clip the high-pass residual at this many robust standard deviations before averaging."""
    warmup_frames: int = 5
    """Moving frames before the estimate is applied (until then: the frame passes uncorrected)."""
    motion_threshold: float = 2.0
    """The block gate's (``block_gate``): frame-to-frame change averaged over 8x8 blocks, over the
    per-pixel change / 8, that counts a tile as moving (about 1 for a still camera: only temporal noise
    changes; see :meth:`FpnEstimator._motion`)."""
    jump_ratio: float = 6.0
    """Column-innovation energy over its running level that, ``jump_frames`` frames in a row, is a jump."""
    jump_frames: int = 3
    """Consecutive moving frames above ``jump_ratio`` that make a jump."""
    register: bool = True
    """Register consecutive frames (one global shift, by phase correlation) and, where the shift
    explains the change, learn from the registered difference, in which the scene cancels; False:
    the high-pass estimate and its block gate alone (see :meth:`FpnEstimator._register`)."""
    register_ratio: float = 0.9
    """A tile's change is explained by the shift when its registered difference keeps under this share
    of the unregistered difference's low-pass energy."""
    block_gate: bool = False
    """Also count as moving a frame whose every part changed coherently (:meth:`FpnEstimator._motion`)
    though no shift explains it (a forward motion, a rotation about the optical axis). Real footage
    from a still camera changes coherently too (haze, smoke, a low sensor noise): False leaves motion to
    the registration and to ``moving=`` (a gyro)."""
    still_px: float = 0.25
    """A caller's gyro that rotated the view by less than this since the previous frame (``rotation_px``)
    keeps the estimate still whatever the image shows: people walking past a robot standing still."""
    change_factor: float = 1.2
    """A tile counts (for the gate and the registered update) only if its unregistered low-pass change
    exceeds this many times what the temporal noise alone gives (estimated from the difference's fine
    scale): in a tile of noise a shift's fit is a coin flip."""
    register_fit: float = 0.3
    """The registered update learns only in the tiles whose registered difference keeps under this
    share of the unregistered one's low-pass energy (a tight fit: one shift never fits a forward
    motion's parallax exactly, and a loose fit lets the scene into the pixels' estimate)."""
    move_px: float = 0.5
    """A caller's gyro that rotated the view by at least this counts as moving whatever the image shows
    (a forward motion, which no one shift explains); in between the image decides."""
    motion_tiles: float = 0.5
    """The camera moved when at least this share of a 4x4 grid of tiles moved (the block gate) or is
    explained by the registered shift: a moving object on a still camera moves a few tiles."""
    min_shift_px: float = 0.5
    """Shorter shifts do not count as motion (px at the input's resolution)."""
    trust_ratio: float = 0.6
    """Once registered frames have checked the estimate before it learnt from them, it is applied from
    when it leaves under this share of the raw registered difference's energy
    (:meth:`FpnEstimator._check_estimate`: an estimate of a few frames removes part of the pattern
    and adds its own noise, which the network handles worse than the pattern itself) ..."""
    distrust_ratio: float = 0.95
    """... until it leaves more than this share."""
    register_profiles: bool = True
    """Fit the column and row offsets wider than ``smooth_px`` (which the high-pass estimate cannot
    see, and which the network then takes for the scene's shading) to the registered differences
    (:class:`SmoothProfile`)."""
    register_pixels: bool = True
    """Learn the per-pixel part from the registered difference (see :meth:`FpnEstimator._registered_pixels`)
    instead of the high-pass residual."""

    def __post_init__(self) -> None:
        if self.smooth_px < 3 or self.smooth_px % 2 == 0:
            raise TidyError(f"FpnConfig: smooth_px must be odd and >= 3, got {self.smooth_px}")
        if self.time_constant < 1 or self.pixel_time_constant < 1 or self.warmup_frames < 0 or self.jump_frames < 1:
            raise TidyError(f"FpnConfig: time constants and frame counts must be positive: {self}")


class FpnEstimator:
    """Online estimate of the fixed pattern of one image stream (see the module docstring).

    ``step(frame)`` updates the estimate (when the image moved) and returns the corrected frame as
    float32; ``correct(frame)`` only subtracts. Frames are ``[H, W]`` uint8, uint16 or float.
    """

    def __init__(self, config: FpnConfig | None = None) -> None:
        self.config = config or FpnConfig()
        self.reset()

    # -- state ----------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget everything (a new camera, or a new NUC the caller knows of)."""
        self.shape: tuple[int, int] | None = None
        self.col = self.row = self.pix = None
        self.col_lf: SmoothProfile | None = None  # the wide column and row offsets (registered frames)
        self.row_lf: SmoothProfile | None = None
        self.n = 0  # moving frames the column/row average has seen since the last (re)start
        self.n_pix = 0
        self.updates = 0  # moving frames seen in total
        self.frames = 0
        self.jumps = 0
        self.energy = None  # running level of the column innovation's energy
        self._above = 0
        self._prev_frame: np.ndarray | None = None  # the previous frame (float32), for the motion gate
        self._window: np.ndarray | None = None  # phase correlation's Hanning window, for the last shape
        self._explained: np.ndarray | None = None  # [4, 4] tiles the last registered shift explained
        self.moving = False
        self.shift: tuple[float, float] | None = None  # the last frame's registered shift (px), if any
        self.registered = 0  # updates from a registered difference (the rest: high-pass)
        self.checks = 0  # registered frames that checked the estimate before learning from them
        self.check_ratio = 1.0  # their running ratio: registered difference energy with / without it
        self.trusted = False  # check_ratio fell under trust_ratio and has not risen over distrust_ratio since

    @property
    def converged(self) -> bool:
        """Whether the estimate is trusted: ``warmup_frames`` moving frames seen and, once registered
        frames have checked it (:meth:`_check_estimate`), it removes more of the pattern than it adds."""
        if self.updates < self.config.warmup_frames:
            return False
        return self.checks == 0 or self.trusted

    def _new_profiles(self) -> None:
        h, w = self.shape
        tc = self.config.time_constant
        self.col_lf = SmoothProfile(w, time_constant=tc) if self.config.register_profiles else None
        self.row_lf = SmoothProfile(h, time_constant=tc) if self.config.register_profiles else None

    def pattern(self) -> np.ndarray | None:
        """The current pattern estimate ``[H, W]`` float32 (None before the first frame)."""
        if self.shape is None:
            return None
        col = self.col if self.col_lf is None else self.col + self.col_lf.value
        row = self.row if self.row_lf is None else self.row + self.row_lf.value
        return col[None, :] + row[:, None] + self.pix

    def state_dict(self) -> dict[str, Any]:
        """Plain arrays and numbers; :meth:`load_state_dict` restores them exactly."""
        d: dict[str, Any] = {"format": STATE_FORMAT, "config": dataclasses.asdict(self.config)}
        for k in ("n", "n_pix", "updates", "frames", "jumps", "_above", "registered", "checks"):
            d[k] = int(getattr(self, k))
        d["check_ratio"] = float(self.check_ratio)
        d["trusted"] = bool(self.trusted)
        d["moving"] = bool(self.moving)
        d["energy"] = None if self.energy is None else float(self.energy)
        for k in ("col", "row", "pix", "_prev_frame"):
            v = getattr(self, k)
            d[k] = None if v is None else v.copy()
        for k in ("col_lf", "row_lf"):
            prof = getattr(self, k)
            d[k + "_count"] = None if prof is None else int(prof.count)
            for part in ("A", "b", "value"):
                d[f"{k}_{part}"] = None if prof is None else getattr(prof, part).copy()
        return d

    def load_state_dict(self, d: dict[str, Any]) -> None:
        if d.get("format") != STATE_FORMAT:
            raise TidyError(f"FpnEstimator: not a {STATE_FORMAT} state (format {d.get('format')!r})")
        self.config = FpnConfig(**d["config"])
        for k in ("n", "n_pix", "updates", "frames", "jumps", "_above"):
            setattr(self, k, int(d[k]))
        self.registered = int(d.get("registered", 0))
        self.checks = int(d.get("checks", 0))
        self.check_ratio = float(d.get("check_ratio", 1.0))
        self.trusted = bool(d.get("trusted", False))
        self.moving = bool(d["moving"])
        self.energy = None if d["energy"] is None else float(d["energy"])
        for k in ("col", "row", "pix", "_prev_frame"):
            v = d[k]
            setattr(self, k, None if v is None else np.array(v, dtype=np.float32))
        self.shape = None if self.col is None else (len(self.row), len(self.col))
        self.col_lf = self.row_lf = None
        if self.shape is not None:
            self._new_profiles()
            for k in ("col_lf", "row_lf"):
                prof = getattr(self, k)
                if prof is not None and d.get(k + "_A") is not None:
                    prof.count = int(d[k + "_count"])
                    prof.A = np.array(d[k + "_A"], dtype=np.float64)
                    prof.b = np.array(d[k + "_b"], dtype=np.float64)
                    prof.value = np.array(d[k + "_value"], dtype=np.float32)

    def save(self, path: str | Path) -> Path:
        """Write the state to ``path`` (.npz), atomically (temporary name, then rename)."""
        from tidy.fileio import save_state_npz

        return save_state_npz(Path(path), self.state_dict())

    def load(self, path: str | Path) -> None:
        """Restore a state written by :meth:`save`."""
        import json

        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                d = json.loads(str(z["meta"]))
                for k in ("col", "row", "pix", "_prev_frame") + tuple(
                        f"{lf}_{part}" for lf in ("col_lf", "row_lf") for part in ("A", "b", "value")):
                    d[k] = z[k] if k in z.files else None
        except (OSError, KeyError, ValueError) as exc:
            raise TidyError(f"{path}: not a saved FPN state ({exc})") from None
        self.load_state_dict(d)

    # -- per frame ------------------------------------------------------------------------------
    def _check(self, frame: np.ndarray) -> np.ndarray:
        x = np.asarray(frame)
        if x.ndim != 2 or not (x.dtype in (np.uint8, np.uint16) or np.issubdtype(x.dtype, np.floating)):
            raise TidyError(f"FpnEstimator: expected an [H, W] uint8/uint16/float frame, got {x.dtype} {x.shape}")
        if self.shape is None:
            h, w = x.shape
            self.shape = (h, w)
            self.col = np.zeros(w, np.float32)
            self.row = np.zeros(h, np.float32)
            self.pix = np.zeros((h, w), np.float32)
            self._new_profiles()
        elif x.shape != self.shape:
            raise TidyError(f"FpnEstimator: frame is {x.shape[1]}x{x.shape[0]}, the stream's earlier frames "
                            f"were {self.shape[1]}x{self.shape[0]} (reset() for a new camera)")
        return np.array(x, dtype=np.float32)  # always our own copy: the motion gate keeps it as is

    def _motion(self, x: np.ndarray, prev: np.ndarray) -> bool:
        """The block gate: whether the whole image changed coherently since the previous frame.

        ``d = x - x_prev`` holds no fixed pattern (it cancels) and, on a still camera, only temporal
        noise, which averaging 8x8 blocks shrinks about 8-fold; scene motion is spatially coherent
        and survives the averaging. So in a tile the ratio of the block-averaged change to the
        per-pixel change (times 8) is about 1 for a still camera and well above for a moving one. The
        camera moved when at least ``motion_tiles`` of a 4x4 grid of tiles did: a moving object (a
        person walking, smoke) on a still camera changes a few tiles. A low-contrast scene under
        strong noise changes too little per block; :meth:`_register` sees it.
        """
        import cv2

        d = x - prev
        d -= float(d.mean())  # a global offset step (drift, a shutter) is not motion
        h, w = d.shape
        bh, bw = h // 32, w // 32  # 4x4 tiles of 8x8 blocks
        if bh < 1 or bw < 1:
            small = cv2.resize(d, (max(1, w // 8), max(1, h // 8)), interpolation=cv2.INTER_AREA)
            full = float(np.mean(np.abs(d))) + 1e-6
            return 8.0 * float(np.mean(np.abs(small))) / full > self.config.motion_threshold
        d = d[: 32 * bh, : 32 * bw]
        small = cv2.resize(d, (4 * bw, 4 * bh), interpolation=cv2.INTER_AREA)
        # without what varies over more than ~40 px: the sensor's own slow drift and haze change the
        # whole frame smoothly on a still camera, a moving edge changes it at every scale
        small = np.abs(small - cv2.blur(small, (5, 5), borderType=cv2.BORDER_REFLECT))
        coherent = small.reshape(4, bh, 4, bw).mean(axis=(1, 3))
        per_pixel = np.abs(d).reshape(4, 8 * bh, 4, 8 * bw).mean(axis=(1, 3)) + 1e-6
        moved = 8.0 * coherent / per_pixel > self.config.motion_threshold
        return float(np.mean(moved)) >= self.config.motion_tiles

    def _register(self, y: np.ndarray, prev: np.ndarray) -> tuple[float, float] | None:
        """The global shift ``(dx, dy)`` from ``prev`` to ``y`` (both pattern-corrected), if it explains the change.

        Phase correlation of the two frames at quarter resolution, their column and row means removed
        (a column or row pattern would pull the peak to zero shift), integrates the whole frame, so a
        low-contrast pan under strong noise still gives a clear peak. The shift *explains* the change
        when, in at least ``motion_tiles`` of a 4x4 grid of tiles, the low-passed (4x4 at half
        resolution: noise shrinks, scene structure stays) registered difference ``y - prev(shifted)``
        keeps under ``register_ratio`` of the energy of ``y - prev``. A camera pan moves every tile;
        a moving object (smoke, a person) on a still camera moves a few, and in the others the shift
        only adds a mismatch; on a still scene the shift is zero or explains nothing.
        """
        import cv2

        cfg = self.config
        h, w = y.shape
        if h < 64 or w < 64:
            return None
        hs, ws = h // 2, w // 2
        a = _demean(cv2.resize(prev, (ws, hs), interpolation=cv2.INTER_AREA))
        b = _demean(cv2.resize(y, (ws, hs), interpolation=cv2.INTER_AREA))
        qa = cv2.resize(a, (ws // 2, hs // 2), interpolation=cv2.INTER_AREA)
        qb = cv2.resize(b, (ws // 2, hs // 2), interpolation=cv2.INTER_AREA)
        if self._window is None or self._window.shape != qa.shape:
            self._window = cv2.createHanningWindow((qa.shape[1], qa.shape[0]), cv2.CV_32F)
        (dx, dy), _ = cv2.phaseCorrelate(qa, qb, self._window)
        dx *= ws / qa.shape[1]  # in half-resolution pixels
        dy *= hs / qa.shape[0]
        if math.hypot(dx, dy) * 2.0 < cfg.min_shift_px or not (abs(dx) < ws / 4 and abs(dy) < hs / 4):
            return None
        moved = cv2.warpAffine(a, np.float32([[1, 0, dx], [0, 1, dy]]), (ws, hs), flags=cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_REFLECT)
        m = 2 + int(math.ceil(max(abs(dx), abs(dy))))
        d = b - a
        registered = cv2.blur(b - moved, (4, 4))[m:hs - m, m:ws - m] ** 2
        unregistered = cv2.blur(d, (4, 4))[m:hs - m, m:ws - m] ** 2
        th, tw = registered.shape[0] // 4, registered.shape[1] // 4
        tiles = lambda e: e[:4 * th, :4 * tw].reshape(4, th, 4, tw).mean(axis=(1, 3))  # noqa: E731
        reg, unreg = tiles(registered), tiles(unregistered)
        # the noise's own low-pass energy in a difference (its fine-scale part, robustly, over the 16
        # pixels a 4x4 box averages): a tile that changed no more than that can explain nothing
        fine = (d - cv2.blur(d, (3, 3)))[m:hs - m, m:ws - m]
        noise = (1.4826 * float(np.median(np.abs(fine[::2, ::2])))) ** 2 * (9.0 / 8.0) / 16.0
        changed = unreg > cfg.change_factor * noise
        explained = changed & (reg < cfg.register_ratio * unreg)
        if float(np.mean(explained)) < cfg.motion_tiles:
            return None
        self._explained = changed & (reg < cfg.register_fit * unreg)
        return 2.0 * dx, 2.0 * dy

    def _pair(self, x: np.ndarray, y: np.ndarray, prev: np.ndarray, prev_y: np.ndarray,
              dx: float, dy: float) -> "_Pair":
        """The registered differences of a pair, corrected (``y``, ``prev_y``) and raw (``x``, ``prev``,
        on the half grid), and where they hold."""
        import cv2

        h, w = x.shape
        cor = y - cv2.warpAffine(prev_y, np.float32([[1, 0, dx], [0, 1, dy]]), (w, h), flags=cv2.INTER_LINEAR,
                                 borderMode=cv2.BORDER_REFLECT)
        # the raw warp sampled at the even pixels only: ``warp(prev)[::2, ::2]`` at a quarter of the cost
        h2, w2 = (h + 1) // 2, (w + 1) // 2
        raw2 = x[::2, ::2] - cv2.warpAffine(prev, np.float32([[2, 0, -dx], [0, 2, -dy]]), (w2, h2),
                                            flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                            borderMode=cv2.BORDER_REFLECT)
        m = 2 + int(math.ceil(max(abs(dx), abs(dy))))
        weight = cv2.resize(self._explained.astype(np.float32), (w, h), interpolation=cv2.INTER_NEAREST)
        weight[:m] = 0.0
        weight[h - m:] = 0.0
        weight[:, :m] = 0.0
        weight[:, w - m:] = 0.0
        return _Pair(cor, raw2, weight, weight > 0)

    def _registered_pixels(self, pair: "_Pair", dx: float, dy: float, outside: np.ndarray) -> np.ndarray:
        """The per-pixel innovation from the registered difference, its column and row means taken out.

        ``e(p) = y(p) - prev(p - u)`` holds only ``dP(p) - dP(p - u)`` (the residual pattern at two
        places) and noise; its adjoint ``(e(p) - e(p + u)) / 2`` estimates ``dP(p)``, the neighbour's
        share averaging out over frames with different shifts. Where either place is outside the
        frame (a border as wide as the shift) or in a tile the shift did not explain
        (:meth:`_register`: a parallax or a moving object breaks it there), the innovation is
        ``outside`` (the high-pass one).
        """
        import cv2

        h, w = pair.cor.shape
        e = pair.cor * pair.weight
        back = np.float32([[1, 0, -dx], [0, 1, -dy]])
        both = pair.weight * np.roll(pair.weight, (-int(round(dy)), -int(round(dx))), axis=(0, 1))
        g = 0.5 * (e - cv2.warpAffine(e, back, (w, h), flags=cv2.INTER_LINEAR, borderValue=0))
        # the pixels' part holds no column or row mean: those are the columns' and rows' (dc, dr)
        inside = both > 0
        g *= both
        g -= (g.sum(axis=0) / np.maximum(both.sum(axis=0), 1.0))[None, :]
        g *= both
        g -= (g.sum(axis=1) / np.maximum(both.sum(axis=1), 1.0))[:, None]
        return np.where(inside, g, outside).astype(np.float32, copy=False)

    def _check_estimate(self, pair: "_Pair") -> None:
        """Check the estimate on a registered pair it has not learnt from yet.

        In the registered difference the scene cancels and what is left is the pattern's difference
        at two places plus noise. A right estimate removes that part (the difference of the corrected
        frames is smaller than the raw frames'); one that holds the scene (a burn-in) or noise adds
        its own difference. ``check_ratio`` is the running ratio of the two energies (inside the
        explained tiles, squares clipped at 4 robust deviations of the raw difference).
        """
        inside = pair.inside[::2, ::2]
        raw, cor = pair.raw2[inside], pair.cor[::2, ::2][inside]  # the half grid: statistics only
        if len(raw) < 16:
            return
        lim = 4.0 * 1.4826 * float(np.median(np.abs(raw[::2]))) + 1e-6
        ratio = float(np.mean(np.minimum(cor * cor, lim * lim)) / (np.mean(np.minimum(raw * raw, lim * lim)) + 1e-9))
        self.checks += 1
        self.check_ratio = ratio if self.checks == 1 else 0.7 * self.check_ratio + 0.3 * ratio
        # with hysteresis, so that the correction does not switch on and off from frame to frame
        if self.check_ratio < self.config.trust_ratio:
            self.trusted = True
        elif self.check_ratio > self.config.distrust_ratio:
            self.trusted = False

    def _update_profiles(self, pair: "_Pair", dx: float, dy: float) -> None:
        """Refit the wide column and row offsets to this registered pair.

        The residual ``e = (x - prev(shifted)) - (P - P(shifted))`` against the current pattern
        ``P`` is clipped at ``clip_sigma`` robust deviations (parallax, moving objects) inside the
        tiles the shift explains; its column means plus the current profile's own difference are the
        column profile's observed difference, and likewise for rows.
        """
        cfg = self.config
        if pair.inside.sum() < 64:
            return
        e, weight = pair.cor, pair.weight
        h, w = e.shape
        lim = cfg.clip_sigma * 1.4826 * float(np.median(np.abs(e[::2, ::2][pair.inside[::2, ::2]][::2]))) + 1e-6
        ec = np.clip(e, -lim, lim) * weight
        cw, rw = weight.sum(axis=0), weight.sum(axis=1)
        pos_c, pos_r = np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64)
        for prof, s, total, count, pos in ((self.col_lf, dx, ec.sum(axis=0), cw, pos_c),
                                           (self.row_lf, dy, ec.sum(axis=1), rw, pos_r)):
            if abs(s) < 0.5:
                continue  # a profile shows only along the axis the frame moved
            v = prof.value.astype(np.float64)
            own = v - np.interp(pos - s, pos, v)
            seen = count >= 0.5 * count.max()
            prof.add(s, total / np.maximum(count, 1.0) + own, seen)

    def _highpass_innovation(self, y: np.ndarray):
        """Innovations ``(dc, dr, r)`` from the high-pass residual of one corrected frame."""
        import cv2

        cfg = self.config
        r = y - cv2.blur(y, (cfg.smooth_px, cfg.smooth_px), borderType=cv2.BORDER_REFLECT)
        lim = cfg.clip_sigma * 1.4826 * float(np.median(np.abs(r[::4, ::4]))) + 1e-6
        rc = np.clip(r, -lim, lim)  # columns and rows: scene edges must not dominate a mean
        dc = rc.mean(axis=0)
        rc -= dc[None, :]
        dr = rc.mean(axis=1)
        # pixels: unclipped, so a hot or dead pixel (always extreme) is learnt whole; scene edges
        # vary with motion and average out
        r -= dc[None, :]
        r -= dr[:, None]
        return dc, dr, r

    def correct(self, frame: np.ndarray) -> np.ndarray:
        """``frame - pattern`` as float32 (the frame itself before the first update)."""
        x = self._check(frame)
        return x - self.pattern()

    def step(self, frame: np.ndarray, moving: bool | None = None, rotation_px: float | None = None) -> np.ndarray:
        """Update on ``frame`` when the image moved (or ``moving`` says so) and return it corrected.

        ``rotation_px``: how far a gyro says the view rotated since the previous frame (px); under
        ``still_px`` the frame counts as still (``moving=False``), from ``move_px`` on as moving,
        in between the image decides.

        A frame whose change a global shift explains (:meth:`_register`) updates from the registered
        difference; one that moved otherwise (the block gate, or ``moving=True`` from a gyro) from
        its high-pass residual.
        """
        cfg = self.config
        x = self._check(frame)
        self.frames += 1
        prev, self._prev_frame = self._prev_frame, x
        pattern = self.pattern()
        y = x - pattern
        shift = None
        prev_y = None if prev is None else prev - pattern
        if prev is not None and cfg.register:
            shift = self._register(y, prev_y)
            if shift is None and self.updates > 0:
                # an estimate that holds a scene (a burn-in) is itself a pattern that pulls the
                # corrected frames' registration to zero: the raw frames may still register
                shift = self._register(x, prev)
        seen_motion = shift is not None or (prev is not None and cfg.block_gate and self._motion(x, prev))
        if moving is None and rotation_px is not None:
            if rotation_px < cfg.still_px:
                moving = False
            elif rotation_px >= cfg.move_px:
                moving = True
        self.moving = seen_motion if moving is None else bool(moving)
        self.shift = shift
        pair = None if shift is None else self._pair(x, y, prev, prev_y, *shift)
        if pair is not None and self.updates > 0:
            self._check_estimate(pair)  # before it learns from this pair
        if not self.moving:
            return y
        dc, dr, r = self._highpass_innovation(y)
        if shift is not None and cfg.register_pixels and math.hypot(*shift) >= 1.0:
            # the per-pixel part from the registered difference, where the scene cancels (the columns and
            # rows see the scene average out within the frame already, and a registered difference
            # shows them only attenuated by how far the frame moved along their axis)
            r = self._registered_pixels(pair, *shift, r)
            self.registered += 1
        if pair is not None and self.col_lf is not None:
            self._update_profiles(pair, *shift)
        self._watch_jumps(dc)
        self.n += 1
        self.updates += 1
        a = 1.0 / min(self.n, cfg.time_constant)
        self.col += a * dc
        self.row += a * dr
        if cfg.pixels:
            self.n_pix += 1
            self.pix += (1.0 / min(self.n_pix, cfg.pixel_time_constant)) * r
        return x - self.pattern()

    def _watch_jumps(self, dc: np.ndarray) -> None:
        """A lasting rise of the column innovation: the pattern jumped; restart the averages' step."""
        cfg = self.config
        e = float(np.mean(dc * dc))
        if self.energy is None or self.n < cfg.warmup_frames:
            self.energy = e if self.energy is None else 0.9 * self.energy + 0.1 * e
            return
        if e > cfg.jump_ratio * self.energy:
            self._above += 1
            if self._above >= cfg.jump_frames:
                self.jumps += 1
                self.n = 0
                self.n_pix = 0
                for prof in (self.col_lf, self.row_lf):
                    if prof is not None:
                        prof.reset()
                self._above = 0
            return
        self._above = 0
        # the level falls fast (while the estimate converges) and rises slowly (so a jump stands out)
        self.energy = 0.8 * self.energy + 0.2 * e if e < self.energy else 0.98 * self.energy + 0.02 * e


class VideoDenoiser:
    """Temporal TIDY for one image stream: :class:`FpnEstimator`, then a single-frame denoiser.

    ``VideoDenoiser(tidy.Denoiser.from_pretrained("lite2"))(frame)`` for each frame in time order;
    ``denoiser=None`` gives the pattern correction alone (the ablation). uint8 frames come back
    uint8; uint16 (raw) frames are corrected in raw counts and then handed to the denoiser as uint16
    (the TIDY denoiser tone-maps them; without a denoiser they come back corrected uint16).
    Until the estimate has warmed up the frame reaches the denoiser uncorrected.
    """

    stateful = True
    """One instance per image stream (the harness gives a stereo pair's right camera its own)."""
    takes_rotation = True
    """``__call__`` takes ``rotation_px`` (the harness passes the gyro's, where the sequence has an IMU)."""

    def __init__(self, denoiser: Callable[[np.ndarray], np.ndarray] | None = None,
                 config: FpnConfig | None = None) -> None:
        self.denoiser = denoiser
        self.fpn = FpnEstimator(config)

    @classmethod
    def from_pretrained(cls, name_or_path: str | None = None, config: FpnConfig | None = None, **kwargs: Any) -> "VideoDenoiser":
        from tidy.denoiser import Denoiser

        return cls(Denoiser.from_pretrained(name_or_path, **kwargs), config)

    def reset(self) -> None:
        self.fpn.reset()

    def save(self, path: str | Path) -> Path:
        return self.fpn.save(path)

    def load(self, path: str | Path) -> None:
        self.fpn.load(path)

    def correct(self, frame: np.ndarray, moving: bool | None = None, rotation_px: float | None = None) -> np.ndarray:
        """The pattern-corrected frame in the input's dtype (uncorrected during warm-up); ``moving``
        and ``rotation_px`` as :meth:`FpnEstimator.step` takes them."""
        x = np.asarray(frame)
        y = self.fpn.step(x, moving=moving, rotation_px=rotation_px)
        if not self.fpn.converged:
            return x
        if x.dtype == np.uint8:
            return np.clip(np.rint(y), 0, 255).astype(np.uint8)
        if x.dtype == np.uint16:
            return np.clip(np.rint(y), 0, 65535).astype(np.uint16)
        return y.astype(x.dtype)

    def __call__(self, frame: np.ndarray, moving: bool | None = None, rotation_px: float | None = None) -> np.ndarray:
        y = self.correct(frame, moving=moving, rotation_px=rotation_px)
        return y if self.denoiser is None else self.denoiser(y)
