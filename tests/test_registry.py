"""datasets.yaml loading, name resolution, roots, open_sequence, synthetic cache, list/info commands."""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest
from fixtures_formats import DT, T0, THERMAL_TXT, obv_messages, pattern, write_ros1

from harness.datasets import load_registry, open_sequence, present
from harness.datasets.schema import expand
from harness.errors import HarnessError


pytestmark = pytest.mark.usefixtures("isolated_registry")  # tests/conftest.py


def write_yaml(path, text):
    path.write_text(textwrap.dedent(text))
    return path


def test_expand(monkeypatch):
    monkeypatch.setenv("A_SET", "/x")
    monkeypatch.delenv("A_UNSET", raising=False)
    assert expand("${A_SET:-/d}/obv") == "/x/obv"
    assert expand("${A_UNSET:-/d}/obv") == "/d/obv"
    assert expand("${A_UNSET:-${A_SET}}/y") == "/x/y"
    assert expand("~/q").endswith("/q") and not expand("~/q").startswith("~")


def test_package_registry(tmp_path):
    reg = load_registry()
    assert {"obv", "vivid", "vivid_shin", "ms2", "scantir", "synthetic"} <= set(reg.datasets)
    assert reg.datasets["obv"].search_roots()[0] == tmp_path / "data" / "OdomBeyondVision"
    ds, s = reg.resolve("H_atrium")
    assert (ds.name, s.name, s.file) == ("obv", "H_atrium_circle_bright_2", ["2020-02-07-17-11-56.bag"])
    assert reg.resolve("H_hallway")[1].file == ["2020-02-07-16-09-47.bag"]
    assert reg.resolve("H_viconcorridor_circle_bright_1")[1].file == ["2020-01-28-11-50-54.bag"]
    assert reg.resolve("synthetic/corridor_circle")[1].params["scene"] == "corridor"
    assert reg.resolve("indoor_aggresive_dark", "vivid")[1].name == "indoor_aggresive_dark"  # the dataset's spelling
    assert reg.resolve("indoor_aggressive_dark", "vivid")[1].name == "indoor_aggresive_dark"  # and the other one
    with pytest.raises(HarnessError, match="'indoor_aggresive_dark' is ambiguous: candidates vivid/indoor_aggresive_dark, "
                                           "vivid_shin/indoor_aggresive_dark"):
        reg.resolve("indoor_aggresive_dark")
    assert reg.datasets["obv"].calibration.imu_time_offset_s == -0.0288
    with pytest.raises(HarnessError, match=r"'H_' is ambiguous: candidates obv/H_atrium_circle_bright_2, obv/H_hallway"):
        reg.resolve("H_")
    with pytest.raises(HarnessError, match="no sequence 'H_atrum' .*did you mean H_atrium"):
        reg.resolve("H_atrum")
    with pytest.raises(HarnessError, match="unknown dataset 'nope'; valid: obv"):
        reg.resolve("x", dataset="nope")


BASE = """
version: 1
datasets:
  obv:
    reader: obv
    root: ${TIDY_DATA}/OBV
    url: https://example.org/obv
    calibration:
      K: [[418.36655225, 0, 314.46372441], [0, 418.24870226, 249.93661988], [0, 0, 1]]
      dist: [-0.447576491, 0.280040449, -0.000433974174, 0.00000313641216, -0.105753128]
      imu_time_offset_s: -0.0288
    sequences:
      H_a_circle_1: {file: 2020-02-07-17-11-56.bag}
      H_a_circle_2: {file: 2020-02-07-18-00-00.bag}
    aliases:
      H_a: [H_a_circle_1, H_a_circle_2]
      first: H_a_circle_1
"""


def test_bad_keys_and_names(tmp_path):
    p = write_yaml(tmp_path / "r.yaml", BASE.replace("    url:", "    colour: red\n    url:"))
    with pytest.raises(HarnessError, match=r"datasets\.obv: unknown key 'colour'; valid keys: reader, root"):
        load_registry(p)
    p = write_yaml(tmp_path / "r.yaml", BASE.replace("{file: 2020-02-07-17-11-56.bag}", "{fiel: x.bag}"))
    with pytest.raises(HarnessError, match=r"sequences\.H_a_circle_1: unknown key 'fiel'; valid keys: file, folder"):
        load_registry(p)
    p = write_yaml(tmp_path / "r.yaml", BASE.replace("reader: obv", "reader: obvv"))
    with pytest.raises(HarnessError, match="unknown reader 'obvv'; valid readers: ms2, obv"):
        load_registry(p)
    p = write_yaml(tmp_path / "r.yaml", BASE.replace("    url:", "    tonemap: fieldscale_video\n    url:"))
    with pytest.raises(HarnessError, match=r"datasets\.obv: unknown key 'tonemap'; valid keys: reader, root"):
        load_registry(p)  # tone mapping is the pipeline's choice (pipelines/*.yaml tonemap:)
    p = write_yaml(tmp_path / "r.yaml", BASE.replace("first: H_a_circle_1", "first: H_b"))
    with pytest.raises(HarnessError, match=r"aliases\.first: unknown sequence\(s\) \['H_b'\]"):
        load_registry(p)


def test_ambiguous_alias_lists_candidates(tmp_path):
    reg = load_registry(write_yaml(tmp_path / "r.yaml", BASE))
    with pytest.raises(HarnessError, match="'H_a' is ambiguous: candidates obv/H_a_circle_1, obv/H_a_circle_2"):
        reg.resolve("H_a")
    assert reg.resolve("first")[1].name == "H_a_circle_1"


def test_open_obv_by_alias_found_anywhere_under_root(tmp_path):
    reg = load_registry(write_yaml(tmp_path / "r.yaml", BASE))
    root = tmp_path / "data" / "OBV" / "handheld" / "day2"
    root.mkdir(parents=True)
    write_ros1(root / "2020-02-07-17-11-56.bag", obv_messages(3, imu_offset_ns=-28_800_000))
    seq = open_sequence("first", registry=reg)
    assert seq.name == "H_a_circle_1" and seq.dataset == "obv"
    assert seq.camera.fx == 418.36655225  # inline calibration from the yaml
    fr = list(seq.frames())
    assert [f.t_ns - T0 for f in fr] == [0, DT, 2 * DT] and [len(f.imu) for f in fr] == [3, 3, 3]
    np.testing.assert_array_equal(fr[1].image, pattern(1))
    assert present(reg.datasets["obv"], reg.datasets["obv"].sequences["H_a_circle_1"])
    assert not present(reg.datasets["obv"], reg.datasets["obv"].sequences["H_a_circle_2"])
    # a calibration text beside the bag wins over the inline values
    (root / "2020-02-07-17-11-56_thermal.txt").write_text(THERMAL_TXT.replace("418.36655225", "400.5"))
    assert open_sequence("H_a_circle_1", registry=reg).camera.fx == 400.5


def test_missing_root_and_sequence_messages(tmp_path):
    reg = load_registry(write_yaml(tmp_path / "r.yaml", BASE))
    with pytest.raises(HarnessError, match=r"dataset obv: root not found \(looked at .*data/OBV\); set TIDY_DATA, pass "
                                           r"--root DIR.*https://example.org/obv"):
        open_sequence("H_a_circle_1", registry=reg)
    (tmp_path / "data" / "OBV").mkdir(parents=True)
    with pytest.raises(HarnessError, match=r"obv/H_a_circle_2: not found \(looked for 2020-02-07-18-00-00\.bag anywhere "
                                           r"under .*OBV\); get it from https://example.org/obv"):
        open_sequence("H_a_circle_2", registry=reg)


def test_missing_calibration_is_an_error(tmp_path):
    text = BASE.split("    calibration:")[0] + "    sequences:" + BASE.split("    sequences:")[1]
    reg = load_registry(write_yaml(tmp_path / "r.yaml", text))
    (tmp_path / "data" / "OBV").mkdir(parents=True)
    write_ros1(tmp_path / "data" / "OBV" / "2020-02-07-17-11-56.bag", obv_messages(2))
    with pytest.raises(HarnessError, match=r"2020-02-07-17-11-56\.bag: no thermal calibration found"):
        open_sequence("H_a_circle_1", registry=reg)


def test_root_override_and_user_roots(tmp_path, monkeypatch):
    other = tmp_path / "copy"
    other.mkdir()
    write_ros1(other / "2020-02-07-18-00-00.bag", obv_messages(2))
    reg = load_registry(write_yaml(tmp_path / "r.yaml", BASE))
    assert len(list(open_sequence("H_a_circle_2", root=other, registry=reg).frames())) == 2
    user = write_yaml(tmp_path / "user.yaml", f"""
        datasets:
          obv:
            roots: [{other}]
            sequences:
              H_new: {{file: 2020-02-07-18-00-00.bag}}
        """)
    reg = load_registry(write_yaml(tmp_path / "r.yaml", BASE), user_path=user)
    assert reg.files[-1] == user
    assert reg.datasets["obv"].search_roots() == [tmp_path / "data" / "OBV", other]
    assert open_sequence("H_new", registry=reg).name == "H_new"
    assert reg.datasets["obv"].calibration.K is not None  # merged, not replaced


def test_open_path_directly(tmp_path):
    bag = write_ros1(tmp_path / "any.bag", obv_messages(2, with_gt=False))
    assert len(list(open_sequence(str(bag)).frames())) == 2  # the only image topic
    msgs = [("/cam_a" if m[0] == "/flir_boson/image_raw" else m[0], *m[1:]) for m in obv_messages(2, with_gt=False)]
    msgs.append(("/rgb", "sensor_msgs/msg/Image", T0, msgs[3][3]))
    bag2 = write_ros1(tmp_path / "two.bag", msgs)
    with pytest.raises(HarnessError, match=r"two\.bag: give the image topic \(--topic\); image topics there: /cam_a, /rgb"):
        open_sequence(str(bag2))
    seq = open_sequence(str(bag2), image_topic="/cam_a")
    assert len(list(seq.frames())) == 2
    # a bag with OBV's thermal topic is read as OBV, whatever else it holds (tests/test_readers_layouts.py)
    msgs = obv_messages(2, with_gt=False) + [("/rgb", "sensor_msgs/msg/Image", T0, msgs[3][3])]
    assert type(open_sequence(str(write_ros1(tmp_path / "obv.bag", msgs)))).__name__ == "ObvBagSequence"
    with pytest.raises(HarnessError, match=r"unknown option\(s\) \['colour'\]"):
        open_sequence("x", colour=1)


SYNTH = """
version: 1
datasets:
  synthetic:
    reader: synthetic
    root: ${TIDY_CACHE}/synthetic
    sequences:
      tiny: {scene: corridor, trajectory: circle, noise: indoor_severe, frames: 3, seed: 0, width: 64, height: 48}
"""


def test_synthetic_generated_once_atomically(tmp_path, monkeypatch):
    from harness.datasets.synthetic.sequence import SyntheticSequence

    reg = load_registry(write_yaml(tmp_path / "r.yaml", SYNTH))
    calls = []

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr("harness.datasets.obv.writer.write_obv_bag", boom)
    with pytest.raises(KeyboardInterrupt):
        open_sequence("tiny", registry=reg)
    assert not list((tmp_path / "cache" / "synthetic").iterdir())  # no half-written cache left
    monkeypatch.undo()
    monkeypatch.setenv("TIDY_DATASETS", str(tmp_path / "no-user-file.yaml"))
    monkeypatch.setenv("TIDY_CACHE", str(tmp_path / "cache"))
    seq = open_sequence("tiny", registry=reg, progress=lambda n, t: calls.append(n))
    assert calls == [1, 2, 3]
    ref = list(SyntheticSequence(scene="corridor", trajectory="circle", noise="indoor_severe", frames=3, seed=0,
                                 width=64, height=48).frames())
    got = list(seq.frames())
    assert seq.source.endswith("tiny.bag") and seq.has_imu
    assert [f.t_ns for f in got] == [f.t_ns for f in ref]
    for a, b in zip(got, ref):
        np.testing.assert_array_equal(a.image, b.image)
        np.testing.assert_array_equal(a.clean, b.clean)
        np.testing.assert_allclose(a.gt_pose.position, b.gt_pose.position)
        if b.gt_depth is not None:
            np.testing.assert_allclose(a.gt_depth, b.gt_depth)
    assert [len(f.imu) for f in got[1:]] == [len(f.imu) for f in ref[1:]]
    np.testing.assert_allclose(seq.camera.K, SyntheticSequence(frames=1, width=64, height=48).camera.K)
    again = open_sequence("tiny", registry=reg, progress=lambda n, t: calls.append(-1))
    assert -1 not in calls and again.source == seq.source  # cached


def test_list_and_info_commands(tmp_path, monkeypatch, capsys):
    from harness.cli import main

    data = tmp_path / "data" / "OdomBeyondVision" / "deep"
    data.mkdir(parents=True)
    write_ros1(data / "2020-02-07-17-11-56.bag", obv_messages(4, imu_offset_ns=-28_800_000))
    assert main(["list", "--dataset", "obv"]) == 0
    out = capsys.readouterr().out
    assert "[x] H_atrium_circle_bright_2" in out and "[ ] H_hallway_circle_bright_2" in out and "alias H_atrium" in out
    assert main(["list", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["sequences"]
    assert {r["sequence"] for r in rows if r["present"]} == {"H_atrium_circle_bright_2"}
    assert main(["info", "--seq", "H_atrium", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["frames"] == 4 and d["width"] == 64 and d["bit_depth"] == 16 and d["gt_poses"] == 4
    assert d["duration_s"] == pytest.approx(3 * DT * 1e-9) and d["imu_rate_hz"] == pytest.approx(90.0)
    assert d["intrinsics"]["fx"] == 418.36655225
    assert main(["info", "--seq", "H_hallway"]) == 1
    assert "2020-02-07-16-09-47.bag anywhere under" in capsys.readouterr().err
    assert main(["info", "--seq", "H_hallway", "--root", str(tmp_path / "nowhere")]) == 1
    assert "root not found (looked at" in capsys.readouterr().err


def test_obv_extracted_folder_named_after_bag(tmp_path):
    import cv2

    reg = load_registry(write_yaml(tmp_path / "r.yaml", BASE))
    d = tmp_path / "data" / "OBV" / "2020-02-07-17-11-56" / "thermal"
    d.mkdir(parents=True)
    for i in range(2):
        cv2.imwrite(str(d / f"{T0 + i * DT}.png"), pattern(i))
    seq = open_sequence("H_a_circle_1", registry=reg)
    assert type(seq).__name__ == "ObvExtractedSequence" and seq.gt_frame == "lidar_odometry_body"
    assert [f.t_ns - T0 for f in seq.frames()] == [0, DT]


SYNTH_SMALL = SYNTH.replace("tiny: {scene: corridor, trajectory: circle, noise: indoor_severe, frames: 3, seed: 0, width: 64, height: 48}",
                            "small: {scene: corridor, trajectory: circle, noise: indoor_severe, frames: 90, seed: 0, width: 320, height: 256}")


@pytest.mark.slow
def test_synthetic_sequence_and_its_cached_bag_give_the_same_tio_trial(tmp_path, monkeypatch):
    """``harness.run`` on the in-memory sequence and on the bag it caches (what ``harness run tio``
    reads) must give the same trial to the last digit: the same frames, IMU samples and the same
    stated IMU noise, which the VIO weighs its IMU factors with."""
    import harness
    from harness.datasets.synthetic.sequence import SyntheticSequence
    from harness.pipeline import load_pipeline

    monkeypatch.setenv("TIDY_DATASETS", str(tmp_path / "no-user-file.yaml"))
    monkeypatch.setenv("TIDY_CACHE", str(tmp_path / "cache"))
    bag = open_sequence("small", registry=load_registry(write_yaml(tmp_path / "r.yaml", SYNTH_SMALL)))
    mem = SyntheticSequence(scene="corridor", trajectory="circle", noise="indoor_severe", frames=90, seed=0,
                            width=320, height=256)
    assert mem.imu_noise == bag.imu_noise and mem.imu_noise.source == "synthetic IMU"
    got = [harness.run(load_pipeline("tio"), s, variants=["destripe"], trials=1, sinks=False).variants["destripe"]
           for s in (bag, mem)]
    a, b = (dict(v.trials[0]) for v in got)
    assert np.isfinite(a["ate_rmse"]) and a["ate_rmse"] < 0.5
    for k in ("ate_rmse", "mean_track_length", "inlier_ratio"):
        assert a[k] == b[k], (k, a[k], b[k])
