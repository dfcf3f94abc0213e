"""ViViD readers on fixtures laid out like the real data (docs/datasets.md, "Checked against
the real layouts"): Shin et al.'s folders (``indoor_robust_dark/Thermal/000003.png``, speed-subsampled
1-based numbers, ``Depth_T`` at its own size) and ViViD++ bags with ``pose/indoor_aggresive_*_gt.csv``
and ``calibration_results.zip``. Expectations are written by hand."""

from __future__ import annotations

import zipfile
from dataclasses import dataclass

import cv2
import numpy as np
import pytest
from fixtures_formats import image_msg, ros1_store, write_ros1

from harness.core.run_types import FrameData
from harness.datasets import clear_caches, open_sequence
from harness.datasets.vivid.bag import VividBagSequence
from harness.datasets.vivid.calibration_zip import read_calibration_zip
from harness.datasets.vivid.pose_csv import read_pose_csv
from harness.datasets.vivid.shin import ShinVividSequence
from harness.depth import base as depth_base
from harness.errors import HarnessError
from harness.stages.base import StageContext
from harness.stages.depth_stage import DepthFrame, DepthStage, DepthStageConfig

H, W = 32, 40  # thermal frames (rows, columns)
DH, DW = 16, 20  # Depth_T: a different size, as the preparation script leaves it
NUMBERS = [3, 7, 12]  # speed-subsampled raw 1-based frame numbers
S = 1_000_000_000


@pytest.fixture(autouse=True)
def _isolated(tmp_path, monkeypatch):
    monkeypatch.setenv("TIDY_DATASETS", str(tmp_path / "no-user-file.yaml"))
    monkeypatch.setenv("TIDY_DATA", str(tmp_path / "nowhere"))
    clear_caches()


def frame(i: int) -> np.ndarray:
    return (np.arange(H * W, dtype=np.uint16).reshape(H, W) * 3 + 100 * i).astype(np.uint16)


def make_shin(root, name="indoor_robust_dark", poses=True, depth=True):
    seq = root / name
    (seq / "Thermal").mkdir(parents=True)
    rows = []
    for k, n in enumerate(NUMBERS):
        cv2.imwrite(str(seq / "Thermal" / f"{n:06d}.png"), frame(k))
        if depth:
            (seq / "Depth_T").mkdir(exist_ok=True)
            np.save(seq / "Depth_T" / f"{n:06d}.npy", np.full((DH, DW), 2.0 + k, np.float32))
        T = np.eye(4)[:3]
        T[:, 3] = [k, 2 * k, -k]
        rows.append(T.reshape(-1))
    if poses:
        np.savetxt(seq / "poses_T.txt", np.array(rows), fmt="%.6e")
    np.savetxt(seq / "cam_T.txt", np.array([[100.0, 0, 20], [0, 101.0, 16], [0, 0, 1]]))
    np.savetxt(seq / "Tr_T2RGB.txt", np.eye(4))
    return seq


# --- Shin et al.'s ViViD folders ---------------------------------------------------------------


def test_shin_folder_names_stamps_depth_and_poses(tmp_path):
    make_shin(tmp_path)
    seq = open_sequence("indoor_robust_dark", dataset="vivid_shin", root=tmp_path, fps=10.0)
    assert isinstance(seq, ShinVividSequence) and seq.name == "indoor_robust_dark" and len(seq) == 3
    assert seq.number_base == 1 and seq.camera.fy == 101.0 and (seq.camera.width, seq.camera.height) == (W, H)
    frs = list(seq.frames())
    assert [f.t_ns for f in frs] == [int(0.2 * S), int(0.6 * S), int(1.1 * S)]  # (number - 1) / fps
    np.testing.assert_array_equal(frs[1].image, frame(1))
    assert frs[2].image.shape == (H, W) and frs[2].gt_depth.shape == (DH, DW) and frs[2].gt_depth[0, 0] == 4.0
    np.testing.assert_allclose(frs[2].gt_pose.position, [2, 4, -2])
    gt = seq.ground_truth()
    assert len(gt) == 3 and list(gt.t_ns) == [f.t_ns for f in frs] and seq.gt_missing_reason is None
    info = seq.info()
    assert info.frames == 3 and info.gt_poses == 3 and info.has_depth and info.duration_s == pytest.approx(0.9)


def test_shin_old_short_names_and_both_spellings_are_aliases(tmp_path):
    make_shin(tmp_path)
    make_shin(tmp_path, "indoor_aggresive_dark")
    assert open_sequence("robust_dark", dataset="vivid_shin", root=tmp_path).name == "indoor_robust_dark"
    for name in ("indoor_aggresive_dark", "indoor_aggressive_dark", "aggresive_dark", "aggressive_dark"):
        s = open_sequence(name, dataset="vivid_shin", root=tmp_path)
        assert s.name == "indoor_aggresive_dark" and s.folder == tmp_path / "indoor_aggresive_dark"
    with pytest.raises(HarnessError, match=r"vivid_shin/indoor_unstable_dark: not found \(looked for .*indoor_unstable_dark\)"):
        open_sequence("unstable_dark", dataset="vivid_shin", root=tmp_path)


def test_harness_info_on_the_real_folder_name(tmp_path, capsys):
    from harness.cli import main

    make_shin(tmp_path)
    assert main(["info", "--dataset", "vivid_shin", "--seq", "indoor_robust_dark", "--root", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "vivid_shin/indoor_robust_dark" in out and "frames      3" in out and f"{W}x{H}" in out
    assert main(["info", "--dataset", "vivid_shin", "--seq", "robust_dark", "--root", str(tmp_path)]) == 0


def test_shin_missing_gt_says_why_and_bad_names_fail(tmp_path):
    seq = ShinVividSequence(make_shin(tmp_path, poses=False, depth=False), fps=10.0)
    assert seq.ground_truth() is None and not seq.has_depth
    assert "no poses_T.txt in" in seq.gt_missing_reason and "--with-pose" in seq.gt_missing_reason
    assert "poses_T.txt" in seq.info().gt_missing
    assert all(f.gt_pose is None and f.gt_depth is None for f in seq.frames())
    cv2.imwrite(str(tmp_path / "indoor_robust_dark" / "Thermal" / "left.png"), frame(0))
    with pytest.raises(HarnessError, match=r"left\.png: thermal image name is not a frame number"):
        ShinVividSequence(tmp_path / "indoor_robust_dark")


def test_zero_based_folder_keeps_its_stamps(tmp_path):
    """A folder holding 000000.png cannot be 1-based (write_vivid writes those): stamps number / fps."""
    seq = tmp_path / "z"
    (seq / "Thermal").mkdir(parents=True)
    for n in (0, 2):
        cv2.imwrite(str(seq / "Thermal" / f"{n:06d}.png"), frame(n))
    np.savetxt(seq / "cam_T.txt", np.eye(3))
    s = ShinVividSequence(seq, fps=10.0)
    assert s.number_base == 0 and [f.t_ns for f in s.frames()] == [0, int(0.2 * S)]


# --- depth scored at the ground truth's size (eval_vivid/eval_depth.py) --------------------------


@dataclass
class RampConfig:
    pass


class RampDepth(depth_base.DepthEstimator):
    """Columns 0..20 at 1 m, the rest at 4 m, at the thermal frame's size."""

    name = "ramp"
    Config = RampConfig

    def estimate(self, left, right, camera, stereo):
        d = np.full(left.shape, 4.0, np.float32)
        d[:, :21] = 1.0
        return d


def _score(seq, monkeypatch):
    monkeypatch.setitem(depth_base.BUILTIN_ESTIMATORS, "ramp", f"{__name__}:RampDepth")
    stage = DepthStage(DepthStageConfig(estimator="ramp", median_scaling="never"),
                       StageContext(sequence=seq, variant="none", trial=0, seed=0, ground_truth=None))
    fr = next(iter(seq.frames()))
    fr.gt_depth = np.full(fr.gt_depth.shape, 2.0, np.float32)
    u8 = np.zeros((H, W), np.uint8)
    fd = FrameData(frame=fr, input8=u8, image8=u8)
    stage.process(fd)
    return fd.output("depth", DepthFrame)


def test_vivid_depth_is_scored_at_the_gt_size(tmp_path, monkeypatch):
    seq = ShinVividSequence(make_shin(tmp_path), fps=10.0)
    out = _score(seq, monkeypatch)
    assert out.depth.shape == (H, W)  # the map itself stays at the frame size
    m = out.metrics
    assert m.n_pixels == DH * DW
    # resized 2:1 in inverse depth: 10 columns at 1 m, one at 1 / mean(1, 1/4) = 1.6 m, 9 at 4 m; GT 2 m
    assert m.abs_rel == pytest.approx((10 * 0.5 + 0.2 + 9 * 1.0) / 20, abs=1e-6)  # 0.71 (0.7125 in depth)


def test_other_readers_still_refuse_mismatched_depth(tmp_path, monkeypatch):
    seq = ShinVividSequence(make_shin(tmp_path), fps=10.0)
    monkeypatch.setattr(ShinVividSequence, "resize_depth_prediction_to_gt", False)
    with pytest.raises(HarnessError, match=rf"depth prediction is {W}x{H} but ground truth is {DW}x{DH}"):
        _score(seq, monkeypatch)


# --- ViViD++ bags: GT CSVs, T_body_cam, calibration_results.zip ----------------------------------

T0 = 1_633_000_000 * S
DT = 50_000_000


def make_bag(folder, name="dark_aggresive.bag", n=3):
    ts = ros1_store()
    folder.mkdir(parents=True, exist_ok=True)
    msgs = [("/thermal/image_raw", "sensor_msgs/msg/Image", T0 + i * DT + 7_000_000,
             image_msg(ts, frame(i) % 16384, T0 + i * DT)) for i in range(n)]
    return write_ros1(folder / name, msgs)


def write_gt(path, header=True, rows=None):
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = rows or [f"{(T0 + i * DT) // S}.{(T0 + i * DT) % S:09d},{i},0,0,0,0,0,1" for i in range(3)]
    path.write_text(("t,x,y,z,qx,qy,qz,qw\n" if header else "") + "\n".join(rows) + "\n")
    return path


def test_vivid_bag_finds_the_aggresive_gt_csv(tmp_path):
    make_bag(tmp_path / "handheld_indoor")
    write_gt(tmp_path / "handheld_indoor" / "pose" / "indoor_aggresive_dark_gt.csv")
    for name in ("indoor_aggresive_dark", "indoor_aggressive_dark"):
        seq = open_sequence(name, dataset="vivid", root=tmp_path)
        assert isinstance(seq, VividBagSequence) and seq.name == "indoor_aggresive_dark"
        gt = seq.ground_truth()
        assert len(gt) == 3 and seq.gt_missing_reason is None and seq.gt_frame == "vicon_body"
        frs = list(seq.frames())
        assert [f.t_ns - T0 for f in frs] == [0, DT, 2 * DT]  # header stamps
        np.testing.assert_allclose(frs[2].gt_pose.position, [2, 0, 0], atol=1e-9)
    assert "nominal" in seq.calibration_source


def test_vivid_bag_missing_gt_says_where_it_looked(tmp_path):
    make_bag(tmp_path / "handheld_indoor", "local_aggressive.bag")
    seq = open_sequence("indoor_aggressive_local", dataset="vivid", root=tmp_path)
    assert seq.ground_truth() is None
    assert "indoor_aggresive_local_gt.csv" in seq.gt_missing_reason and "not found" in seq.gt_missing_reason
    assert "indoor_aggresive_local_gt.csv" in seq.info().gt_missing


def test_t_body_cam_from_the_registry_is_applied(tmp_path, monkeypatch):
    make_bag(tmp_path / "handheld_indoor")
    write_gt(tmp_path / "handheld_indoor" / "pose" / "indoor_aggresive_dark_gt.csv")
    user = tmp_path / "user.yaml"
    # camera 0.1 m along the body x axis, rotated 90 degrees about the body z axis
    user.write_text("version: 1\ndatasets:\n  vivid:\n    T_body_cam: [[0, -1, 0, 0.1], [1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n")
    monkeypatch.setenv("TIDY_DATASETS", str(user))
    seq = open_sequence("indoor_aggresive_dark", dataset="vivid", root=tmp_path)
    gt = seq.ground_truth()
    assert seq.gt_frame == "camera"
    np.testing.assert_allclose(gt.positions, [[0.1, 0, 0], [1.1, 0, 0], [2.1, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(gt.quats_wxyz[1], [np.sqrt(0.5), 0, 0, np.sqrt(0.5)], atol=1e-12)
    with pytest.raises(HarnessError, match="T_body_cam must be a 4x4 homogeneous matrix"):
        VividBagSequence(tmp_path / "handheld_indoor" / "dark_aggresive.bag", "/thermal/image_raw", T_body_cam=np.eye(3))


def test_pose_csv_with_and_without_header(tmp_path):
    tum = tmp_path / "tum.txt"
    tum.write_text(f"{T0} 1 2 3 0 0 0 1\n{T0 + DT} 4 5 6 0 0 0.6 0.8\n")
    tr = read_pose_csv(tum)
    assert list(tr.t_ns) == [T0, T0 + DT]
    np.testing.assert_allclose(tr.positions[1], [4, 5, 6])
    np.testing.assert_allclose(tr.quats_wxyz[1], [0.8, 0, 0, 0.6])
    named = tmp_path / "named.csv"  # other order, other names, a text column that is not used
    named.write_text("timestamp,qw,qx,qy,qz,pos_x,pos_y,pos_z,note\n"
                     f"{T0 / S:.3f},0.8,0,0.6,0,7,8,9,start\n{(T0 + DT) / S:.3f},1,0,0,0,7.5,8,9,moving\n")
    tr = read_pose_csv(named)
    assert list(tr.t_ns) == [T0, T0 + DT]
    np.testing.assert_allclose(tr.positions[0], [7, 8, 9])
    np.testing.assert_allclose(tr.quats_wxyz[0], [0.8, 0, 0.6, 0])
    ros = tmp_path / "ros.csv"  # rostopic echo -p style: header stamps win over %time
    ros.write_text("%time,field.header.stamp,field.pose.position.x,field.pose.position.y,field.pose.position.z,"
                   "field.pose.orientation.x,field.pose.orientation.y,field.pose.orientation.z,field.pose.orientation.w\n"
                   f"{T0 + 5},{T0},1,2,3,0,0,0,1\n")
    tr = read_pose_csv(ros)
    assert list(tr.t_ns) == [T0]
    np.testing.assert_allclose(tr.positions[0], [1, 2, 3])
    np.testing.assert_allclose(tr.quats_wxyz[0], [1, 0, 0, 0])


def test_pose_csv_errors_name_file_and_column(tmp_path):
    bad = write_gt(tmp_path / "gt.csv", rows=["1.0,0,0,0,0,0,0,1", "2.0,0,abc,0,0,0,0,1"])
    with pytest.raises(HarnessError, match=r"gt\.csv: column 'y' is not numeric \(line 3: 'abc'\)"):
        read_pose_csv(bad)
    bad = write_gt(tmp_path / "t.csv", rows=["1.0,0,0,0,0,0,0,1", "n/a,0,0,0,0,0,0,1"])
    with pytest.raises(HarnessError, match=r"t\.csv: column 't' is not numeric \(line 3: 'n/a'\)"):
        read_pose_csv(bad)
    (tmp_path / "nox.csv").write_text("t,a,b,c,qx,qy,qz,qw\n1,0,0,0,0,0,0,1\n")
    with pytest.raises(HarnessError, match=r"nox\.csv: no x column \(looked for position\.x, x"):
        read_pose_csv(tmp_path / "nox.csv")
    bad = write_gt(tmp_path / "order.csv", header=False, rows=["1.0,0,0,0,5,6,7,8"])  # not a unit quaternion
    with pytest.raises(HarnessError, match=r"order\.csv: line 1: quaternion norm .* is not 1"):
        read_pose_csv(bad)
    bad = write_gt(tmp_path / "short.csv", rows=["1.0,0,0,0,0,0"])
    with pytest.raises(HarnessError, match=r"short\.csv: line 2: 6 fields, no column 'qw' \(column 8\)"):
        read_pose_csv(bad)


KALIBR = """cam0:
  camera_model: pinhole
  distortion_coeffs: [0.01, 0.02, 0.0, 0.0]
  distortion_model: radtan
  intrinsics: [600.0, 601.0, 320.0, 240.0]
  resolution: [640, 480]
  rostopic: /camera/color/image_raw
cam1:
  T_cn_cnm1:
  - [1.0, 0.0, 0.0, -0.05]
  - [0.0, 1.0, 0.0, 0.0]
  - [0.0, 0.0, 1.0, 0.0]
  - [0.0, 0.0, 0.0, 1.0]
  camera_model: pinhole
  distortion_coeffs: [-0.3, 0.1, 0.001, -0.002]
  distortion_model: radtan
  intrinsics: [41.0, 42.0, 19.5, 15.5]
  resolution: [40, 32]
  rostopic: /thermal/image_raw
"""


def write_zip(path, members: dict[str, str]):
    with zipfile.ZipFile(path, "w") as zf:
        for name, text in members.items():
            zf.writestr(name, text)
    return path


def test_calibration_zip_kalibr_camchain_is_read(tmp_path):
    make_bag(tmp_path / "handheld_indoor")
    write_zip(tmp_path / "calibration_results.zip", {"calibration_results/camchain-thermal_rgb.yaml": KALIBR,
                                                     "calibration_results/report.txt": "not yaml"})
    seq = open_sequence("indoor_aggresive_dark", dataset="vivid", root=tmp_path)
    cam = seq.camera
    assert (cam.fx, cam.fy, cam.cx, cam.cy) == (41.0, 42.0, 19.5, 15.5)  # cam1, the thermal topic, not cam0
    np.testing.assert_allclose(cam.dist, [-0.3, 0.1, 0.001, -0.002, 0.0])
    assert "calibration_results.zip:calibration_results/camchain-thermal_rgb.yaml (cam1)" in seq.calibration_source
    with pytest.raises(HarnessError, match=r"camchain-thermal_rgb\.yaml: cam1: calibrated at 40x32, images are 640x512"):
        read_calibration_zip(tmp_path / "calibration_results.zip", size=(640, 512))


def test_calibration_zip_other_yaml_and_nothing_found(tmp_path):
    z = write_zip(tmp_path / "a.zip", {"calib_ther_to_rgb.yaml": "K_Thermal: 41 0 19.5 0 42 15.5 0 0 1\n"
                                                                 "K_RGB: 600 0 320 0 601 240 0 0 1\nR: 1 0 0 0 1 0 0 0 1\n"})
    cal = read_calibration_zip(z)
    np.testing.assert_allclose(cal.K, [[41, 0, 19.5], [0, 42, 15.5], [0, 0, 1]])
    np.testing.assert_allclose(cal.dist, np.zeros(5))
    z = write_zip(tmp_path / "b.zip", {"rgb.yaml": "camera_matrix: {data: [1, 0, 0, 0, 1, 0, 0, 0, 1]}\n"})
    with pytest.raises(HarnessError, match=r"b\.zip: no thermal intrinsics found .*YAML files there: rgb\.yaml"):
        read_calibration_zip(z)
    (tmp_path / "c.zip").write_text("not a zip")
    with pytest.raises(HarnessError, match=r"c\.zip: cannot read the calibration archive"):
        read_calibration_zip(tmp_path / "c.zip")


def test_inline_calibration_wins_over_the_zip(tmp_path, monkeypatch):
    make_bag(tmp_path / "handheld_indoor")
    write_zip(tmp_path / "calibration_results.zip", {"x.yaml": "nothing: here\n"})  # would be an error if read
    user = tmp_path / "user.yaml"
    user.write_text("version: 1\ndatasets:\n  vivid:\n    calibration: {K: [[50, 0, 20], [0, 50, 16], [0, 0, 1]], "
                    "dist: [0, 0, 0, 0, 0]}\n")
    monkeypatch.setenv("TIDY_DATASETS", str(user))
    seq = open_sequence("indoor_aggresive_dark", dataset="vivid", root=tmp_path)
    assert seq.camera.fx == 50.0 and seq.calibration_source == "datasets.yaml"
