"""MS2 and ViViD readers on folder trees written here with cv2/numpy; their writers read back."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from fixtures_formats import DT, H, T0, W, TinySequence, image_msg, pattern, pose_stamped_msg, ros1_store, write_ros1

from harness.datasets.ms2.reader import MS2Sequence, read_split
from harness.datasets.ms2.writer import write_ms2
from harness.datasets.vivid.bag import VividBagSequence
from harness.datasets.vivid.pose_csv import read_pose_csv
from harness.datasets.vivid.shin import ShinVividSequence
from harness.datasets.vivid.writer import write_vivid
from harness.errors import HarnessError

SEQ = "_2021-08-06-10-59-33"


def make_ms2(root, n=3, stamps=True, depth=True, odom=True):
    s = root / "sync_data" / SEQ
    (s / "thr" / "img_left").mkdir(parents=True)
    (s / "thr" / "img_right").mkdir(parents=True)
    for i in range(n):
        cv2.imwrite(str(s / "thr" / "img_left" / f"{i:06d}.png"), pattern(i))
        cv2.imwrite(str(s / "thr" / "img_right" / f"{i:06d}.png"), pattern(i) + 5)
    if stamps:
        (s / "thr" / "img_left_timestamp.txt").write_text("".join(f"{1628215173.5 + i / 15:.6f}\n" for i in range(n)))
    cal = {"K_thrL": np.array([[400.0, 0, 320], [0, 401.0, 128], [0, 0, 1]]),
           "K_thrR": np.array([[400.0, 0, 321], [0, 401.0, 128], [0, 0, 1]]),
           "R_thrR": np.eye(3), "T_thrR": np.array([[-299.5], [1.0], [2.0]]), "K_rgbL": np.eye(3)}
    np.save(s / "calib.npy", cal, allow_pickle=True)
    if depth:
        d = root / "proj_depth" / SEQ / "thr" / "depth_filtered"
        d.mkdir(parents=True)
        for i in range(n):
            dep = np.zeros((H, W), np.uint16)
            dep[10, 20] = 256 * (5 + i) + 128  # (5 + i).5 metres
            cv2.imwrite(str(d / f"{i:06d}.png"), dep)
    if odom:
        o = root / "odom" / SEQ / "thr"
        o.mkdir(parents=True)
        for i in range(n):
            T = np.eye(4)
            T[:3, 3] = [0.0, 0.0, 1.5 * i]  # forward along z
            c, sn = np.cos(0.2 * i), np.sin(0.2 * i)
            T[:3, :3] = [[c, 0, sn], [0, 1, 0], [-sn, 0, c]]
            np.savetxt(o / f"{i:06d}.txt", T)
    (root / "train_list.txt").write_text(f"{SEQ}\n_2021-08-06-11-37-46\n")
    return root


def test_ms2_reader(tmp_path):
    seq = MS2Sequence(make_ms2(tmp_path), SEQ)
    assert len(seq) == 3 and seq.bit_depth == 16 and (seq.camera.width, seq.camera.height) == (W, H)
    assert seq.camera.fx == 400.0 and seq.camera.fy == 401.0
    np.testing.assert_allclose(seq.stereo.t, [-0.2995, 0.001, 0.002])  # mm -> m
    assert seq.stereo.baseline == pytest.approx(np.linalg.norm([0.2995, 0.001, 0.002]))
    assert seq.stereo.right_camera.cx == 321
    fr = list(seq.frames())
    assert fr[0].t_ns == 1628215173_500000000 and fr[1].t_ns - fr[0].t_ns == pytest.approx(66_666_667, abs=1000)
    np.testing.assert_array_equal(fr[2].image, pattern(2))
    np.testing.assert_array_equal(fr[2].right, pattern(2) + 5)
    assert fr[1].gt_depth[10, 20] == 6.5 and fr[1].gt_depth[0, 0] == 0.0 and fr[1].gt_depth.dtype == np.float32
    np.testing.assert_allclose(fr[2].gt_pose.position, [0, 0, 3.0])
    np.testing.assert_allclose(fr[2].gt_pose.quat_wxyz, [np.cos(0.2), 0, np.sin(0.2), 0], atol=1e-12)
    gt = seq.ground_truth()
    assert len(gt) == 3 and gt.length_m == pytest.approx(3.0)
    assert read_split(tmp_path, "train") == [SEQ, "_2021-08-06-11-37-46"]
    with pytest.raises(HarnessError, match="valid: train"):
        read_split(tmp_path, "bogus")


def test_ms2_bad_input(tmp_path):
    root = make_ms2(tmp_path)
    (root / "sync_data" / SEQ / "thr" / "img_left_timestamp.txt").write_text("1.0\n2.0\n")
    with pytest.raises(HarnessError, match=r"img_left_timestamp\.txt: 2 timestamps for 3 images"):
        MS2Sequence(root, SEQ)
    (root / "sync_data" / SEQ / "calib.npy").unlink()
    (root / "sync_data" / SEQ / "thr" / "img_left_timestamp.txt").unlink()
    with pytest.raises(HarnessError, match=r"calib\.npy: MS2 calibration not found"):
        MS2Sequence(root, SEQ)
    with pytest.raises(HarnessError, match="img_left: MS2 thermal images not found"):
        MS2Sequence(root, "_nope")


def test_ms2_changing_size(tmp_path):
    root = make_ms2(tmp_path)
    cv2.imwrite(str(root / "sync_data" / SEQ / "thr" / "img_left" / "000002.png"), pattern(2, w=10))
    with pytest.raises(HarnessError, match=r"000002\.png: frame 2 is 10x48"):
        list(MS2Sequence(root, SEQ).frames())


def test_ms2_writer(tmp_path):
    seq = TinySequence(3, stereo=True)
    write_ms2(seq, tmp_path, "_synth")
    s = tmp_path / "sync_data" / "_synth"
    np.testing.assert_array_equal(cv2.imread(str(s / "thr" / "img_left" / "000001.png"), cv2.IMREAD_UNCHANGED), pattern(1))
    cal = np.load(s / "calib.npy", allow_pickle=True).item()
    np.testing.assert_allclose(cal["T_thrR"].ravel(), [-100.0, 0, 0])  # metres -> mm
    d = cv2.imread(str(tmp_path / "proj_depth" / "_synth" / "thr" / "depth_filtered" / "000002.png"), cv2.IMREAD_UNCHANGED)
    assert d.dtype == np.uint16 and d[0, 0] == round(1.2 * 256)
    T2 = np.loadtxt(tmp_path / "odom" / "_synth" / "thr" / "000002.txt")
    np.testing.assert_allclose(T2[:3, 3], [0.2, 0.4, 0.6], atol=1e-9)  # first pose is identity
    np.testing.assert_allclose(np.loadtxt(tmp_path / "odom" / "_synth" / "thr" / "000000.txt"), np.eye(4), atol=1e-12)
    back = MS2Sequence(tmp_path, "_synth")
    fr = list(back.frames())
    assert [f.t_ns - T0 for f in fr] == [0, DT, 2 * DT]
    np.testing.assert_allclose(back.stereo.t, [-0.1, 0, 0])
    with pytest.raises(HarnessError, match="already exists"):
        write_ms2(seq, tmp_path, "_synth")


def make_shin(folder, n=3):
    (folder / "Thermal").mkdir(parents=True)
    (folder / "Depth_T").mkdir()
    rows = []
    for i in range(n):
        cv2.imwrite(str(folder / "Thermal" / f"{i:06d}.png"), pattern(i))
        np.save(folder / "Depth_T" / f"{i:06d}.npy", np.full((H, W), 2.0 + i, np.float32))
        T = np.eye(4)[:3]
        T[:, 3] = [i, -i, 0.5 * i]
        rows.append(T.reshape(-1))
    np.savetxt(folder / "poses_T.txt", np.array(rows))
    np.savetxt(folder / "cam_T.txt", np.array([[200.0, 0, 160], [0, 201.0, 128], [0, 0, 1]]))
    return folder


def test_shin_vivid_folder(tmp_path):
    seq = ShinVividSequence(make_shin(tmp_path / "robust_dark"), fps=10.0)
    assert seq.camera.fy == 201.0 and seq.bit_depth == 14 and len(seq) == 3
    fr = list(seq.frames())
    assert [f.t_ns for f in fr] == [0, 100_000_000, 200_000_000]  # no stamps: i / fps
    np.testing.assert_array_equal(fr[1].image, pattern(1))
    assert fr[2].gt_depth[0, 0] == 4.0
    np.testing.assert_allclose(fr[2].gt_pose.position, [2, -2, 1])  # row-major 3x4: translation is column 3
    (tmp_path / "robust_dark" / "poses_T.txt").write_text("1 2 3\n")
    with pytest.raises(HarnessError, match=r"poses_T\.txt: expected N x 12"):
        ShinVividSequence(tmp_path / "robust_dark").ground_truth()


def test_vivid_writer(tmp_path):
    write_vivid(TinySequence(3), tmp_path / "v")
    rows = np.loadtxt(tmp_path / "v" / "poses_T.txt")
    assert rows.shape == (3, 12)
    np.testing.assert_allclose(rows[2, [3, 7, 11]], [0.2, 0.4, 0.6])
    np.testing.assert_allclose(np.load(tmp_path / "v" / "Depth_T" / "000001.npy")[0, 0], 1.1, rtol=1e-6)
    back = ShinVividSequence(tmp_path / "v")
    np.testing.assert_array_equal(list(back.frames())[2].image, pattern(2))
    np.testing.assert_allclose(back.camera.K, TinySequence().camera.K)


def test_vivid_bag_header_stamps_and_csv(tmp_path):
    ts = ros1_store()
    topic = "/thermal/image_raw"
    msgs = []
    for i in range(3):
        stamp = T0 + i * DT
        img = (pattern(i) % 16384).astype(np.uint16)
        msgs.append((topic, "sensor_msgs/msg/Image", stamp + 5_000_000, image_msg(ts, img, stamp)))  # recorded 5 ms late
    msgs.append(("/other", "geometry_msgs/msg/PoseStamped", T0, pose_stamped_msg(ts, T0, [0, 0, 0], [0, 0, 0, 1])))
    bag = write_ros1(tmp_path / "dark_robust.bag", msgs)
    (tmp_path / "gt.csv").write_text(
        "#time,x,y,z,qx,qy,qz,qw\n" + "".join(f"{(T0 + i * DT) // 10**9}.{(T0 + i * DT) % 10**9:09d},{i},{0},{0},0,0,0,1\n" for i in range(3))
    )
    seq = VividBagSequence(bag, topic, gt_csv=tmp_path / "gt.csv")
    fr = list(seq.frames())
    assert seq.bit_depth == 14
    assert [f.t_ns - T0 for f in fr] == [0, DT, 2 * DT]  # header stamps, not record times
    np.testing.assert_allclose(fr[2].gt_pose.position, [2, 0, 0], atol=1e-6)
    # header-less TUM order, ns times
    (tmp_path / "tum.txt").write_text("".join(f"{T0 + i} {i} 0 0 0 0 0.7071067811865476 0.7071067811865476\n" for i in range(2)))
    tr = read_pose_csv(tmp_path / "tum.txt")
    assert tr.t_ns[1] == T0 + 1
    np.testing.assert_allclose(tr.quats_wxyz[0], [0.70710678, 0, 0, 0.70710678])
    with pytest.raises(HarnessError, match=r"dark_robust\.bag: topic '/flir' not in bag"):
        VividBagSequence(bag, "/flir")
