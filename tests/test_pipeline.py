"""Pipeline YAML -> typed config, validation messages, the stage and sink registries and the runner's plumbing."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

import numpy as np
import pytest
import yaml

from harness.core.sequence import CameraModel, Frame, Sequence, Trajectory
import harness.plugins
from harness.errors import HarnessError
from harness.pipeline import available_pipelines, load_pipeline
from harness.runner import run
from harness.sinks import registry as sink_registry
from harness.stages import registry
from harness.core.run_types import FrameData
from harness.stages.base import Stage, combine_trials


def _write(tmp_path, data) -> str:
    p = tmp_path / "p.yaml"
    p.write_text(yaml.safe_dump(data))
    return str(p)


def test_presets_load():
    assert {"tio", "vo", "depth"} <= set(available_pipelines())
    assert [s.name for s in load_pipeline("tio").stages] == ["klt", "vio"]  # thermal-inertial
    p = load_pipeline("vo")
    assert [s.name for s in p.stages] == ["klt", "odometry"]  # vision-only
    assert p.default_variants == ["none", "tidy"]
    assert p.variants["median"].params == {"ksize": 5}


def test_unknown_stage_lists_valid_stages(tmp_path):
    path = _write(tmp_path, {"name": "x", "stages": [{"name": "kltt"}], "variants": {"none": {"denoiser": "none"}},
                             "default_variants": ["none"]})
    with pytest.raises(HarnessError) as exc:
        load_pipeline(path)
    msg = str(exc.value)
    assert "unknown stage 'kltt'" in msg and "klt" in msg and "odometry" in msg


def test_unknown_sink_lists_valid_sinks_and_sinks_are_not_stages(tmp_path):
    base = {"name": "x", "variants": {"none": {"denoiser": "none"}}, "default_variants": ["none"]}
    with pytest.raises(HarnessError) as exc:
        load_pipeline(_write(tmp_path, {**base, "sinks": [{"name": "rerunn"}]}))
    msg = str(exc.value)
    assert "\n" not in msg and "unknown sink 'rerunn'; valid sinks: mcap, rerun" in msg
    with pytest.raises(HarnessError, match=r"unknown sink 'klt'; valid sinks: mcap, rerun"):
        load_pipeline(_write(tmp_path, {**base, "sinks": [{"name": "klt"}]}))
    with pytest.raises(HarnessError, match=r"unknown stage 'rerun'; valid stages: depth, klt, odometry"):
        load_pipeline(_write(tmp_path, {**base, "stages": [{"name": "rerun"}]}))


def test_unknown_key_lists_valid_keys(tmp_path):
    path = _write(tmp_path, {"name": "x", "stagez": []})
    with pytest.raises(HarnessError, match=r"unknown key 'stagez'; valid keys: .*stages"):
        load_pipeline(path)


def test_unknown_stage_param_and_denoiser(tmp_path):
    path = _write(tmp_path, {"name": "x", "stages": [{"name": "klt", "params": {"max_feature": 3}}],
                             "variants": {"none": {"denoiser": "none"}}, "default_variants": ["none"]})
    with pytest.raises(HarnessError, match=r"max_feature.*valid keys: .*max_features"):
        load_pipeline(path)
    path = _write(tmp_path, {"name": "x", "variants": {"a": {"denoiser": "nope"}}, "default_variants": ["a"]})
    with pytest.raises(HarnessError, match=r"unknown denoiser 'nope'; valid denoisers: .*median"):
        load_pipeline(path)


def test_unknown_pipeline_name():
    with pytest.raises(HarnessError, match=r"unknown pipeline 'tioo'; presets: .*tio"):
        load_pipeline("tioo")


def test_combine_trials_medians_and_majority():
    c = combine_trials([{"a": 1.0, "f": True, "n": 3}, {"a": 3.0, "f": False, "n": 5}, {"a": float("nan"), "f": True, "n": 4}])
    assert c["a"] == 2.0 and c["f"] is True and c["n"] == 4


# --- runner plumbing with a toy sequence and a toy stage registered through the entry-point path ---

class ToySequence(Sequence):
    def __init__(self, n=6, h=24, w=32):
        self.name, self.dataset, self.source = "toy", "test", "<memory>"
        self.camera = CameraModel(w, h, np.array([[30.0, 0, w / 2], [0, 30.0, h / 2], [0, 0, 1]]))
        self.n, self.h, self.w = n, h, w
        self.n_frames = n
        self.bit_depth = 16

    def frames(self, max_frames=None) -> Iterator[Frame]:
        for i in range(self.n if max_frames is None else min(self.n, max_frames)):
            img = (1000 + 10 * i + np.arange(self.h * self.w).reshape(self.h, self.w)).astype(np.uint16)
            yield Frame(index=i, t_ns=i * 33_000_000, image=img, bit_depth=16, clean=img)

    def ground_truth(self):
        t = np.arange(self.n) * 33_000_000
        return Trajectory(t, np.c_[np.arange(self.n), np.zeros(self.n), np.zeros(self.n)], np.tile([1.0, 0, 0, 0], (self.n, 1)))


@dataclass
class MeanConfig:
    scale: float = 1.0


class MeanStage(Stage):
    name = "mean"
    Config = MeanConfig

    def __init__(self, config, ctx):
        super().__init__(config, ctx)
        self.vals = []

    def process(self, fd: FrameData) -> None:
        self.vals.append(float(fd.image8.mean()) * self.config.scale)
        fd.outputs["mean"] = self.vals[-1]

    def summary(self):
        return {"mean_intensity": float(np.mean(self.vals)), "frames_seen": len(self.vals)}


def test_runner_streams_once_and_feeds_every_variant(tmp_path, monkeypatch):
    monkeypatch.setitem(registry.BUILTIN_STAGES, "mean", f"{__name__}:MeanStage")
    path = _write(tmp_path, {
        "name": "toy", "stages": [{"name": "mean", "params": {"scale": 2.0}}],
        "variants": {"none": {"denoiser": "none"}, "median": {"denoiser": "median", "params": {"ksize": 3}},
                     "clean": {"denoiser": "oracle_clean"}},
        "default_variants": ["none", "median"], "trials": 2,
    })
    seq = ToySequence()
    reads = []
    orig = seq.frames
    seq.frames = lambda max_frames=None: (reads.append(1), orig(max_frames))[1]
    res = run(path, seq, variants=["none", "median", "clean"], out=tmp_path / "runs", max_frames=5)
    assert len(reads) == 1  # the sequence is read once for all variants and trials
    assert res.n_frames == 5
    assert set(res.variants) == {"none", "median", "clean"}
    for v in res.variants.values():
        assert v.metrics["frames_seen"] == 5 and len(v.trials) == 2
        assert 0 < v.metrics["mean_intensity"] <= 2 * 255
    # clean frames equal the noisy ones here, and share the tone-mapping range: same result
    assert res.variants["clean"].metrics["mean_intensity"] == pytest.approx(res.variants["none"].metrics["mean_intensity"])
    out = res.out_dir
    assert (out / "metrics.json").exists() and (out / "config.yaml").exists() and (out / "gt.tum").exists()
    table = res.table()
    assert "none" in table and "median" in table


def test_runner_rejects_bad_arguments(tmp_path):
    with pytest.raises(HarnessError, match="unknown variant 'nosuch'"):
        run("tio", ToySequence(), variants=["nosuch"])
    with pytest.raises(HarnessError, match="max-frames"):
        run("tio", ToySequence(), variants=["none"], max_frames=0)


def test_a_stage_output_is_read_with_its_type():
    from harness.core.tracks import TrackFrame
    from harness.stages.odometry_stage import PoseFrame

    img = np.zeros((4, 4), np.uint8)
    fd = FrameData(frame=Frame(index=0, t_ns=0, image=img), input8=img, image8=img)
    pose = PoseFrame(T_world_cam=np.eye(4))
    fd.outputs.update(odometry=pose, mean=1.5)  # a plug-in stage's own output beside a built-in's
    assert fd.output("odometry", PoseFrame) is pose
    assert fd.output("mean", float) == 1.5
    assert fd.output("klt", TrackFrame) is None  # no klt stage ran
    with pytest.raises(HarnessError, match=r"stage output 'odometry' is a \S*PoseFrame, expected a \S*TrackFrame"):
        fd.output("odometry", TrackFrame)


def test_entry_point_stage_is_found(monkeypatch):
    class EP:
        name, value = "plugin_stage", f"{__name__}:MeanStage"

    monkeypatch.setattr(harness.plugins, "entry_points", lambda group: [EP()] if group == registry.ENTRY_POINT_GROUP else [])
    assert registry.get_stage_class("plugin_stage") is MeanStage


def test_entry_point_sink_is_found(monkeypatch):
    from harness.sinks.rerun_sink import RerunSink

    class EP:
        name, value = "plugin_sink", "harness.sinks.rerun_sink:RerunSink"

    monkeypatch.setattr(harness.plugins, "entry_points",
                        lambda group: [EP()] if group == sink_registry.ENTRY_POINT_GROUP else [])
    assert sink_registry.ENTRY_POINT_GROUP == "harness.sinks"
    assert sink_registry.get_sink_class("plugin_sink") is RerunSink
    assert "plugin_sink" not in registry.available_stages()


@dataclass
class TrialConfig:
    pass


class TrialStage(Stage):
    """Reports its trial and the trial's seed; declares both hooks."""

    name = "trial"
    Config = TrialConfig

    def process(self, fd: FrameData) -> None:
        pass

    def summary(self):
        return {"trial_no": self.ctx.trial, "seed_seen": self.ctx.seed}

    @classmethod
    def representative_trial(cls, summaries):
        return len(summaries) - 1

    @classmethod
    def combine(cls, summaries):
        return {"trial_no": max(s["trial_no"] for s in summaries)}


def test_stage_hooks_default_to_no_preference_and_no_keys():
    assert Stage.combine([{"a": 1.0}, {"a": 3.0}]) == {}
    assert Stage.representative_trial([{"a": 1.0}, {"a": 3.0}]) is None
    assert MeanStage.combine([{"a": 1.0}]) == {} and MeanStage.representative_trial([{"a": 1.0}]) is None


def test_runner_asks_the_declared_hooks(tmp_path, monkeypatch):
    monkeypatch.setitem(registry.BUILTIN_STAGES, "mean", f"{__name__}:MeanStage")
    monkeypatch.setitem(registry.BUILTIN_STAGES, "trial", f"{__name__}:TrialStage")
    base = {"name": "toy", "variants": {"none": {"denoiser": "none"}}, "default_variants": ["none"], "trials": 3,
            "seed": 7}
    plain = run(_write(tmp_path, {**base, "stages": [{"name": "mean"}]}), ToySequence(), max_frames=4).variants["none"]
    assert plain.metrics["representative_trial"] == 0  # no stage names one: trial 0
    assert plain.metrics["frames_seen"] == 4
    both = run(_write(tmp_path, {**base, "stages": [{"name": "mean"}, {"name": "trial"}]}), ToySequence(),
               max_frames=4).variants["none"]
    assert both.metrics["representative_trial"] == 2  # the mean stage has no preference, the trial stage picks 2
    assert both.metrics["trial_no"] == 2  # its own combination (max), not the generic median (1)
    assert both.metrics["seed_seen"] == 1007  # the generic median of 7, 1007, 2007
    assert [t["seed_seen"] for t in both.trials] == [7, 1007, 2007]



def test_tio_refuses_a_sequence_without_an_imu_and_names_vo():
    with pytest.raises(HarnessError, match=r"stage 'vio': sequence 'toy' has no IMU .*'vo'"):
        run("tio", ToySequence(), variants=["none"], trials=1, sinks=False)
    res = run("vo", ToySequence(), variants=["none"], trials=1, sinks=False)  # the vision-only pipeline runs
    assert res.variants["none"].metrics["success_rate"] == 0.0  # a 6-frame toy never initialises
