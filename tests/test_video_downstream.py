"""The temporal-TIDY claim downstream, on stereo depth (deterministic: no RANSAC seeds, so no trial
spread to hide behind), on the project's own camera model and on the independent family
(harness.datasets.indep_camera, written apart from tidy/noise.py, never trained on).

Each comparison includes the same variant with its temporal state disabled (the pattern estimate
re-learnt from every single frame: ``time_constant = pixel_time_constant = 1``), so a single-frame
method cannot pass these tests.
"""

from __future__ import annotations

import pytest

import harness
from harness.datasets.synthetic import SyntheticSequence
from harness.pipeline import VariantSpec, load_pipeline

# Both network generations: TIDY-lite v1 (variants tidy_v1 / tidy_video_v1, weights lite.pt) and
# TIDY-lite v2 (variants tidy / tidy_video, weights lite2.pt).
VARIANTS = ["destripe", "tidy", "tidy_v1", "fpn_video", "tidy_video", "tidy_video_v1", "tidy_video_nostate",
            "tidy_video_v1_nostate", "clean"]


def _depth(noise: str):
    cfg = load_pipeline("depth")
    for base in ("tidy_video", "tidy_video_v1"):
        cfg.variants[base + "_nostate"] = VariantSpec(
            "tidy_video", {**cfg.variants[base].params, "time_constant": 1, "pixel_time_constant": 1,
                           "warmup_frames": 0})  # fmt: skip
    seq = SyntheticSequence("corridor", "circle", frames=60, noise=noise, width=320, height=256, stereo=True)
    res = harness.run(cfg, seq, variants=VARIANTS, sinks=False)
    return {v: res.variants[v].metrics for v in VARIANTS}


@pytest.fixture(scope="module")
def own():
    return _depth("indoor_severe")


@pytest.fixture(scope="module")
def independent():
    return _depth("indep_v1")


def test_tidy_video_beats_single_frame_methods_and_its_stateless_self(own):
    # measured (v1 network): AbsRel tidy_video_v1 0.094, tidy_v1 0.126, fpn_video 0.129,
    # stateless 0.165, destripe 0.319
    a = {v: m["abs_rel"] for v, m in own.items()}
    for other in ("destripe", "tidy_v1", "fpn_video", "tidy_video_v1_nostate"):
        assert a["tidy_video_v1"] < 0.92 * a[other], (other, a)
    assert own["tidy_video_v1"]["density"] > own["tidy_v1"]["density"]
    assert own["tidy_video_v1"]["flicker"] < own["tidy_v1"]["flicker"]
    # v2 (shipped lite2.pt, measured): tidy_video 0.098 against its stateless self 0.165.
    # Single-frame v2 is within 2 % here (0.096): no temporal claim against it on this family.
    assert a["tidy_video"] < 0.85 * a["tidy_video_nostate"], a
    assert own["tidy_video"]["density"] > own["tidy_video_nostate"]["density"]


def test_on_the_independent_family_the_pattern_estimate_carries_the_gain(independent):
    # measured (v1 network): AbsRel tidy_video_v1 0.093, fpn_video 0.098, tidy_v1 0.147, stateless 0.201,
    # destripe 0.311
    a = {v: m["abs_rel"] for v, m in independent.items()}
    for other in ("destripe", "tidy_v1", "tidy_video_v1_nostate"):
        assert a["tidy_video_v1"] < 0.9 * a[other], (other, a)
    assert a["fpn_video"] < 0.9 * a["tidy_v1"]  # the temporal estimate alone already beats single-frame TIDY v1
    assert independent["tidy_video_v1"]["a1"] >= independent["fpn_video"]["a1"]
    assert independent["tidy_video_v1"]["flicker"] < min(independent["tidy_v1"]["flicker"],
                                                         independent["fpn_video"]["flicker"])
    # v2 (shipped lite2.pt, measured): tidy_video 0.083, fpn_video 0.098, single-frame tidy 0.103,
    # stateless 0.192. With the registered estimate (tidy.video: the wide column offsets fitted to
    # registered differences) the temporal path beats single-frame v2 here; the high-pass estimate
    # alone (tidy_video_hp) gives 0.100 against 0.103, no claim.
    for other in ("destripe", "fpn_video", "tidy_video_nostate", "tidy"):
        assert a["tidy_video"] < 0.9 * a[other], (other, a)


def test_v2_generalises_better_than_v1_on_the_independent_family(independent, own):
    """Single-frame TIDY-lite v2 against v1 on the noise family written apart from both generators:
    AbsRel 0.103 against 0.147 (stage 3 weights; on the project's own camera model, where v1's
    training family is, 0.096 against 0.127)."""
    a = {v: m["abs_rel"] for v, m in independent.items()}
    assert a["tidy"] < 0.85 * a["tidy_v1"], a
    assert independent["tidy"]["a1"] > independent["tidy_v1"]["a1"] + 0.02
    assert own["tidy"]["abs_rel"] < 0.85 * own["tidy_v1"]["abs_rel"]


def test_each_stereo_camera_keeps_its_own_pattern_state(monkeypatch):
    """The right camera's pattern is not the left one's: the runner gives a stateful denoiser a second
    instance for the right stream (one shared instance would mix both cameras' patterns)."""
    import harness.runner as runner

    seen = {}
    orig = runner.FrameStream.__init__

    def spy(self, plan, branches):
        orig(self, plan, branches)
        seen.update(left=branches.denoisers["fpn_video"], right=self.right_denoisers["fpn_video"])

    monkeypatch.setattr(runner.FrameStream, "__init__", spy)
    seq = SyntheticSequence("corridor", "circle", frames=20, noise="indoor_severe", width=160, height=128, stereo=True)
    harness.run("depth", seq, variants=["fpn_video"], sinks=False)
    left, right = seen["left"].fpn, seen["right"].fpn
    assert seen["left"] is not seen["right"] and left.updates > 5 and right.updates > 5
    assert abs(float(((left.col - left.col.mean()) * (right.col - right.col.mean())).mean())) < 0.5 * float(left.col.std() * right.col.std())


@pytest.mark.slow
def test_tio_on_a_strong_static_pattern_the_temporal_estimate_beats_single_frame_tidy():
    """Odometry on a camera whose static stripes dominate (640x512, pattern x3, 200 frames at 20 Hz,
    distorted), 5 perturbation trials. What holds on OpenCV's own paths and with AVX2/FMA3 off
    (bench/README.md, "No harm after the pattern correction"): the temporal pattern estimate, alone
    (fpn_video) or before TIDY (tidy_video), beats single-frame TIDY with separate bands (ATE
    fpn_video 0.024-0.072 and tidy_video 0.045-0.064 over 7 trials against tidy 0.341-1.125
    plainly; 0.039-0.087 and 0.035-0.071 against 0.279-1.395 with SSE4); without its state it
    cannot track at all. The destriper before TIDY (destripe_tidy), a single-frame method, also
    beats TIDY alone with separate bands (0.044-0.108 plainly, 0.043-0.166 with SSE4): what TIDY
    leaves of a strong pattern's whole-column offsets is what costs the odometry. Against the
    single-frame destriper the bands overlap on both paths: no ATE result, so none is claimed. The
    share of static tracks is lower with tidy_video than with tidy in every SSE4 trial, but plainly
    one trial of five reaches tidy's lowest (0.0267 against 0.0266): not claimed either."""
    cfg = load_pipeline("tio")
    # without its state: every part re-learnt from the frame alone (no registration either: that
    # reads the previous frame)
    nostate = {"time_constant": 1, "pixel_time_constant": 1, "warmup_frames": 0, "register": False,
               "block_gate": True}
    cfg.variants["fpn_video_nostate"] = VariantSpec("fpn_video", nostate)
    seq = SyntheticSequence("atrium", "eight", frames=200, noise="indoor_severe", pattern_gain=3, distortion=True,
                            fps=20.0)
    names = ["tidy", "fpn_video", "fpn_video_nostate", "tidy_video", "destripe_tidy"]
    res = harness.run(cfg, seq, variants=names, trials=5, sinks=False).variants
    m = {v: r.metrics for v, r in res.items()}
    for v in ("fpn_video", "tidy_video", "destripe_tidy"):
        assert not m[v]["failed"] and m[v]["ate_hi"] < m["tidy"]["ate_lo"], (v, m[v], m["tidy"])
    assert m["fpn_video_nostate"]["failed"] and m["fpn_video_nostate"]["n_failed"] == 5


def _apart_worse(res, a: str, b: str, key: str, higher_is_better: bool) -> bool:
    """Whether every working trial of variant ``a`` is worse in ``key`` than every one of ``b``: the
    trial bands lie apart, ``a``'s on the worse side."""
    va, vb = ([t[key] for t in res[v].trials if not t["failed"]] for v in (a, b))
    return max(va) < min(vb) if higher_is_better else min(va) > max(vb)


@pytest.mark.slow
def test_tio_after_the_pattern_correction_the_network_costs_the_tracker_nothing():
    """Odometry on a camera whose static stripes dominate and whose temporal noise is a quarter of the
    preset's (640x512, pattern x3, temporal x0.25, 200 frames at 20 Hz, distorted), 5 perturbation
    trials: once the estimate removed the pattern the frames are nearly clean, and a network that
    smooths them costs the tracker. Temporal TIDY (v2) is no worse than the estimate alone or
    single-frame TIDY, the trial bands apart, in ATE, in mean track length or in the share of inliers.
    The same check fails for the v1 network, whose tracks are shorter outside the bands. Measured (min-max over
    5 trials, plain / with AVX2,FMA3 off): ATE fpn_video 0.031-0.067 / 0.043-0.055, tidy_video
    0.051-0.061 / 0.027-0.047, tidy_video_v1 0.048-0.076 / 0.040-0.074, tidy 0.27-1.75 / 0.34-0.61;
    mean track length fpn_video 9.34-9.51 / 9.47-9.63, tidy_video 9.45-9.63 / 9.54-9.82, tidy_video_v1
    6.99-7.39 / 7.05-7.28 frames."""
    seq = SyntheticSequence("atrium", "eight", frames=200, noise="indoor_severe", pattern_gain=3, temporal_gain=0.25,
                            distortion=True, fps=20.0)
    names = ["tidy", "fpn_video", "tidy_video", "tidy_video_v1"]
    res = harness.run(load_pipeline("tio"), seq, variants=names, trials=5, sinks=False).variants
    checks = (("ate_rmse", False), ("mean_track_length", True), ("inlier_ratio", True))
    for other in ("fpn_video", "tidy"):
        assert not res["tidy_video"].metrics["failed"]
        for key, higher in checks:
            assert not _apart_worse(res, "tidy_video", other, key, higher), (other, key, res["tidy_video"].metrics)
    # the simplest alternative, the v1 network after the same correction, fails this test
    assert any(_apart_worse(res, "tidy_video_v1", "fpn_video", key, higher) for key, higher in checks)
    assert _apart_worse(res, "tidy_video_v1", "fpn_video", "mean_track_length", True)


def test_the_runner_hands_a_temporal_denoiser_the_gyro_rotation(monkeypatch):
    """With an IMU the runner passes each frame's gyro rotation in pixels (the first frame: none);
    without one it passes None, and the image alone decides."""
    import tidy.video as video

    seen: list = []
    orig = video.FpnEstimator.step

    def spy(self, frame, moving=None, rotation_px=None):
        seen.append(rotation_px)
        return orig(self, frame, moving=moving, rotation_px=rotation_px)

    monkeypatch.setattr(video.FpnEstimator, "step", spy)
    seq = SyntheticSequence("corridor", "circle", frames=12, noise="indoor_severe", width=160, height=128)
    harness.run("vo", seq, variants=["fpn_video"], sinks=False)
    assert seen[0] is None and all(isinstance(r, float) for r in seen[1:]) and len(seen) == 12
    # the circle turns the view 0.4-1.2 px a frame at this size
    assert 0.2 < min(seen[1:]) and max(seen[1:]) < 5.0, seen
    seen.clear()
    monkeypatch.setattr(SyntheticSequence, "has_imu", False)
    harness.run("vo", seq, variants=["fpn_video"], sinks=False)
    assert seen and all(r is None for r in seen)
