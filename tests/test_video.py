"""Temporal TIDY (tidy.video): the fixed pattern is learnt from moving frames, and each claim is checked
against the simplest alternative that lacks the temporal state (the estimator reset every frame, no
correction, the single-frame destriper)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from tidy.classical import get as classical
from tidy.errors import TidyError
from tidy.video import FpnConfig, FpnEstimator, VideoDenoiser

H, W = 96, 128


def _scene(seed: int = 0, size: int = 400) -> np.ndarray:
    """A large textured canvas (blobs, edges, fine texture) the camera pans over."""
    r = np.random.default_rng(seed)
    img = cv2.GaussianBlur(r.normal(0, 1, (size, size)).astype(np.float32), (0, 0), 6) * 120
    img += cv2.GaussianBlur(r.normal(0, 1, (size, size)).astype(np.float32), (0, 0), 1.5) * 12
    for _ in range(40):
        y, x, s = r.integers(0, size, 3)
        img[y : y + 8 + s % 20, x : x + 8 + s % 25] += r.uniform(-40, 40)
    return img + 120


def _pattern(seed: int = 1) -> np.ndarray:
    r = np.random.default_rng(seed)
    p = r.normal(0, 10, W)[None, :] + r.normal(0, 3, H)[:, None] + r.normal(0, 2, (H, W))
    hot = r.choice(H * W, 12, replace=False)
    p.flat[hot] += r.choice([-60, 60], 12)
    return p.astype(np.float32)


def _stream(n: int, pattern, static: range = range(0), seed: int = 2, speed: float = 2.0):
    """``n`` (noisy uint8, clean float) frames panning over the canvas; frames in ``static`` stand still.
    ``pattern`` is an array or a function of the frame index."""
    canvas = _scene()
    r = np.random.default_rng(seed)
    pos = np.array([100.0, 100.0])
    out = []
    for k in range(n):
        if k not in static:
            pos += speed * np.array([math.cos(k / 40.0), math.sin(k / 25.0)])
        M = np.float32([[1, 0, -pos[0]], [0, 1, -pos[1]]])
        clean = cv2.warpAffine(canvas, M, (W, H), flags=cv2.INTER_LINEAR)
        p = pattern(k) if callable(pattern) else pattern
        noisy = np.clip(np.rint(clean + p + r.normal(0, 2, (H, W))), 0, 255).astype(np.uint8)
        out.append((noisy, np.clip(clean, 0, 255)))
    return out


def _hp_error(img, clean) -> float:
    """RMS of the high-pass part of (image - clean): the fixed pattern and noise, not the scene's tone."""
    e = np.asarray(img, np.float32) - clean
    return float(np.sqrt(np.mean((e - cv2.blur(e, (9, 9))) ** 2)))


def _run(est_or_fn, frames, start: int):
    errs = []
    for k, (noisy, clean) in enumerate(frames):
        y = est_or_fn(noisy)
        if k >= start:
            errs.append(_hp_error(y, clean))
    return float(np.mean(errs))


def test_learns_the_pattern_where_single_frame_methods_cannot():
    frames = _stream(200, _pattern())
    est = FpnEstimator(FpnConfig())
    temporal = _run(est.step, frames, 100)
    raw = _run(lambda x: x, frames, 100)
    memoryless = FpnEstimator(FpnConfig())

    def single(x):  # the same estimator without its temporal state
        memoryless.reset()
        memoryless.step(x, moving=True)
        return memoryless.step(x, moving=False)

    one_frame = _run(single, frames, 100)
    destripe = _run(classical("destripe"), frames, 100)
    noise_floor = 2.0  # the temporal noise's own high-pass RMS: no method can go below it
    assert temporal < 0.45 * raw, (temporal, raw)
    assert temporal < 1.15 * noise_floor, temporal  # the pattern is essentially gone
    assert min(one_frame, destripe) > 1.3 * noise_floor, (one_frame, destripe)  # not without the state
    assert est.converged and est.jumps == 0 and est.updates >= 170  # of 199 moving frames (some pan slowly)


def test_a_static_stretch_does_not_burn_in_the_scene():
    frames = _stream(260, _pattern(), static=range(0, 150))
    gated = FpnEstimator(FpnConfig())
    forced = FpnEstimator(FpnConfig())  # the gate switched off: "moving" on every frame
    for k, (noisy, _) in enumerate(frames[:150]):
        gated.step(noisy)
        forced.step(noisy, moving=True)
    assert gated.updates == 0 and not gated.converged  # never moved: nothing learnt, nothing applied
    still = frames[0][1]
    ghost = lambda est: abs(np.corrcoef((est.pattern()).ravel(), (still - cv2.blur(still, (9, 9))).ravel())[0, 1])  # noqa: E731
    assert ghost(forced) > 0.3  # without the gate the static scene is in the estimate
    for noisy, _ in frames[150:]:
        gated.step(noisy)
    assert gated.converged and ghost(gated) < 0.15, ghost(gated)
    assert _run(gated.correct, frames[240:], 0) < 0.5 * _run(lambda x: x, frames[240:], 0)


def test_follows_drift_and_reconverges_after_a_jump():
    base, other = _pattern(1), _pattern(7)

    def drifting(k):  # slow drift, then a flat-field correction re-draws the pattern at frame 200
        return base * (1 + k / 300.0) if k < 200 else other

    frames = _stream(320, drifting)
    est = FpnEstimator(FpnConfig())
    no_jumps = FpnEstimator(FpnConfig(jump_ratio=1e9))
    errs, errs_nj = [], []
    for noisy, clean in frames:
        errs.append(_hp_error(est.step(noisy), clean))
        errs_nj.append(_hp_error(no_jumps.step(noisy), clean))
    raw = [_hp_error(n, c) for n, c in frames]
    assert np.mean(errs[150:200]) < 0.45 * np.mean(raw[150:200])  # drift followed (pattern grew by 50 %)
    assert est.jumps >= 1 and no_jumps.jumps == 0
    settled = np.mean(errs[150:200])
    conv = next(k for k in range(200, 320) if errs[k] < 1.5 * settled) - 200
    conv_nj = next((k for k in range(200, 320) if errs_nj[k] < 1.5 * settled), 320) - 200
    assert conv <= 30 and conv < conv_nj, (conv, conv_nj)


def test_state_saves_loads_and_resets(tmp_path):
    frames = _stream(80, _pattern())
    a = VideoDenoiser(None)
    for noisy, _ in frames[:50]:
        a(noisy)
    path = a.save(tmp_path / "fpn.npz")
    b = VideoDenoiser(None)
    b.load(path)
    for noisy, _ in frames[50:]:
        np.testing.assert_array_equal(a(noisy), b(noisy))
    a.reset()
    assert a.fpn.pattern() is None and a.fpn.updates == 0
    np.testing.assert_array_equal(a(frames[0][0]), frames[0][0])  # warm-up: passes through
    with pytest.raises(TidyError, match="not a saved FPN state"):
        b.load(tmp_path / "missing.npz")


def test_dtypes_warmup_and_errors():
    frames = _stream(12, _pattern())
    v = VideoDenoiser(None, FpnConfig(warmup_frames=5))
    outs = [v(n) for n, _ in frames]
    assert all(o.dtype == np.uint8 and o.shape == (H, W) for o in outs)
    np.testing.assert_array_equal(outs[0], frames[0][0])  # before warm-up: the frame itself
    assert not np.array_equal(outs[-1], frames[-1][0])
    v16 = VideoDenoiser(None)
    raw = (frames[0][0].astype(np.uint16) * 16 + 3000)
    assert v16(raw).dtype == np.uint16
    with pytest.raises(TidyError, match="frame is 64x48"):
        v16(np.zeros((48, 64), np.uint16))
    with pytest.raises(TidyError, match=r"expected an \[H, W\]"):
        FpnEstimator().step(np.zeros((2, 3, 4), np.uint8))
    with pytest.raises(TidyError, match="smooth_px"):
        FpnConfig(smooth_px=4)


def test_deterministic_and_denoiser_called_on_the_corrected_frame():
    frames = _stream(30, _pattern())
    seen = []

    def fake(x):
        seen.append(x.copy())
        return x

    a, b = VideoDenoiser(fake), VideoDenoiser(None)
    for noisy, _ in frames:
        out_a, out_b = a(noisy), b(noisy)
        np.testing.assert_array_equal(out_a, out_b)
    np.testing.assert_array_equal(seen[-1], out_b)
