"""OdomBeyondVision reader and writer on tiny bags written here with rosbags directly."""

from __future__ import annotations

import csv
import tracemalloc

import numpy as np
import pytest
from fixtures_formats import (
    DT, H, KALIBR_TXT, T0, THERMAL_TXT, W, TinySequence, image_msg, obv_messages, pattern, ros1_store,
    write_ros1,
)

from harness.datasets.calib import parse_kalibr_report, parse_thermal_txt
from harness.datasets.obv.bag import ObvBagSequence
from harness.datasets.obv.calibration import load_calibration
from harness.datasets.obv.extracted import ObvExtractedSequence
from harness.datasets.obv.topics import ObvTopics, topic_csv_name
from harness.datasets.obv.writer import write_obv_bag
from harness.datasets.rosbag import decode_image
from harness.errors import HarnessError


@pytest.fixture
def calib(tmp_path):
    (tmp_path / "thermal.txt").write_text(THERMAL_TXT)
    (tmp_path / "imu_cam.txt").write_text(KALIBR_TXT)
    return load_calibration(tmp_path / "x.bag", tmp_path / "thermal.txt", tmp_path / "imu_cam.txt", None)


def test_calibration_text_parsing(tmp_path, calib):
    assert calib.K[0, 0] == 418.36655225 and calib.K[1, 2] == 249.93661988 and calib.K[2, 2] == 1.0
    np.testing.assert_allclose(calib.dist, [-0.447576491, 0.280040449, -0.000433974174, 3.13641216e-06, -0.105753128])
    # T_ic (cam0 to imu0) is taken as is, not the inverse T_ci printed before it
    np.testing.assert_allclose(calib.T_imu_cam[0], [-0.999272, -0.03814874, -0.00038945, 0.02803435])
    np.testing.assert_allclose(calib.T_imu_cam[:3, 3], [0.02803435, -0.06177305, -0.09881003])
    assert calib.imu_time_offset_s == pytest.approx(-0.0288)
    # T_ci alone is inverted
    (tmp_path / "ci.txt").write_text(KALIBR_TXT.split("T_ic:")[0] + "timeshift cam0 to imu0: [s]\n0.01\n")
    T, shift = parse_kalibr_report(tmp_path / "ci.txt")
    np.testing.assert_allclose(T[:3, 3], [0.02803435, -0.06177305, -0.09881003], atol=2e-6)
    assert shift == 0.01
    (tmp_path / "bad.txt").write_text("nothing here [1 2 3]\n")
    with pytest.raises(HarnessError, match="bad.txt"):
        parse_thermal_txt(tmp_path / "bad.txt")


def test_bag_frames_pixels_stamps_imu_gt(tmp_path, calib):
    bag = write_ros1(tmp_path / "a.bag", obv_messages(5, imu_per_frame=3, imu_offset_ns=-28_800_000))
    seq = ObvBagSequence(bag, calib)
    assert len(seq) == 5 and (seq.camera.width, seq.camera.height) == (W, H) and seq.bit_depth == 16
    assert seq.camera.fx == 418.36655225 and seq.has_imu and seq.stereo is None
    frames = list(seq.frames())
    assert [f.t_ns - T0 for f in frames] == [0, DT, 2 * DT, 3 * DT, 4 * DT]
    for i, f in enumerate(frames):
        assert f.image.dtype == np.uint16 and f.image[0, 0] == 1000 * i and f.image[2, 5] == 1000 * i + 25
        np.testing.assert_array_equal(f.image, pattern(i))
        # IMU stamped t_cam - 28.8 ms on the IMU clock comes back on the camera clock: 3 per frame
        assert len(f.imu) == 3
        assert f.imu.t_ns[-1] == f.t_ns
        np.testing.assert_array_equal(f.imu.t_ns - T0, [(i - 1) * DT + (k + 1) * DT // 3 for k in range(3)])
        np.testing.assert_allclose(f.imu.gyro[:, 2], [0, 1, 2])
        np.testing.assert_allclose(f.imu.accel[:, 1], 9.81)
        # GT: ROS xyzw -> wxyz, metres
        np.testing.assert_allclose(f.gt_pose.position, [i / 10, 2 * i / 10, 3 * i / 10])
        np.testing.assert_allclose(f.gt_pose.quat_wxyz, [np.cos(0.05 * i), 0, 0, np.sin(0.05 * i)], atol=1e-12)
    gt = seq.ground_truth()
    assert len(gt) == 5 and gt.t_ns[1] - gt.t_ns[0] == DT
    assert gt.length_m == pytest.approx(4 * np.sqrt(0.01 + 0.04 + 0.09))
    info = seq.info()
    assert info.frames == 5 and info.gt_poses == 5 and info.duration_s == pytest.approx(4 * DT * 1e-9)
    assert info.imu_rate_hz == pytest.approx(90.0, rel=1e-6)
    assert list(seq.frames(max_frames=2))[-1].index == 1


def test_gt_interpolated_between_samples(tmp_path, calib):
    msgs = [m for m in obv_messages(5) if m[0] != "/aft_mapped_to_init" or (m[2] - T0) // DT in (0, 4)]
    seq = ObvBagSequence(write_ros1(tmp_path / "a.bag", msgs), calib)
    f2 = list(seq.frames())[2]
    np.testing.assert_allclose(f2.gt_pose.position, [0.2, 0.4, 0.6], atol=1e-9)
    np.testing.assert_allclose(f2.gt_pose.quat_wxyz, [np.cos(0.1), 0, 0, np.sin(0.1)], atol=1e-9)


def test_body_cam_transform_applied(tmp_path, calib):
    T_bc = np.eye(4)
    T_bc[:3, 3] = [0.0, 0.0, 0.5]
    seq = ObvBagSequence(write_ros1(tmp_path / "a.bag", obv_messages(2)), calib, T_body_cam=T_bc)
    np.testing.assert_allclose(seq.ground_truth().positions[0], [0, 0, 0.5])


@pytest.mark.parametrize("encoding,dtype", [("mono16", np.uint16), ("16UC1", np.uint16), ("mono8", np.uint8),
                                            ("8UC1", np.uint8), ("weird", np.uint16), ("", np.uint8)])
def test_encodings(tmp_path, calib, encoding, dtype):
    msgs = obv_messages(2, with_gt=False, dtype=dtype, encoding=encoding)
    seq = ObvBagSequence(write_ros1(tmp_path / "a.bag", msgs), calib)
    frames = list(seq.frames())
    assert seq.bit_depth == (8 if dtype == np.uint8 else 16)
    np.testing.assert_array_equal(frames[1].image, pattern(1, dtype))


def test_decode_bigendian_and_padded_step():
    ts = ros1_store()
    img = pattern(3)
    out = decode_image(image_msg(ts, img, 1, bigendian=True, pad=6))
    assert out.dtype == np.uint16 and out.dtype.byteorder in ("=", "<")
    np.testing.assert_array_equal(out, img)
    out = decode_image(image_msg(ts, img, 1, encoding="odd", pad=0))
    np.testing.assert_array_equal(out, img)


def test_unexpected_encoding_is_clear(tmp_path, calib):
    ts = ros1_store()
    msg = image_msg(ts, np.zeros((H, W * 3), np.uint8), T0, encoding="rgb8")
    msg = ts.types["sensor_msgs/msg/Image"](header=msg.header, height=H, width=W, encoding="rgb8", is_bigendian=0,
                                            step=W * 3, data=msg.data)
    bag = write_ros1(tmp_path / "rgb.bag", [("/flir_boson/image_raw", "sensor_msgs/msg/Image", T0, msg)])
    with pytest.raises(HarnessError, match=r"rgb\.bag.*unexpected image encoding 'rgb8'"):
        ObvBagSequence(bag, calib)


def test_uav_pose_stamped_gt(tmp_path, calib):
    topic = "/vrpn_client_node/X500_pglite/pose"
    bag = write_ros1(tmp_path / "u.bag", obv_messages(3, dtype=np.uint8, gt_topic=topic))
    seq = ObvBagSequence(bag, calib, ObvTopics(gt=topic))
    f = list(seq.frames())[2]
    assert f.image.dtype == np.uint8 and seq.bit_depth == 8
    np.testing.assert_allclose(f.gt_pose.position, [0.2, 0.4, 0.6])


def test_truncated_bag(tmp_path, calib):
    bag = write_ros1(tmp_path / "a.bag", obv_messages(20))
    data = bag.read_bytes()
    cut = tmp_path / "cut.bag"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(HarnessError, match=r"cut\.bag"):
        list(ObvBagSequence(cut, calib).frames())
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"#ROSBAG V2.0\n" + b"\x00" * 100)
    with pytest.raises(HarnessError, match=r"junk\.bag.*cannot open bag"):
        ObvBagSequence(junk, calib)


def test_missing_topic_and_calibration(tmp_path, calib):
    bag = write_ros1(tmp_path / "a.bag", obv_messages(2))
    with pytest.raises(HarnessError, match=r"a\.bag: topic '/thermal' not in bag; topics there: .*/flir_boson/image_raw"):
        ObvBagSequence(bag, calib, ObvTopics(image="/thermal"))
    with pytest.raises(HarnessError, match=r"a\.bag: no thermal calibration found \(looked at .*a_thermal\.txt"):
        load_calibration(bag, None, None, None)
    (tmp_path / "a_thermal.txt").write_text(THERMAL_TXT)
    assert load_calibration(bag, None, None, None).K[0, 0] == 418.36655225


def test_changing_frame_size(tmp_path, calib):
    ts = ros1_store()
    msgs = [("/flir_boson/image_raw", "sensor_msgs/msg/Image", T0, image_msg(ts, pattern(0), T0)),
            ("/flir_boson/image_raw", "sensor_msgs/msg/Image", T0 + DT, image_msg(ts, pattern(1, w=32), T0 + DT))]
    seq = ObvBagSequence(write_ros1(tmp_path / "s.bag", msgs), calib)
    with pytest.raises(HarnessError, match=r"s\.bag.*frame 1 is 32x48, earlier frames were 64x48"):
        list(seq.frames())


def test_gt_not_overlapping(tmp_path, calib):
    msgs = obv_messages(3, with_gt=False)
    ts = ros1_store()
    from fixtures_formats import odom_msg

    late = T0 + 100 * 10**9
    msgs.append(("/aft_mapped_to_init", "nav_msgs/msg/Odometry", late, odom_msg(ts, late, [0, 0, 0], [0, 0, 0, 1])))
    seq = ObvBagSequence(write_ros1(tmp_path / "g.bag", msgs), calib)
    with pytest.raises(HarnessError, match=r"g\.bag: ground truth .* does not overlap the images"):
        list(seq.frames())


def test_extracted_layout(tmp_path, calib):
    import cv2

    d = tmp_path / "H_x"
    (d / "thermal").mkdir(parents=True)
    for i in range(3):
        cv2.imwrite(str(d / "thermal" / f"{T0 + i * DT}.png"), pattern(i))
    assert topic_csv_name("/aft_mapped_to_init") == "_slash_aft_mapped_to_init.csv"
    with open(d / "_slash_aft_mapped_to_init.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["rosbagTimestamp", "header", "seq", "frame_id", "x", "y", "z", "x", "y", "z", "w"])
        for i in range(3):
            w.writerow([T0 + i * DT, "", i, "camera_init", i, 2 * i, 3 * i, 0, 0, np.sin(0.05 * i), np.cos(0.05 * i)])
    with open(d / "_slash_imu_slash_data.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["rosbagTimestamp", "x", "y", "z", "w", "x", "y", "z", "x", "y", "z"])
        for k in range(9):  # IMU clock = camera - 28.8 ms
            t = T0 - DT + (k + 1) * DT // 3 - 28_800_000
            w.writerow([t, 0, 0, 0, 1, 0.1, 0.2, k, 0, 9.81, 0])
    seq = ObvExtractedSequence(d, calib)
    frames = list(seq.frames())
    assert [f.t_ns - T0 for f in frames] == [0, DT, 2 * DT]
    np.testing.assert_array_equal(frames[2].image, pattern(2))
    assert [len(f.imu) for f in frames] == [3, 3, 3]
    np.testing.assert_allclose(frames[1].imu.gyro[:, 2], [3, 4, 5])
    np.testing.assert_allclose(frames[2].gt_pose.position, [2, 4, 6])
    np.testing.assert_allclose(frames[2].gt_pose.quat_wxyz, [np.cos(0.1), 0, 0, np.sin(0.1)])


def test_writer_reads_back_with_rosbags(tmp_path):
    from rosbags.highlevel import AnyReader

    seq = TinySequence(3, stereo=True)
    calls = []
    bag = write_obv_bag(seq, tmp_path / "out" / "w.bag", progress=lambda n, t: calls.append((n, t)))
    assert calls == [(1, 3), (2, 3), (3, 3)]
    assert not list((tmp_path / "out").glob(".*part*"))
    with AnyReader([bag]) as r:
        topics = {c.topic: c.msgtype for c in r.connections}
        assert topics["/flir_boson/image_raw"] == "sensor_msgs/msg/Image"
        assert topics["/imu/data"] == "sensor_msgs/msg/Imu"
        assert topics["/aft_mapped_to_init"] == "nav_msgs/msg/Odometry"
        assert {"/flir_boson/image_clean", "/flir_boson_right/image_raw", "/thermal/depth"} <= set(topics)
        imgs, imus, odo, depth = [], [], [], []
        for c, t, raw in r.messages():
            m = r.deserialize(raw, c.msgtype)
            if c.topic == "/flir_boson/image_raw":
                assert m.encoding == "mono16" and m.step == 2 * W
                imgs.append((t, np.frombuffer(m.data, "<u2").reshape(H, W)))
            elif c.topic == "/imu/data":
                imus.append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec)
            elif c.topic == "/aft_mapped_to_init":
                odo.append((m.pose.pose.position.z, m.pose.pose.orientation.z, m.pose.pose.orientation.w))
            elif c.topic == "/thermal/depth":
                assert m.encoding == "32FC1"
                depth.append(np.frombuffer(m.data, "<f4")[0])
    assert [t - T0 for t, _ in imgs] == [0, DT, 2 * DT]
    np.testing.assert_array_equal(imgs[2][1], pattern(2))
    # IMU on its own clock: camera stamps + (-28.8 ms)
    assert sorted(imus)[0] == T0 - 28_800_000 and len(imus) == 5
    np.testing.assert_allclose(odo[2], [0.6, np.sin(0.1), np.cos(0.1)])
    np.testing.assert_allclose(depth, [1.0, 1.1, 1.2], rtol=1e-6)
    assert (tmp_path / "out" / "w_thermal.txt").is_file() and (tmp_path / "out" / "w_imu_cam.txt").is_file()
    # and the reader gets everything back
    cal = load_calibration(bag, None, None, None)
    np.testing.assert_allclose(cal.K, seq.camera.K)
    np.testing.assert_allclose(cal.dist, seq.camera.dist)
    assert cal.imu_time_offset_s == pytest.approx(-0.0288)
    rd = ObvBagSequence(bag, cal)
    fr = list(rd.frames())
    assert [len(f.imu) for f in fr] == [1, 2, 2]
    assert fr[1].imu.t_ns[0] == T0 + DT - DT // 2
    np.testing.assert_array_equal(fr[1].clean, pattern(1) + 1)
    np.testing.assert_array_equal(fr[1].right, pattern(1) + 2)
    np.testing.assert_array_equal(fr[1].clean_right, pattern(1) + 3)
    assert fr[2].gt_depth.dtype == np.float32 and fr[2].gt_depth[0, 0] == pytest.approx(1.2)
    np.testing.assert_allclose(rd.stereo.t, [-0.1, 0, 0])
    np.testing.assert_allclose(rd.T_imu_cam[:3, 3], [0.01, 0.02, 0.03])


def test_writer_empty_sequence_leaves_nothing(tmp_path):
    seq = TinySequence(0)
    with pytest.raises(HarnessError, match="no frames"):
        write_obv_bag(seq, tmp_path / "e.bag")
    assert list(tmp_path.iterdir()) == []


def _long_bag(path, n):
    ts = ros1_store()
    from rosbags.rosbag1 import Writer

    with Writer(path) as w:
        c = w.add_connection("/flir_boson/image_raw", "sensor_msgs/msg/Image", typestore=ts)
        base = pattern(0)
        for i in range(n):
            t = T0 + i * DT
            w.write(c, t, ts.serialize_ros1(image_msg(ts, base, t), "sensor_msgs/msg/Image"))
    return path


def _peak(seq) -> int:
    tracemalloc.start()
    n = 0
    for f in seq.frames():
        n += int(f.image[0, 0] == 0)
    _cur, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak, n


def test_long_bag_streams_in_flat_memory(tmp_path, calib):
    short = ObvBagSequence(_long_bag(tmp_path / "s.bag", 200), calib)
    long = ObvBagSequence(_long_bag(tmp_path / "l.bag", 2000), calib)
    p_short, n_short = _peak(short)
    p_long, n_long = _peak(long)
    assert (n_short, n_long) == (200, 2000)
    frame_bytes = W * H * 2
    # holding the frames would cost 1800 * 6 KB = 11 MB more; allow the bag index (~100 B a message)
    assert p_long - p_short < 300 * frame_bytes, (p_short, p_long)


def test_kalibr_camchain_yaml(tmp_path):
    T_ci = np.eye(4)
    T_ci[:3, 3] = [0.1, 0.2, 0.3]
    rows = "\n".join(f"  - [{', '.join(map(str, r))}]" for r in T_ci)
    (tmp_path / "camchain-imucam.yaml").write_text(f"cam0:\n  T_cam_imu:\n{rows}\n  timeshift_cam_imu: -0.0288\n")
    T, shift = parse_kalibr_report(tmp_path / "camchain-imucam.yaml")
    np.testing.assert_allclose(T[:3, 3], [-0.1, -0.2, -0.3])  # T_cam_imu inverted to T_imu_cam
    assert shift == -0.0288


def test_imu_recorded_after_its_frame_is_waited_for(tmp_path, calib):
    """IMU clock 50 ms ahead: samples for frame i are recorded after frame i's image."""
    from harness.datasets.calib import ThermalCalibration

    cal = ThermalCalibration(calib.K, calib.dist, calib.T_imu_cam, 0.05)
    bag = write_ros1(tmp_path / "a.bag", obv_messages(4, imu_per_frame=3, imu_offset_ns=50_000_000))
    fr = list(ObvBagSequence(bag, cal).frames())
    assert [len(f.imu) for f in fr] == [3, 3, 3, 3]
    assert all(f.imu.t_ns[-1] == f.t_ns for f in fr)


def test_aux_topics_matched_by_stamp_in_any_order(tmp_path, calib):
    ts = ros1_store()
    msgs = obv_messages(4, with_gt=False, imu_per_frame=0)
    for i in (0, 2, 3):  # no clean image for frame 1; clean recorded 1 ms *before* its frame
        t = T0 + i * DT
        msgs.append(("/flir_boson/image_clean", "sensor_msgs/msg/Image", t - 1_000_000, image_msg(ts, pattern(i) + 7, t)))
    fr = list(ObvBagSequence(write_ros1(tmp_path / "a.bag", msgs), calib).frames())
    assert [f.clean is None for f in fr] == [False, True, False, False]
    np.testing.assert_array_equal(fr[3].clean, pattern(3) + 7)
    assert fr[0].imu is None  # no IMU topic in this bag


def test_synthetic_stereo_round_trip(tmp_path):
    from harness.datasets.synthetic import sequence as synthetic

    src = synthetic.SyntheticSequence(frames=2, stereo=True, width=64, height=48, seed=5)
    bag = write_obv_bag(src, tmp_path / "s.bag")
    rd = ObvBagSequence(bag, load_calibration(bag, None, None, None))
    assert rd.stereo is not None and rd.stereo.baseline == pytest.approx(src.stereo.baseline)
    for a, b in zip(rd.frames(), src.frames()):
        np.testing.assert_array_equal(a.right, b.right)
        np.testing.assert_array_equal(a.clean_right, b.clean_right)
        np.testing.assert_array_equal(a.clean, b.clean)
        np.testing.assert_allclose(a.gt_pose.quat_wxyz, b.gt_pose.quat_wxyz, atol=1e-12)
