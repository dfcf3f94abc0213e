"""A tracking-aware score for a single-image denoiser: how many of its corners stay put on the sensor.

A fixed-pattern residue (a stripe the network left, a dead pixel it kept) does not move when the
scene does; a feature tracker that picks a corner on it reports zero motion. Under a forward motion
such tracks pass RANSAC (every static point satisfies the epipolar constraint of a pure translation)
and the odometry reads them as points at infinity (``bench/tracking_error.py`` measures them on
sequences against the true flow).

From one validation pair, :func:`static_pair` makes the hardest case for a tracker: a second frame
in which the scene moved by a known sub-pixel ``shift`` and the noise did not (``noisy - clean``
added again unchanged: all of it a fixed pattern). :func:`static_tracks` detects Shi-Tomasi corners
on the denoiser's output of the first frame (as the tracker does), tracks them by pyramidal LK into
its output of the second, and returns the share of tracks that moved under a quarter of the shift
(``static_share``), the median error against the true motion (``error_px``) and the number of
tracks. The noise-free pair scores about 0; an image with its pattern kept scores high; a blur that
spreads a stripe over its neighbours keeps it static, so it does not escape.
"""

from __future__ import annotations

import numpy as np

from tidy.errors import TidyError

SHIFT = (2.6, 1.7)
"""The second frame's scene motion (px): sub-pixel, and long enough that a quarter of it is clear."""


def _u8(x: np.ndarray) -> np.ndarray:
    return np.clip(np.rint(x), 0, 255).astype(np.uint8)


def static_pair(clean: np.ndarray, noisy: np.ndarray, shift: tuple[float, float] = SHIFT) -> tuple[np.ndarray, np.ndarray]:
    """``(frame0, frame1)`` uint8: ``noisy``, and ``clean`` moved by ``shift`` plus the same noise."""
    import cv2

    if clean.shape != noisy.shape or clean.ndim != 2 or clean.dtype != np.uint8 or noisy.dtype != np.uint8:
        raise TidyError(f"static_pair: two uint8 [H, W] images of one shape needed, got {clean.dtype} "
                        f"{clean.shape} and {noisy.dtype} {noisy.shape}")
    h, w = clean.shape
    moved = cv2.warpAffine(clean.astype(np.float32), np.float32([[1, 0, shift[0]], [0, 1, shift[1]]]), (w, h),
                           flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    return noisy, _u8(moved + (noisy.astype(np.float32) - clean.astype(np.float32)))


def static_tracks(out0: np.ndarray, out1: np.ndarray, shift: tuple[float, float] = SHIFT, max_corners: int = 100,
                  min_distance: float = 8.0) -> dict:
    """Track ``out0``'s corners into ``out1`` (uint8) against the true motion ``shift``."""
    import cv2

    for a in (out0, out1):
        if a.ndim != 2 or a.dtype != np.uint8:
            raise TidyError(f"static_tracks: uint8 [H, W] images needed, got {a.dtype} {a.shape}")
    h, w = out0.shape
    pts = cv2.goodFeaturesToTrack(out0, max_corners, 0.01, min_distance, blockSize=3)
    if pts is None:
        return {"static_share": float("nan"), "error_px": float("nan"), "tracks": 0}
    pts = pts.reshape(-1, 2)
    s = np.asarray(shift, np.float32)
    m = 12 + int(np.ceil(np.abs(s).max()))
    keep = (pts[:, 0] >= m) & (pts[:, 0] < w - m) & (pts[:, 1] >= m) & (pts[:, 1] < h - m)
    pts = np.ascontiguousarray(pts[keep], np.float32)
    if len(pts) == 0:
        return {"static_share": float("nan"), "error_px": float("nan"), "tracks": 0}
    p1, st, _ = cv2.calcOpticalFlowPyrLK(out0, out1, pts.reshape(-1, 1, 2), None, winSize=(21, 21), maxLevel=3,
                                         criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.01))
    p1 = p1.reshape(-1, 2)
    ok = st.reshape(-1).astype(bool)
    moved = np.linalg.norm(p1 - pts, axis=1)
    err = np.linalg.norm(p1 - (pts + s), axis=1)
    err[~ok] = np.inf
    static = ok & (moved < 0.25 * float(np.linalg.norm(s)))
    return {"static_share": float(np.mean(static)), "error_px": float(np.median(err)), "tracks": int(len(pts))}
