"""Readers on fixtures laid out like the real datasets (facts: docs/datasets.md,
"Checked against the real layouts"). Each test writes a tiny copy of a real layout and checks
hand-written expectations: frame counts, stamps, where the GT was found, what is said when not."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from fixtures_formats import DT, T0, obv_messages, pattern, write_ros1

from harness.datasets import clear_caches, open_sequence
from harness.errors import HarnessError


pytestmark = pytest.mark.usefixtures("isolated_registry")  # tests/conftest.py


# ------------------------------------------------------------------ OdomBeyondVision: GT in gt/gt_<N>.bag


def _gt_only(n: int):
    return [m for m in obv_messages(n) if m[0] == "/aft_mapped_to_init"]


def test_obv_handheld_gt_from_the_separate_gt_bag(tmp_path, capsys):
    """The sensor bag has no /aft_mapped_to_init; DIR/gt/gt_44.bag has it (H_atrium = 44)."""
    from harness.cli import main

    root = tmp_path / "DIR"
    (root / "Handheld").mkdir(parents=True)
    write_ros1(root / "Handheld" / "2020-02-07-17-11-56.bag", obv_messages(5, with_gt=False))
    (root / "gt").mkdir()
    write_ros1(root / "gt" / "gt_44.bag", _gt_only(5))
    seq = open_sequence("H_atrium", root=root)
    gt = seq.ground_truth()
    assert len(gt) == 5 and gt.t_ns[0] == T0 and seq.gt_source == str(root / "gt" / "gt_44.bag")
    from harness.datasets.obv.gt import read_gt_bag

    body = read_gt_bag(root / "gt" / "gt_44.bag", "/aft_mapped_to_init")
    np.testing.assert_allclose(body.positions[-1], [0.4, 0.8, 1.2])
    # the registry's handheld T_body_cam (LiDAR body -> thermal camera, 0.19 m) is applied
    assert seq.gt_frame == "camera"
    np.testing.assert_allclose(gt.matrices()[-1], body.matrices()[-1] @ seq.T_body_cam, atol=1e-4)  # 8-digit inline R
    assert 0.18 < np.linalg.norm(seq.T_body_cam[:3, 3]) < 0.21
    assert sum(f.gt_pose is not None for f in seq.frames()) == 5
    assert main(["info", "--seq", "H_atrium", "--root", str(root)]) == 0
    out = capsys.readouterr().out
    assert "GT          5 poses" in out and "gt_44.bag" in out


def test_obv_gt_bag_one_folder_up_and_by_name(tmp_path):
    """Rosbags/Handheld/gt/ beside Rosbags/Handheld/<platform>/, or anywhere under the root."""
    root = tmp_path / "Rosbags"
    (root / "Handheld" / "bags").mkdir(parents=True)
    write_ros1(root / "Handheld" / "bags" / "2020-02-07-16-09-47.bag", obv_messages(3, with_gt=False))
    (root / "Handheld" / "gt").mkdir()
    write_ros1(root / "Handheld" / "gt" / "gt_34.bag", _gt_only(3))
    assert len(open_sequence("H_hallway", root=root).ground_truth()) == 3
    other = tmp_path / "other"
    (other / "a" / "b").mkdir(parents=True)
    write_ros1(other / "2020-01-28-11-50-54.bag", obv_messages(3, with_gt=False))
    write_ros1(other / "a" / "b" / "gt_14.bag", _gt_only(3))
    assert len(open_sequence("H_viconcorridor", root=other).ground_truth()) == 3


def test_obv_missing_gt_is_never_silent(tmp_path, capsys):
    from harness.cli import main

    root = tmp_path / "DIR"
    root.mkdir()
    write_ros1(root / "2020-02-07-17-11-56.bag", obv_messages(3, with_gt=False))
    seq = open_sequence("H_atrium", root=root)
    assert seq.ground_truth() is None
    assert "no /aft_mapped_to_init topic in 2020-02-07-17-11-56.bag" in seq.gt_missing_reason
    assert "gt_44.bag" in seq.gt_missing_reason
    assert main(["info", "--seq", "H_atrium", "--root", str(root)]) == 0
    assert "no GT: no /aft_mapped_to_init topic" in capsys.readouterr().out
    assert main(["info", "--seq", "H_atrium", "--root", str(root), "--json"]) == 0
    assert "gt_44.bag" in json.loads(capsys.readouterr().out)["gt_missing"]
    assert main(["list", "--dataset", "obv", "--root", str(root)]) == 0
    assert "[x] H_atrium_circle_bright_2" in (out := capsys.readouterr().out) and "no GT: no /aft_mapped_to_init" in out
    # a run that needs GT fails with that line, before any frame is read
    assert main(["run", "tio", "--seq", "H_atrium", "--root", str(root), "--require-gt", "--no-rerun",
                 "--no-mcap", "--out", str(tmp_path / "runs")]) != 0
    err = capsys.readouterr().err
    assert "no ground truth (no /aft_mapped_to_init topic in 2020-02-07-17-11-56.bag" in err
    assert len(err.strip().splitlines()) == 1


def test_obv_extracted_folder_gt_from_the_gt_bag(tmp_path):
    """The official extractor writes no _slash_aft_mapped_to_init.csv: the gt bag is used."""
    root = tmp_path / "data" / "OdomBeyondVision"
    d = root / "2020-02-07-17-11-56" / "thermal"
    d.mkdir(parents=True)
    for i in range(3):
        cv2.imwrite(str(d / f"{T0 + i * DT}.png"), pattern(i))
    (root / "gt").mkdir()
    write_ros1(root / "gt" / "gt_44.bag", _gt_only(3))
    seq = open_sequence("H_atrium")
    assert type(seq).__name__ == "ObvExtractedSequence"
    assert len(seq.ground_truth()) == 3
    (root / "gt" / "gt_44.bag").unlink()
    clear_caches()
    seq = open_sequence("H_atrium")
    assert seq.ground_truth() is None and "_slash_aft_mapped_to_init.csv" in seq.gt_missing_reason


# ------------------------------------------------------------------ SCaN-TIR


def _scantir_seq(folder, n=3):
    for sub in ("left_clean", "right_noisy"):
        (folder / sub).mkdir(parents=True)
        for i in range(n):
            cv2.imwrite(str(folder / sub / f"frame_{i:05d}.png"), pattern(i, np.uint8))
    for side in ("left", "right"):
        raw = folder / f"thermal_14bit_{side}_image_raw"
        raw.mkdir()
        for i in range(n):
            cv2.imwrite(str(raw / f"frame_{i:05d}.png"), (pattern(i) & 0x3FFF) + (100 if side == "right" else 0))


def test_scantir_sequence_layout(tmp_path, capsys):
    from harness.cli import main
    from harness.datasets.scantir.pairs import PairDataset
    from harness.datasets.scantir.raw import ScanTirRawSequence

    root = tmp_path / "DIR"
    _scantir_seq(root / "303_floor7", n=3)
    _scantir_seq(root / "test_300", n=2)
    assert main(["info", "--dataset", "scantir", "--seq", "303_floor7", "--root", str(root), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["frames"] == 3 and d["bit_depth"] == 14 and d["gt_missing"]
    seq = open_sequence("test_300", dataset="scantir", root=root)
    assert len(seq) == 2
    right = ScanTirRawSequence(root / "303_floor7", camera="right")
    left = next(iter(open_sequence("303_floor7", dataset="scantir", root=root).frames())).image
    assert int(next(iter(right.frames())).image[0, 0]) == int(left[0, 0]) + 100
    assert len(PairDataset(root / "303_floor7")) == 3
    with pytest.raises(HarnessError, match=r"no thermal_14bit_left_image_raw/ in this SCaN-TIR sequence folder \(found a\)"):
        (tmp_path / "bad" / "a").mkdir(parents=True)
        ScanTirRawSequence(tmp_path / "bad")
    from harness.datasets import load_registry

    assert "not public" not in load_registry().datasets["scantir"].url


# ------------------------------------------------------------------ MS2 writer: integer nanoseconds


def test_ms2_writer_writes_integer_nanoseconds_like_the_real_files(tmp_path):
    from fixtures_formats import TinySequence

    from harness.datasets.ms2.reader import MS2Sequence
    from harness.datasets.ms2.writer import write_ms2

    write_ms2(TinySequence(3), tmp_path, "_synth")
    lines = (tmp_path / "sync_data" / "_synth" / "thr" / "img_left_timestamp.txt").read_text().split()
    assert lines == [str(T0), str(T0 + DT), str(T0 + 2 * DT)]
    assert [f.t_ns for f in MS2Sequence(tmp_path, "_synth").frames()] == [T0, T0 + DT, T0 + 2 * DT]


def test_stamp_files_counted_from_zero_in_nanoseconds_and_in_seconds(tmp_path):
    from harness.datasets.stamps import read_timestamps

    p = tmp_path / "t.txt"
    p.write_text("0\n50000000\n100000000\n")  # ns from 0 (a synthetic sequence)
    assert read_timestamps(p, 3).tolist() == [0, 50_000_000, 100_000_000]
    p.write_text("0\n1\n2\n")  # whole seconds
    assert read_timestamps(p, 3).tolist() == [0, 10**9, 2 * 10**9]
    p.write_text("1628215173.500000\n1628215173.566667\n")  # decimal seconds (older writers)
    assert read_timestamps(p, 2).tolist() == [1628215173_500000000, 1628215173_566667000]


# ------------------------------------------------------------------ names


def test_dataset_and_sequence_names_ignore_case_where_unambiguous():
    from harness.datasets import load_registry

    reg = load_registry()
    assert reg.dataset("MS2").name == "ms2" and reg.dataset("Obv").name == "obv"
    assert reg.resolve("h_atrium")[1].name == "H_atrium_circle_bright_2"
    assert reg.resolve("OBV/h_hallway_circle_bright_2")[1].name == "H_hallway_circle_bright_2"
    assert reg.resolve("h_viconcorr")[1].name == "H_viconcorridor_circle_bright_1"
    with pytest.raises(HarnessError, match="unknown dataset 'MSX'"):
        reg.dataset("MSX")


# ------------------------------------------------------------------ paths recognised by their layout


def test_a_bag_written_by_synth_is_read_by_path_with_its_calibration_imu_and_gt(tmp_path, capsys):
    from harness.cli import main

    assert main(["synth", "--scene", "corridor", "--trajectory", "circle", "--frames", "4", "--width", "160",
                 "--height", "128", "--format", "obv", "--out", str(tmp_path), "--no-progress"]) == 0
    out = capsys.readouterr().out
    bag = next(tmp_path.glob("*.bag"))
    assert f"run it:  harness run tio --seq {bag}" in out
    assert main(["info", "--seq", str(bag), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    fx_beside = float((bag.with_name(bag.stem + "_thermal.txt")).read_text().split("[[")[1].split(",")[0])
    assert d["dataset"] == "obv" and d["frames"] == 4 and d["gt_poses"] == 4 and d["imu_rate_hz"] > 50
    assert d["intrinsics"]["fx"] == pytest.approx(fx_beside) and abs(d["intrinsics"]["fx"] - 80.0) > 1  # not nominal
    # --topic still reads it as a generic bag; --dataset forces a reader
    assert main(["info", "--seq", str(bag), "--topic", "/flir_boson/image_clean", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["gt_poses"] == 0
    assert main(["info", "--seq", str(bag), "--dataset", "OBV", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["gt_poses"] == 4


def test_folder_trees_are_recognised(tmp_path):
    from fixtures_formats import TinySequence

    from harness.datasets.ms2.writer import write_ms2
    from harness.datasets import recognise_layout

    write_ms2(TinySequence(3, stereo=True), tmp_path / "ms2", "_s")
    seq = open_sequence(str(tmp_path / "ms2" / "sync_data" / "_s"))
    assert type(seq).__name__ == "MS2Sequence" and len(seq) == 3 and seq.stereo is not None
    _scantir_seq(tmp_path / "st" / "303_floor7", n=2)
    assert recognise_layout(tmp_path / "st" / "303_floor7") == "scantir_raw"
    assert type(open_sequence(str(tmp_path / "st" / "303_floor7"))).__name__ == "ScanTirRawSequence"
    (tmp_path / "plain").mkdir()
    cv2.imwrite(str(tmp_path / "plain" / "a.png"), pattern(0, np.uint8))
    assert recognise_layout(tmp_path / "plain") is None
    assert type(open_sequence(str(tmp_path / "plain"))).__name__ == "FolderSequence"


# ------------------------------------------------------------------ OBV calibration chain

THERMAL_TXT_REAL_LAYOUT = """--------------------------------------------------------------------------------
Thermal Camera Intrinsic Matrix:

array([[400.0,   0.        , 32.0],
       [  0.        , 400.0, 24.0],
       [  0.        ,   0.        ,   1.        ]])

--------------------------------------------------------------------------------
Thermal Camera Distortion Coefficients:

array([[-0.1,  0.01, 0.0, 0.0, 0.0]])

--------------------------------------------------------------------------------
Thermal Camera Extrinsic, Transformation_RGB_to_Thermal [m]:

array([[    1.0,     0.0,     0.0,     0.02],
       [    0.0,     1.0,     0.0,    -0.03],
       [    0.0,     0.0,     1.0,    -0.01]])

Thermal camera's orientation (quaternion) in rgb camera's system (almost no rotation):
1.000 +0.000i -0.000j +0.000k
"""

LIDAR_TXT_REAL_LAYOUT = """--------------------------------------------------------------------------------
LiDAR Extrinsic, Transformation_RGB_to_LiDAR [m]:

array([[ 0.0, -1.0,  0.0,  0.01],
       [ 1.0,  0.0,  0.0, -0.20],
       [ 0.0,  0.0,  1.0,  0.00],
       [ 0.        ,  0.        ,  0.        ,  1.        ]])
"""

KALIBR_RGB_CAM0 = """Transformation (cam0):
-----------------------
T_ic:  (cam0 to imu0):
[[ 0.0  0.0  1.0  0.05]
 [-1.0  0.0  0.0  0.00]
 [ 0.0 -1.0  0.0  0.10]
 [ 0.   0.   0.   1.  ]]

timeshift cam0 to imu0: [s] (t_imu = t_cam + shift)
-0.02

cam0
-----
  Camera model: pinhole
  Focal length: [584.5, 586.6]
  Principal point: [337.4, 251.3]
"""


def test_obv_extrinsics_composed_through_the_rgb_camera(tmp_path, monkeypatch):
    """Kalibr's cam0 has f 585 px against the thermal camera's 400: it is the RGB camera, so
    T_imu_thermal = T_imu_rgb T_rgb_thermal; the GT body is the LiDAR: T_body_cam = T_lidar_rgb T_rgb_thermal
    (for a sequence registered without its own T_body_cam, which would win)."""
    root = tmp_path / "DIR"
    root.mkdir()
    write_ros1(root / "h.bag", obv_messages(3))
    (root / "h_thermal.txt").write_text(THERMAL_TXT_REAL_LAYOUT)
    (root / "h_imu_cam.txt").write_text(KALIBR_RGB_CAM0)
    (root / "h_lidar.txt").write_text(LIDAR_TXT_REAL_LAYOUT)
    user = tmp_path / "user.yaml"
    user.write_text("version: 1\ndatasets:\n  obv:\n    sequences:\n      H_new: {file: h.bag}\n")
    monkeypatch.setenv("TIDY_DATASETS", str(user))
    clear_caches()
    seq = open_sequence("H_new", root=root)
    T_ic = np.array([[0, 0, 1, 0.05], [-1, 0, 0, 0], [0, -1, 0, 0.10], [0, 0, 0, 1.0]])
    T_rt = np.eye(4)
    T_rt[:3, 3] = [0.02, -0.03, -0.01]
    np.testing.assert_allclose(seq.T_imu_cam, T_ic @ T_rt, atol=1e-12)
    # by hand: T_imu_rgb's rotation takes the thermal offset (0.02, -0.03, -0.01) to (-0.01, -0.02, 0.03)
    np.testing.assert_allclose(seq.T_imu_cam[:3, 3], [0.04, -0.02, 0.13], atol=1e-12)
    T_rl = np.array([[0, -1, 0, 0.01], [1, 0, 0, -0.20], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    T_bc = np.linalg.inv(T_rl) @ T_rt
    np.testing.assert_allclose(seq.T_body_cam, T_bc, atol=1e-12)
    # by hand: T_lidar_rgb = inv(T_rl) has R^T = [[0,1,0],[-1,0,0],[0,0,1]] and t = -R^T (0.01, -0.2, 0)
    # = (0.2, 0.01, 0); plus R^T (0.02, -0.03, -0.01) = (-0.03, -0.02, -0.01): the ~0.2 m lever arm
    np.testing.assert_allclose(seq.T_body_cam[:3, 3], [0.17, -0.01, -0.01], atol=1e-12)
    assert seq.gt_frame == "camera"
    # the reader's GT holds camera poses: frame 0's body pose is the identity, so the camera sits at t_bc
    np.testing.assert_allclose(seq.ground_truth().positions[0], T_bc[:3, 3], atol=1e-9)
    assert any("RGB camera" in n for n in seq.calibration.notes)


def test_obv_kalibr_cam0_that_is_the_thermal_camera_is_used_as_is(tmp_path):
    root = tmp_path / "DIR"
    root.mkdir()
    write_ros1(root / "2020-02-07-17-11-56.bag", obv_messages(2))
    (root / "2020-02-07-17-11-56_thermal.txt").write_text(THERMAL_TXT_REAL_LAYOUT)
    (root / "2020-02-07-17-11-56_imu_cam.txt").write_text(KALIBR_RGB_CAM0.replace("[584.5, 586.6]", "[401.0, 399.0]"))
    seq = open_sequence("H_atrium", root=root)
    np.testing.assert_allclose(seq.T_imu_cam[:3, 3], [0.05, 0.0, 0.10])


def test_ugv_odom_is_labelled_wheel_odometry(tmp_path, capsys, monkeypatch):
    from harness.cli import main

    root = tmp_path / "ugv"
    root.mkdir()
    write_ros1(root / "g.bag", obv_messages(3, gt_topic="/odom"))
    yaml = tmp_path / "user.yaml"
    yaml.write_text(f"""version: 1
datasets:
  obv:
    roots: [{root}]
    sequences:
      G_test: {{file: g.bag, topics: {{gt: /odom}}}}
""")
    monkeypatch.setenv("TIDY_DATASETS", str(yaml))
    clear_caches()
    assert main(["info", "--seq", "G_test", "--root", str(root)]) == 0
    assert "wheel_odometry (UGV /odom: not ground truth)" in capsys.readouterr().out
