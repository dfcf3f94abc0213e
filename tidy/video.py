"""Temporal TIDY: remove the sequence's fixed pattern with scene-based NUC, then denoise each frame.

An uncooled microbolometer's fixed-pattern noise (column and row amplifier offsets, per-pixel offsets,
dead and hot pixels) stays put in the image while the camera moves; the scene does not. Averaged over
frames in which the camera moves, the high spatial frequencies of the image keep only the pattern.
That is scene-based non-uniformity correction (NUC); this module implements the LMS form of
Scribner et al. (1991: each pixel's offset follows the difference between the corrected pixel and
its spatial neighbourhood, with a small step) restricted to a structured pattern, plus the three
guards a robot needs:

* **Pattern model**: ``P = col[None, :] + row[:, None] + pix`` on the input's scale (raw counts or 8-bit
  grey levels). Columns and rows are estimated from every pixel of a column or row, so the scene
  averages out within one frame already; ``pix`` (isolated dead/hot pixels and per-pixel offsets)
  learns more slowly and only from the residual the columns and rows leave.
* **Update** (:meth:`FpnEstimator.update`): ``y = x - P``; ``r = y - box(y)`` (the high-pass residual,
  clipped at ``clip_sigma`` robust standard deviations so scene edges do not dominate); the column means
  of ``r``, then the row means of what is left, then the rest are the innovations; each part moves by
  ``1 / min(n, time_constant)`` of its innovation (a running mean for the first frames, then an
  exponential average that follows drift). O(1) per frame, constant memory.
* **Motion gating**: the estimate updates only when the image moved. In the frame-to-frame change
  the pattern cancels; averaged over 8x8 blocks, temporal noise shrinks about 8-fold while scene motion
  (spatially coherent) does not, so the block-averaged change over the per-pixel change / 8 is about
  1.3 for a still camera and 3-4 for a moving one; above ``motion_threshold`` (2) counts as moving. A camera standing still
  for any number of frames leaves the estimate alone, so the static scene cannot burn in. A caller
  with a gyro may pass ``moving=`` to :meth:`VideoDenoiser.__call__` instead.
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
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from tidy.errors import TidyError

STATE_FORMAT = "tidy-fpn-state-v1"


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
    """Frame-to-frame change averaged over 8x8 blocks, over the per-pixel change / 8, that counts as
    moving (about 1 for a still camera: only temporal noise changes; see :meth:`FpnEstimator._motion`)."""
    jump_ratio: float = 6.0
    """Column-innovation energy over its running level that, ``jump_frames`` frames in a row, is a jump."""
    jump_frames: int = 3
    """Consecutive moving frames above ``jump_ratio`` that make a jump."""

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
        self.n = 0  # moving frames the column/row average has seen since the last (re)start
        self.n_pix = 0
        self.updates = 0  # moving frames seen in total
        self.frames = 0
        self.jumps = 0
        self.energy = None  # running level of the column innovation's energy
        self._above = 0
        self._prev_frame: np.ndarray | None = None  # the previous frame (float32), for the motion gate
        self.moving = False

    @property
    def converged(self) -> bool:
        """Whether the estimate is trusted (``warmup_frames`` moving frames seen)."""
        return self.updates >= self.config.warmup_frames

    def pattern(self) -> np.ndarray | None:
        """The current pattern estimate ``[H, W]`` float32 (None before the first frame)."""
        if self.shape is None:
            return None
        return self.col[None, :] + self.row[:, None] + self.pix

    def state_dict(self) -> dict[str, Any]:
        """Plain arrays and numbers; :meth:`load_state_dict` restores them exactly."""
        d: dict[str, Any] = {"format": STATE_FORMAT, "config": dataclasses.asdict(self.config)}
        for k in ("n", "n_pix", "updates", "frames", "jumps", "_above"):
            d[k] = int(getattr(self, k))
        d["moving"] = bool(self.moving)
        d["energy"] = None if self.energy is None else float(self.energy)
        for k in ("col", "row", "pix", "_prev_frame"):
            v = getattr(self, k)
            d[k] = None if v is None else v.copy()
        return d

    def load_state_dict(self, d: dict[str, Any]) -> None:
        if d.get("format") != STATE_FORMAT:
            raise TidyError(f"FpnEstimator: not a {STATE_FORMAT} state (format {d.get('format')!r})")
        self.config = FpnConfig(**d["config"])
        for k in ("n", "n_pix", "updates", "frames", "jumps", "_above"):
            setattr(self, k, int(d[k]))
        self.moving = bool(d["moving"])
        self.energy = None if d["energy"] is None else float(d["energy"])
        for k in ("col", "row", "pix", "_prev_frame"):
            v = d[k]
            setattr(self, k, None if v is None else np.array(v, dtype=np.float32))
        self.shape = None if self.col is None else (len(self.row), len(self.col))

    def save(self, path: str | Path) -> Path:
        """Write the state to ``path`` (.npz), atomically (temporary name, then rename)."""
        path = Path(path)
        d = self.state_dict()
        arrays = {k: v for k, v in d.items() if isinstance(v, np.ndarray)}
        meta = {k: v for k, v in d.items() if not isinstance(v, np.ndarray)}
        import json

        from tidy.fileio import atomic_write

        def write(tmp: Path) -> None:
            with open(tmp, "wb") as f:  # a file object: np.savez adds no ".npz" to it
                np.savez(f, meta=np.array(json.dumps(meta)), **arrays)

        return atomic_write(path, write)

    def load(self, path: str | Path) -> None:
        """Restore a state written by :meth:`save`."""
        import json

        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                d = json.loads(str(z["meta"]))
                for k in ("col", "row", "pix", "_prev_frame"):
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
        elif x.shape != self.shape:
            raise TidyError(f"FpnEstimator: frame is {x.shape[1]}x{x.shape[0]}, the stream's earlier frames "
                            f"were {self.shape[1]}x{self.shape[0]} (reset() for a new camera)")
        return np.array(x, dtype=np.float32)  # always our own copy: the motion gate keeps it as is

    def _motion(self, x: np.ndarray) -> bool:
        """Whether the image moved since the previous frame.

        ``d = x - x_prev`` holds no fixed pattern (it cancels) and, on a still camera, only temporal
        noise, which averaging 8x8 blocks shrinks about 8-fold; scene motion is spatially coherent
        and survives the averaging. So the ratio of the block-averaged change to the per-pixel change
        (times 8) is about 1 for a still camera and well above for a moving one, whatever the
        scene's contrast or the noise level.
        """
        import cv2

        prev, self._prev_frame = self._prev_frame, x
        if prev is None:
            return False
        d = x - prev
        d -= float(d.mean())  # a global offset step (drift, a shutter) is not motion
        h, w = d.shape
        small = cv2.resize(d, (max(1, w // 8), max(1, h // 8)), interpolation=cv2.INTER_AREA)
        full = float(np.mean(np.abs(d))) + 1e-6
        return 8.0 * float(np.mean(np.abs(small))) / full > self.config.motion_threshold

    def correct(self, frame: np.ndarray) -> np.ndarray:
        """``frame - pattern`` as float32 (the frame itself before the first update)."""
        x = self._check(frame)
        return x - self.pattern()

    def step(self, frame: np.ndarray, moving: bool | None = None) -> np.ndarray:
        """Update on ``frame`` when the image moved (or ``moving`` says so) and return it corrected."""
        import cv2

        cfg = self.config
        x = self._check(frame)
        self.frames += 1
        seen_motion = self._motion(x)
        self.moving = seen_motion if moving is None else bool(moving)
        y = x - self.pattern()
        if not self.moving:
            return y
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

    def correct(self, frame: np.ndarray, moving: bool | None = None) -> np.ndarray:
        """The pattern-corrected frame in the input's dtype (uncorrected during warm-up)."""
        x = np.asarray(frame)
        y = self.fpn.step(x, moving=moving)
        if not self.fpn.converged:
            return x
        if x.dtype == np.uint8:
            return np.clip(np.rint(y), 0, 255).astype(np.uint8)
        if x.dtype == np.uint16:
            return np.clip(np.rint(y), 0, 65535).astype(np.uint16)
        return y.astype(x.dtype)

    def __call__(self, frame: np.ndarray, moving: bool | None = None) -> np.ndarray:
        y = self.correct(frame, moving=moving)
        return y if self.denoiser is None else self.denoiser(y)
