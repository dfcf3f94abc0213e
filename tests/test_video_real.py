"""Temporal TIDY on real thermal content (tidy.video_real's streams; skipped without the real data).

A window panning over a real frame, and real still-camera sequences with smoke, a helicopter and
people moving, each with a static pattern and temporal noise added (tidy.noise.video_pattern,
never trained on). Each claim fails for the simplest alternative: single-frame TIDY and the pattern
estimate alone for the temporal gain, a gate always open for the still cameras, a gate always shut
for the low-contrast pan.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import missing_data

from tidy.noise.video_pattern import add_noise
from tidy.video import FpnEstimator, VideoDenoiser
from tidy.video_real import pan_frames, psnr, still_frames


@pytest.fixture(scope="module")
def den():
    from tidy.denoiser import Denoiser

    return Denoiser.from_pretrained("lite2")


def _frame(shared_thermal: Path, folder: str, index: int = 0) -> np.ndarray:
    import cv2

    files = sorted((shared_thermal / "clean" / folder).glob("*.png"))
    if len(files) <= index:
        missing_data(f"no clean/{folder} images")
    return cv2.imread(str(files[index]), cv2.IMREAD_GRAYSCALE)


def _scores(fn, noisy, clean, start: int = 20) -> tuple[float, float]:
    """Mean PSNR of ``fn``'s output over the warm-up frames and over the frames from ``start`` on."""
    ps = [psnr(fn(x), c) for x, c in zip(noisy, clean)]
    return float(np.mean(ps[:start])), float(np.mean(ps[start:]))


def test_on_a_real_pan_the_temporal_path_beats_single_frame_tidy_and_the_estimate_alone(shared_thermal, den):
    clean = pan_frames(_frame(shared_thermal, "roadscene"), n=40)
    noisy = add_noise(clean, seed=100, sigma=4.0)
    warm_t, tidy = _scores(den, noisy, clean)
    warm_v, video = _scores(VideoDenoiser(den), noisy, clean)
    _, fpn = _scores(VideoDenoiser(None), noisy, clean)
    # a 0.5 dB margin over each part alone: more than a frame-to-frame difference of the mean PSNR
    assert video > tidy + 0.5 and video > fpn + 0.5, (video, tidy, fpn)
    assert warm_v > warm_t - 0.1, (warm_v, warm_t)  # the warm-up costs nothing


def test_the_gate_opens_on_a_real_low_contrast_pan_and_stays_shut_on_real_still_cameras(shared_thermal, den):
    pan = add_noise(pan_frames(_frame(shared_thermal, "infrared100"), n=40, contrast=0.3), seed=100, sigma=8.0)
    est = FpnEstimator()
    for x in pan:
        est.step(x)
    assert est.updates >= 20, est.updates  # most of the 39 moving frames (the block gate alone cannot see this pan)
    for name in ("tno_fire", "tno_fire_heli"):
        if not (shared_thermal / "seq" / name).is_dir():
            missing_data(f"no seq/{name}")
        frames = add_noise(still_frames(shared_thermal, name), seed=100, sigma=4.0)
        v, opened = VideoDenoiser(den), 0
        for x in frames[:-2]:
            v.correct(x)
            opened += int(v.fpn.moving)
        assert opened == 0 and v.fpn.updates == 0, (name, opened)
        for x in frames[-2:]:
            np.testing.assert_array_equal(v(x), den(x))  # no burn-in: exactly single-frame TIDY
