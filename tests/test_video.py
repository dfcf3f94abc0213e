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


def _wide_pattern(seed: int = 3) -> np.ndarray:
    """Column offsets mostly wider than the high-pass filter (a 1/f-like profile) plus a little
    fine structure: what a high-pass estimate cannot see."""
    r = np.random.default_rng(seed)
    wide = cv2.GaussianBlur(r.normal(0, 1, (1, W)).astype(np.float32), (0, 0), 6).ravel()
    fine = r.normal(0, 1.5, W)
    return (np.repeat((12.0 * wide / wide.std() + fine)[None, :], H, axis=0)).astype(np.float32)


def test_the_registered_fit_learns_column_offsets_wider_than_the_high_pass_filter():
    frames = _stream(120, _wide_pattern())
    pattern = _wide_pattern()
    err = {}
    for name, cfg in (("profiles", FpnConfig()), ("high-pass only", FpnConfig(register_profiles=False))):
        est = FpnEstimator(cfg)
        for noisy, _ in frames:
            est.step(noisy)
        e = est.pattern() - pattern
        e -= e.mean()
        col = e.mean(axis=0)
        col -= np.polyval(np.polyfit(np.arange(W), col, 1), np.arange(W))  # mean and slope show in no difference
        err[name] = float(col.std())
        assert est.registered > 60
    # the registered profiles recover the wide part of the column pattern the high-pass cannot see
    assert err["profiles"] < 0.25 * err["high-pass only"], err


def _low_contrast_pan(n: int, still: bool = False, seed: int = 5, w: int = 240, h: int = 180):
    """A low-contrast pan (the canvas at half its contrast) under strong temporal noise, or, with
    ``still``, the camera standing still while a warm blob crosses the frame."""
    canvas = _scene(seed)
    canvas = 120 + 0.5 * (canvas - canvas.mean())
    r = np.random.default_rng(seed)
    rp = np.random.default_rng(1)
    pattern = rp.normal(0, 10, w)[None, :] + rp.normal(0, 3, h)[:, None] + rp.normal(0, 2, (h, w))
    yy, xx = np.mgrid[0:h, 0:w]
    out = []
    for k in range(n):
        x, y = (20.0, 20.0) if still else (20.0 + 2.5 * k, 20.0 + 0.8 * k)
        clean = cv2.warpAffine(canvas, np.float32([[1, 0, -x], [0, 1, -y]]), (w, h), flags=cv2.INTER_LINEAR)
        if still:
            clean = clean + 25.0 * np.exp(-(((xx - 10 - 4 * k) / 15.0) ** 2 + ((yy - h / 2) / 25.0) ** 2))
        out.append(np.clip(np.rint(clean + pattern + r.normal(0, 6, (h, w))), 0, 255).astype(np.uint8))
    return out


def _opened(frames, cfg: FpnConfig = FpnConfig(), moving=None) -> int:
    est = FpnEstimator(cfg)
    for x in frames:
        est.step(x, moving=moving)
    return est.updates


def test_the_gate_opens_on_a_low_contrast_pan_and_stays_shut_for_a_moving_object():
    pan, still = _low_contrast_pan(40), _low_contrast_pan(40, still=True)
    # the registered gate: most pan frames open it, no still one does
    assert _opened(pan) >= 25 and _opened(still) == 0
    # the block gate alone cannot see this pan; a gate always open burns the still scene in
    assert _opened(pan, FpnConfig(register=False, block_gate=True)) <= 5
    assert _opened(still, moving=True) == 40


def test_a_gyro_vetoes_and_forces_the_gate():
    pan = _low_contrast_pan(30)
    est = FpnEstimator(FpnConfig())
    for x in pan:
        est.step(x, rotation_px=0.1)  # the gyro says still: a moving scene alone does not update
    assert est.updates == 0
    frames = _stream(20, _pattern())
    est = FpnEstimator(FpnConfig(register=False))
    for x, _ in frames:
        est.step(x, rotation_px=2.0)  # the gyro says the view turned: update without a registered shift
    assert est.updates == 20


def test_an_estimate_that_holds_more_scene_than_pattern_is_not_applied():
    """Forced updates on a still camera burn the scene into the estimate. Where the real pattern is
    faint, the burn-in is most of the estimate: the registered frames after it show it adds more than
    it removes, so VideoDenoiser passes frames through while it re-learns. Where the pattern is
    strong the same burn-in is a small part, and the estimate stays applied."""
    def after_burn_in(scale: float):
        frames = _stream(140, _pattern() * scale, static=range(0, 120))
        v = VideoDenoiser(None, FpnConfig(pixel_time_constant=30, time_constant=30))
        for noisy, _ in frames[:120]:
            v(noisy, moving=True)
        assert v.fpn.updates == 120 and v.fpn.checks == 0 and v.fpn.converged  # nothing has checked it yet
        outs = [(v(noisy), noisy) for noisy, _ in frames[120:128]]
        return v.fpn, outs
    faint, outs = after_burn_in(0.1)
    # a faint pattern: the burnt-in estimate adds energy (ratio above 1); a strong one: it removes most
    assert faint.checks >= 2 and faint.check_ratio > 1.1 and not faint.converged, (faint.checks, faint.check_ratio)
    np.testing.assert_array_equal(*outs[-1])  # passed through, not "corrected" with the burnt-in scene
    strong, outs = after_burn_in(1.0)
    assert strong.checks >= 2 and strong.check_ratio < 0.5 and strong.converged, (strong.checks, strong.check_ratio)
    assert not np.array_equal(*outs[-1])
