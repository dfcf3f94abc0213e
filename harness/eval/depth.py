"""Depth accuracy as in the MS2 / ViViD thermal depth protocols (Shin et al., ThermalMonoDepth, MS2).

Per image (:func:`depth_metrics`):

1. **Ground-truth mask**: ``min_depth < gt < max_depth`` (``min_depth`` 1e-3 m; ``max_depth`` the
   dataset's cap, :func:`default_max_depth`: indoor 10 m, outdoor 80 m). Pixels outside are never
   evaluated, whatever the estimate says there.
2. **Invalid predictions** (``0``, negative or ``nan``: the holes a stereo matcher leaves where it
   found no unique, left-right-consistent match) are handled by ``holes``:

   * ``"mask"`` (default): counted as invalid; the errors are computed on pixels where ground truth
     *and* prediction are valid, and ``density`` (valid predictions / valid ground-truth pixels) is
     reported next to them. This is how semi-dense stereo is usually scored, but it **favours sparse
     methods**: a matcher that drops every hard pixel scores better errors at a lower density, so
     always read the errors together with ``density``.
   * ``"fill"``: holes are filled before scoring, KITTI-devkit style: along each row an invalid run
     takes the *farther* of its two valid neighbours (the background; image borders take the one
     neighbour they have); rows with no valid pixel take ``max_depth``. Every valid ground-truth
     pixel is then scored (``density`` still reports the matcher's own valid ratio), so sparse
     output is not rewarded.
3. **Median scaling** (monocular, relative depth only; never for metric stereo):
   ``pred *= median(gt) / median(pred)`` over the evaluated pixels.
4. **Clamp**: ``pred = clip(pred, min_depth, max_depth)``.
5. **Errors** over the evaluated pixels ``i`` (N of them):
   ``AbsRel = mean(|gt - pred| / gt)``, ``SqRel = mean((gt - pred)^2 / gt)``,
   ``RMSE = sqrt(mean((gt - pred)^2))`` metres, ``RMSE log = sqrt(mean((ln gt - ln pred)^2))``,
   ``delta_n = mean(max(gt/pred, pred/gt) < 1.25^n)`` for n = 1, 2, 3.

Over a sequence (:class:`DepthAccumulator`) the per-image numbers are **averaged over images**
(as the protocols do), not pooled over pixels; images with no evaluable pixel are counted
(``n_skipped``) and left out of the means.

Example:
    >>> import numpy as np
    >>> gt = np.full((4, 4), 2.0, np.float32)
    >>> m = depth_metrics(1.1 * gt, gt, max_depth=10.0)
    >>> round(m.abs_rel, 6), m.a1
    (0.1, 1.0)
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from harness.errors import HarnessError

MIN_DEPTH = 1e-3
HOLE_MODES = ("mask", "fill")

# Depth caps (metres) of the protocols: indoor sequences 10 m, outdoor (driving) 80 m.
DATASET_MAX_DEPTH: dict[str, float] = {
    "ms2": 80.0,
    "vivid": 10.0,  # ViViD++ handheld indoor; its outdoor sequences (name contains "outdoor") use 80 m
    "obv": 10.0,
    "synthetic": 10.0,  # the synthetic scenes are indoor (corridor, atrium, room)
    "scantir": 80.0,
}
INDOOR_MAX_DEPTH = 10.0
OUTDOOR_MAX_DEPTH = 80.0


def default_max_depth(dataset: str, sequence: str = "") -> float:
    """The evaluation cap for a dataset (metres): :data:`DATASET_MAX_DEPTH`, ``outdoor`` in the
    sequence name -> 80 m, unknown datasets -> 80 m (the looser cap never hides far pixels)."""
    if "outdoor" in sequence.lower():
        return OUTDOOR_MAX_DEPTH
    return DATASET_MAX_DEPTH.get(dataset.lower(), OUTDOOR_MAX_DEPTH)


@dataclass
class DepthMetrics:
    """Errors of one depth map (or the image-average over a sequence); see the module docstring."""

    abs_rel: float = math.nan
    sq_rel: float = math.nan  # metres
    rmse: float = math.nan  # metres
    rmse_log: float = math.nan
    a1: float = math.nan  # delta < 1.25
    a2: float = math.nan  # delta < 1.25^2
    a3: float = math.nan  # delta < 1.25^3
    density: float = math.nan  # valid predictions / valid ground-truth pixels
    n_pixels: int = 0  # pixels evaluated (one image), or the mean per image (a sequence)
    scale: float = 1.0  # median-scaling factor applied (1 without scaling)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


ERROR_KEYS = ("abs_rel", "sq_rel", "rmse", "rmse_log", "a1", "a2", "a3")


def _check_pair(pred: np.ndarray, gt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pred = np.asarray(pred, dtype=np.float64)
    gt = np.asarray(gt, dtype=np.float64)
    if pred.ndim != 2 or gt.ndim != 2:
        raise HarnessError(f"depth maps must be [H, W]; got prediction {pred.shape}, ground truth {gt.shape}")
    if pred.shape != gt.shape:
        raise HarnessError(f"depth prediction is {pred.shape[1]}x{pred.shape[0]} but ground truth is {gt.shape[1]}x{gt.shape[0]}")
    return pred, gt


def resize_depth_prediction(pred: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """A prediction ``[h, w]`` resized to the ground truth's ``shape = (H, W)``, as ThermalMonoDepth's
    ``eval_vivid/eval_depth.py`` does before scoring (ground truth stays at its own size).

    As there, the **inverse** depth is resized bilinearly (``cv2.resize(1 / pred, (W, H))``) and
    inverted back; unlike there (which adds 1e-6 and has no holes), invalid pixels (``<= 0``, nan)
    are left out of the interpolation (normalised by the resized valid mask) and stay invalid
    (``0``) where the nearest source pixel is invalid. Returns float32 ``[H, W]``; unchanged shape
    when it already matches.

    Example:
        >>> p = np.array([[1.0, 4.0]], np.float32)      # inverse depths 1 and 0.25
        >>> round(float(resize_depth_prediction(p, (1, 1))[0, 0]), 6)  # 1 / mean(1, 0.25)
        1.6
    """
    import cv2

    pred = np.asarray(pred, dtype=np.float32)
    if pred.ndim != 2 or len(shape) != 2:
        raise HarnessError(f"depth resize: expected a [H, W] prediction and an (H, W) size, got {list(pred.shape)}, {shape}")
    h, w = int(shape[0]), int(shape[1])
    if pred.shape == (h, w):
        return pred
    valid = np.isfinite(pred) & (pred > 0)
    inv = np.where(valid, 1.0 / np.where(valid, pred, 1.0), 0.0).astype(np.float32)
    num = cv2.resize(inv, (w, h), interpolation=cv2.INTER_LINEAR)
    den = cv2.resize(valid.astype(np.float32), (w, h), interpolation=cv2.INTER_LINEAR)
    keep = cv2.resize(valid.astype(np.uint8), (w, h), interpolation=cv2.INTER_NEAREST).astype(bool) & (den > 0) & (num > 0)
    out = np.zeros((h, w), np.float32)
    out[keep] = den[keep] / num[keep]
    return out


def fill_holes(depth: np.ndarray, fill_value: float) -> np.ndarray:
    """KITTI-devkit style background fill of invalid pixels (``<= 0`` or non-finite), per row.

    Each invalid run takes the larger (farther) depth of its nearest valid left and right neighbours
    in the row; runs touching the border take the one neighbour they have; rows without any valid
    pixel take ``fill_value``. ``depth`` [H, W] -> float64 [H, W] with no invalid pixel left.
    """
    d = np.asarray(depth, dtype=np.float64)
    valid = np.isfinite(d) & (d > 0)
    h, w = d.shape
    cols = np.broadcast_to(np.arange(w), (h, w))
    left_idx = np.maximum.accumulate(np.where(valid, cols, -1), axis=1)
    right_idx = np.minimum.accumulate(np.where(valid, cols, w)[:, ::-1], axis=1)[:, ::-1]
    rows = np.arange(h)[:, None]
    safe = np.where(valid, d, 0.0)
    left = np.where(left_idx >= 0, safe[rows, np.clip(left_idx, 0, w - 1)], -np.inf)
    right = np.where(right_idx < w, safe[rows, np.clip(right_idx, 0, w - 1)], -np.inf)
    fill = np.maximum(left, right)
    fill = np.where(np.isfinite(fill), fill, fill_value)
    return np.where(valid, d, fill)


def depth_metrics(pred: np.ndarray, gt: np.ndarray, *, max_depth: float, min_depth: float = MIN_DEPTH,
                  median_scaling: bool = False, holes: str = "mask") -> DepthMetrics:
    """Errors of one predicted depth map against ground truth (steps 1-5 of the module docstring).

    ``pred``, ``gt``: [H, W] depth in metres (``pred`` relative when ``median_scaling``); ``0`` or
    ``nan`` invalid. Returns nan errors and ``n_pixels = 0`` when nothing can be evaluated.
    """
    if holes not in HOLE_MODES:
        raise HarnessError(f"depth evaluation: holes must be one of {', '.join(HOLE_MODES)}, got {holes!r}")
    if not (max_depth > min_depth > 0):
        raise HarnessError(f"depth evaluation: need max_depth > min_depth > 0, got {max_depth}, {min_depth}")
    pred, gt = _check_pair(pred, gt)
    gt_ok = np.isfinite(gt) & (gt > min_depth) & (gt < max_depth)
    pred_ok = np.isfinite(pred) & (pred > 0)
    n_gt = int(gt_ok.sum())
    out = DepthMetrics(density=float((gt_ok & pred_ok).sum() / n_gt) if n_gt else math.nan)
    if holes == "fill":
        if not pred_ok.any():
            return out
        pred = fill_holes(pred, fill_value=max_depth)
        mask = gt_ok
    else:
        mask = gt_ok & pred_ok
    if not mask.any():
        return out
    g, p = gt[mask], pred[mask]
    if median_scaling:
        out.scale = float(np.median(g) / np.median(p))
        p = p * out.scale
    p = np.clip(p, min_depth, max_depth)
    err = g - p
    ratio = np.maximum(g / p, p / g)
    out.abs_rel = float(np.mean(np.abs(err) / g))
    out.sq_rel = float(np.mean(err**2 / g))
    out.rmse = float(np.sqrt(np.mean(err**2)))
    out.rmse_log = float(np.sqrt(np.mean((np.log(g) - np.log(p)) ** 2)))
    out.a1 = float(np.mean(ratio < 1.25))
    out.a2 = float(np.mean(ratio < 1.25**2))
    out.a3 = float(np.mean(ratio < 1.25**3))
    out.n_pixels = int(mask.sum())
    return out


@dataclass
class DepthAccumulator:
    """Averages per-image :class:`DepthMetrics` over a sequence (means over images)."""

    images: list[DepthMetrics] = field(default_factory=list)
    densities: list[float] = field(default_factory=list)  # every image with valid ground truth
    n_skipped: int = 0  # images with no evaluable pixel

    def add(self, m: DepthMetrics) -> None:
        if math.isfinite(m.density):
            self.densities.append(m.density)  # an image the matcher left empty counts as density 0
        if m.n_pixels == 0:
            self.n_skipped += 1
        else:
            self.images.append(m)

    def result(self) -> DepthMetrics:
        density = float(np.mean(self.densities)) if self.densities else math.nan
        if not self.images:
            return DepthMetrics(density=density)
        mean = lambda k: float(np.mean([getattr(m, k) for m in self.images]))  # noqa: E731
        out = DepthMetrics(**{k: mean(k) for k in ERROR_KEYS})
        out.density = density
        out.n_pixels = int(round(mean("n_pixels")))
        out.scale = float(np.median([m.scale for m in self.images]))
        return out
