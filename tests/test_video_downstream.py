"""The temporal-TIDY claim downstream, on stereo depth (deterministic: no RANSAC seeds, so no trial
spread to hide behind), on the project's own camera model and on the independent family
(tidy.noise.independent, written apart from the training families, never trained on).

Each comparison includes the same variant with its temporal state disabled (the pattern estimate
re-learnt from every single frame: ``time_constant = pixel_time_constant = 1``), so a single-frame
method cannot pass these tests.
"""

from __future__ import annotations

import pytest

import harness
from harness.datasets.synthetic.sequence import SyntheticSequence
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


@pytest.mark.slow
def test_tidy_video_beats_single_frame_methods_and_its_stateless_self(own):
    # v1 network: the temporal path beats every single-frame method and its stateless self
    a = {v: m["abs_rel"] for v, m in own.items()}
    for other in ("destripe", "tidy_v1", "fpn_video", "tidy_video_v1_nostate"):
        assert a["tidy_video_v1"] < 0.92 * a[other], (other, a)
    assert own["tidy_video_v1"]["density"] > own["tidy_v1"]["density"]
    assert own["tidy_video_v1"]["flicker"] < own["tidy_v1"]["flicker"]
    # v2 (shipped lite2.pt): the claim is against its stateless self; single-frame v2 is not part
    # of it on this family.
    assert a["tidy_video"] < 0.85 * a["tidy_video_nostate"], a
    assert own["tidy_video"]["density"] > own["tidy_video_nostate"]["density"]


@pytest.mark.slow
def test_on_the_independent_family_the_pattern_estimate_carries_the_gain(independent):
    # v1 network: the temporal path beats the single-frame methods and its stateless self
    a = {v: m["abs_rel"] for v, m in independent.items()}
    for other in ("destripe", "tidy_v1", "tidy_video_v1_nostate"):
        assert a["tidy_video_v1"] < 0.9 * a[other], (other, a)
    assert a["fpn_video"] < 0.9 * a["tidy_v1"]  # the temporal estimate alone already beats single-frame TIDY v1
    assert independent["tidy_video_v1"]["a1"] >= independent["fpn_video"]["a1"]
    assert independent["tidy_video_v1"]["flicker"] < min(independent["tidy_v1"]["flicker"],
                                                         independent["fpn_video"]["flicker"])
    # v2 (shipped lite2.pt): with the registered estimate (tidy.video: the wide column offsets fitted
    # to registered differences) the temporal path beats single-frame v2 too; the high-pass estimate
    # alone (tidy_video_hp) is not part of the claim.
    for other in ("destripe", "fpn_video", "tidy_video_nostate", "tidy"):
        assert a["tidy_video"] < 0.9 * a[other], (other, a)


@pytest.mark.slow
def test_v2_generalises_better_than_v1_on_the_independent_family(independent, own):
    """Single-frame TIDY-lite v2 against v1 on the noise family written apart from both generators:
    AbsRel more than 15 % lower and delta1 higher; on the project's own camera model, where v1's
    training family is, AbsRel more than 15 % lower too."""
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


def _trials(res, v: str, key: str, higher_is_better: bool) -> list:
    """Variant ``v``'s per-trial ``key`` as lower-is-better values for :mod:`harness.eval.compare`
    (a higher-is-better metric as its reciprocal; a failed trial as None, ranked worst)."""
    return [None if t["failed"] else (1.0 / t[key] if higher_is_better else t[key]) for t in res[v].trials]


@pytest.mark.slow
def test_tio_on_a_strong_static_pattern_the_temporal_estimate_beats_single_frame_tidy():
    """Odometry on a camera whose static stripes dominate (640x512, pattern x3, 200 frames at 20 Hz,
    distorted), 5 perturbation trials. The temporal pattern estimate, alone (fpn_video) or before
    TIDY (tidy_video), beats single-frame TIDY in ATE, and so does the destriper before TIDY
    (destripe_tidy), a single-frame method: what TIDY leaves of a strong pattern's whole-column
    offsets is what costs the odometry. Each is a verdict of the exact rank test at 0.05, Holm over
    the three comparisons (harness.eval.compare). Without its state the estimate cannot track at all."""
    from harness.eval.compare import compare_variants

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
    ate = {v: _trials(res, v, "ate_rmse", False) for v in names}
    comps = compare_variants(ate, [(v, "tidy") for v in ("fpn_video", "tidy_video", "destripe_tidy")])
    for c in comps:
        assert c.verdict == "a better", c.text()
    assert res["fpn_video_nostate"].metrics["failed"] and res["fpn_video_nostate"].metrics["n_failed"] == 5


@pytest.mark.slow
def test_tio_after_the_pattern_correction_the_network_costs_the_tracker_nothing():
    """Odometry on a camera whose static stripes dominate and whose temporal noise is a quarter of the
    preset's (640x512, pattern x3, temporal x0.25, 200 frames at 20 Hz, distorted), 5 perturbation
    trials: once the estimate removed the pattern the frames are nearly clean, and a network that
    smooths them costs the tracker. No comparison finds temporal TIDY (v2) worse than the estimate
    alone or single-frame TIDY in ATE, mean track length or the share of inliers (each an exact
    two-sided rank test at 0.05, uncorrected, so the claim is the harder one to pass; it is "not
    shown worse", not equivalence, which 5 trials cannot show). The same check fails for the v1
    network, whose tracks are shorter."""
    from harness.eval.compare import compare_trials

    seq = SyntheticSequence("atrium", "eight", frames=200, noise="indoor_severe", pattern_gain=3, temporal_gain=0.25,
                            distortion=True, fps=20.0)
    names = ["tidy", "fpn_video", "tidy_video", "tidy_video_v1"]
    res = harness.run(load_pipeline("tio"), seq, variants=names, trials=5, sinks=False).variants
    checks = (("ate_rmse", False), ("mean_track_length", True), ("inlier_ratio", True))

    def worse(a: str, b: str, key: str, higher: bool) -> bool:
        return compare_trials(_trials(res, a, key, higher), _trials(res, b, key, higher), (a, b)).verdict == "b better"

    assert not res["tidy_video"].metrics["failed"]
    for other in ("fpn_video", "tidy"):
        for key, higher in checks:
            assert not worse("tidy_video", other, key, higher), (other, key, res["tidy_video"].metrics)
    # the simplest alternative, the v1 network after the same correction, fails this test
    assert worse("tidy_video_v1", "fpn_video", "mean_track_length", True)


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
    # the circle turns the view by about a pixel a frame at this size
    assert 0.2 < min(seen[1:]) and max(seen[1:]) < 5.0, seen
    seen.clear()
    monkeypatch.setattr(SyntheticSequence, "has_imu", False)
    harness.run("vo", seq, variants=["fpn_video"], sinks=False)
    assert seen and all(r is None for r in seen)
