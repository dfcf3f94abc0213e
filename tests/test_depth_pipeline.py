"""The depth pipeline preset on a few small synthetic stereo frames, and the runner's right-image plumbing."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pytest

from harness.datasets.synthetic.sequence import SyntheticSequence
from harness.depth import base as depth_base
from harness.errors import HarnessError
from harness.pipeline import load_pipeline
from harness.runner import run
from harness.core.run_table import DEPTH_COLUMNS
from harness.stages import registry
from harness.core.run_types import FrameData
from harness.stages.base import Stage
from harness.stages.depth_stage import DepthFrame


@pytest.fixture(scope="module")
def stereo_seq():
    return SyntheticSequence(frames=4, stereo=True, width=160, height=128, seed=0)


def test_depth_preset_loads():
    cfg = load_pipeline("depth")
    assert [s.name for s in cfg.stages] == ["depth"]
    assert {"none", "tidy", "median", "bilateral", "destripe", "clean"} <= set(cfg.variants)
    assert cfg.stages[0].params["estimator"] == "stereo-sgbm"


def test_depth_pipeline_smoke(stereo_seq, tmp_path):
    res = run("depth", stereo_seq, variants=["none", "destripe", "clean"], max_frames=4, out=tmp_path,
              sink_params=None)  # fmt: skip
    assert res.n_frames == 4
    for name, v in res.variants.items():
        m = v.metrics
        assert m["depth_frames"] == 1  # every_n = 5: frame 0 only
        assert m["median_scaling"] is False and m["max_depth"] == 10.0
        for k in ("abs_rel", "sq_rel", "rmse", "rmse_log", "a1", "a2", "a3", "density"):
            assert np.isfinite(m[k]), (name, k)
        assert 0.0 < m["density"] <= 1.0
    # the noise-free oracle beats the noisy input by a wide margin even at 160x128
    assert res.variants["clean"].metrics["abs_rel"] < 0.5 * res.variants["none"].metrics["abs_rel"]
    assert res.variants["clean"].metrics["a1"] > res.variants["none"].metrics["a1"] + 0.2
    table = res.table()
    assert "AbsRel" in table and "d<1.25^3" in table and "ATE" not in table
    saved = json.loads((res.out_dir / "metrics.json").read_text())
    assert saved["variants"]["clean"]["abs_rel"] == pytest.approx(res.variants["clean"].metrics["abs_rel"])
    assert [c[0] for c in DEPTH_COLUMNS][:7] == ["abs_rel", "sq_rel", "rmse", "rmse_log", "a1", "a2", "a3"]


def test_depth_stage_needs_a_stereo_sequence():
    mono = SyntheticSequence(frames=2, stereo=False, width=64, height=48)
    with pytest.raises(HarnessError, match="needs a stereo sequence"):
        run("depth", mono, variants=["none"], max_frames=1)


# --- the runner's right-image plumbing, seen by a probe stage -----------------------------------


@dataclass
class ProbeConfig:
    pass


SEEN: dict[str, list] = {}


class RightProbe(Stage):
    name = "right_probe"
    Config = ProbeConfig
    needs_right = True

    def process(self, fd: FrameData) -> None:
        SEEN.setdefault(self.ctx.variant, []).append((fd.input8, fd.image8, fd.right8, fd.frame))


class LeftProbe(RightProbe):
    name = "left_probe"
    needs_right = False


def _probe_pipeline(tmp_path, stage):
    import yaml

    path = tmp_path / f"{stage}.yaml"
    path.write_text(yaml.safe_dump({
        "name": "probe", "stages": [{"name": stage}], "trials": 1, "default_variants": ["none"],
        "variants": {"none": {"denoiser": "none"}, "median": {"denoiser": "median", "params": {"ksize": 5}},
                     "clean": {"denoiser": "oracle_clean"}},
    }))  # fmt: skip
    return path


def test_runner_denoises_the_right_image_with_the_variant(stereo_seq, tmp_path, monkeypatch):
    from tidy import classical
    from tidy.tonemap import fixed_range

    monkeypatch.setitem(registry.BUILTIN_STAGES, "right_probe", f"{__name__}:RightProbe")
    SEEN.clear()
    run(_probe_pipeline(tmp_path, "right_probe"), stereo_seq, variants=["none", "median", "clean"], max_frames=2)
    med = classical.get("median", ksize=5)
    fr0 = SEEN["none"][0][3]
    # the right stream shares the left's fixed range (from the first left frame)
    from harness.pipeline import TonemapSpec
    from harness.tonemapping import StreamToneMapper

    m = StreamToneMapper(TonemapSpec())
    m(fr0.image)
    lo, hi = m.range
    # the oracle's clean streams map with the clean left frame's own range (the noisy one clips them)
    mc = StreamToneMapper(TonemapSpec())
    mc(fr0.clean)
    clo, chi = mc.range
    assert (clo, chi) != (lo, hi)
    for (_, _, r_none, fr), (_, _, r_med, _), (_, _, r_clean, _) in zip(SEEN["none"], SEEN["median"], SEEN["clean"]):
        np.testing.assert_array_equal(r_none, fixed_range(fr.right, lo, hi))
        np.testing.assert_array_equal(r_med, med(fixed_range(fr.right, lo, hi)))
        np.testing.assert_array_equal(r_clean, fixed_range(fr.clean_right, clo, chi))
        assert r_none.dtype == np.uint8 and r_none.shape == fr.image.shape


def test_runner_leaves_right8_unset_unless_asked(stereo_seq, tmp_path, monkeypatch):
    monkeypatch.setitem(registry.BUILTIN_STAGES, "left_probe", f"{__name__}:LeftProbe")
    SEEN.clear()
    run(_probe_pipeline(tmp_path, "left_probe"), stereo_seq, variants=["none"], max_frames=1)
    assert SEEN["none"][0][2] is None


def test_runner_rejects_a_sequence_without_right_images(tmp_path, monkeypatch):
    monkeypatch.setitem(registry.BUILTIN_STAGES, "right_probe", f"{__name__}:RightProbe")
    mono = SyntheticSequence(frames=1, stereo=False, width=64, height=48)
    with pytest.raises(HarnessError, match="frame 0 has no right stereo image"):
        run(_probe_pipeline(tmp_path, "right_probe"), mono, variants=["none"], max_frames=1)


# --- a monocular estimator in the stage: no right image, median scaling on --------------------


@dataclass
class HalfConfig:
    pass


class HalfDepth(depth_base.DepthEstimator):
    """'Relative' depth: half the ground truth of the frame it was handed (set by the test)."""

    name = "half"
    Config = HalfConfig
    gt: np.ndarray | None = None

    def estimate(self, left, right, camera, stereo):
        assert right is None
        return 0.5 * HalfDepth.gt


def test_monocular_estimator_is_median_scaled(tmp_path, monkeypatch):
    import yaml

    monkeypatch.setitem(depth_base.BUILTIN_ESTIMATORS, "half", f"{__name__}:HalfDepth")
    seq = SyntheticSequence(frames=1, stereo=False, width=64, height=48, noise="clean")
    HalfDepth.gt = next(iter(seq.frames())).gt_depth
    path = tmp_path / "mono.yaml"
    path.write_text(yaml.safe_dump({"name": "mono", "stages": [{"name": "depth", "params": {"estimator": "half"}}],
                                    "variants": {"none": {"denoiser": "none"}}, "trials": 1,
                                    "default_variants": ["none"]}))  # fmt: skip
    seen = []
    orig = DepthFrame.__init__

    def spy(self, *a, **k):
        orig(self, *a, **k)
        seen.append(self)

    monkeypatch.setattr(DepthFrame, "__init__", spy)
    res = run(path, seq, variants=["none"])
    m = res.variants["none"].metrics
    assert m["median_scaling"] is True and m["abs_rel"] == pytest.approx(0.0, abs=1e-6) and m["a1"] == 1.0
    assert len(seen) == 1 and not seen[0].is_metric and seen[0].metrics.scale == pytest.approx(2.0)
