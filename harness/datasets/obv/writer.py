"""Writing any sequence as an OdomBeyondVision-style ROS1 bag, with its calibration texts beside it."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Callable

import numpy as np

from harness.core.sequence import Sequence
from harness.datasets import rosbag as rb
from harness.datasets.calib import format_kalibr_report, format_thermal_txt
from harness.datasets.obv.calibration import calibration_beside
from harness.datasets.obv.topics import ObvTopics
from harness.errors import HarnessError
from tidy.fileio import atomic_write

Progress = Callable[[int, int], None] | None


def write_obv_bag(seq: Sequence, path: str | Path, progress: Progress = None, topics: ObvTopics | None = None,
                  max_frames: int | None = None, compression: str = "none") -> Path:
    """Write ``seq`` as an OdomBeyondVision-style ROS1 bag plus calibration text beside it.

    Topics: thermal mono16/mono8 ``topics.image``; ``/imu/data`` (IMU stamps ``t_cam + offset``, the
    offset being ``seq.imu_time_offset_s`` when present, else 0); ground truth ``/aft_mapped_to_init``
    (``nav_msgs/Odometry`` holding the frames' ``gt_pose``: the camera pose); clean frames, right
    frames and depth (32FC1 metres) on the extra topics when the frames carry them. Beside the bag:
    ``<stem>_thermal.txt`` (K, distortion, stereo) and, with ``seq.T_imu_cam``, ``<stem>_imu_cam.txt``
    (Kalibr style). ``compression``: ``"none"`` or ``"lz4"`` (ROS1 chunk compression; rosbags and
    rosbag both read it). The bag is written under a temporary name and renamed at the end.
    """
    from rosbags.rosbag1 import Writer

    topics = topics or ObvTopics()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.part{os.getpid()}.bag")  # the ROS1 writer wants a .bag name
    if tmp.exists():
        tmp.unlink()
    ts = rb.typestore_for(False)
    offset_s = float(getattr(seq, "imu_time_offset_s", 0.0) or 0.0)
    off_ns = int(round(offset_s * 1e9))
    total = seq.n_frames or 0
    if max_frames is not None:
        total = min(total, max_frames) if total else max_frames
    conns: dict[str, object] = {}
    types = {"image": "sensor_msgs/msg/Image", "clean": "sensor_msgs/msg/Image", "right": "sensor_msgs/msg/Image",
             "clean_right": "sensor_msgs/msg/Image", "depth": "sensor_msgs/msg/Image",
             "imu": "sensor_msgs/msg/Imu", "gt": "nav_msgs/msg/Odometry"}
    if compression not in ("none", "lz4"):
        raise HarnessError(f"write_obv_bag: unknown compression {compression!r}; valid: none, lz4")
    writer = Writer(tmp)
    if compression == "lz4":
        writer.set_compression(Writer.CompressionFormat.LZ4)
    try:
        with writer as w:
            def put(kind: str, t_ns: int, msg) -> None:
                topic = getattr(topics, kind)
                if topic is None:
                    return
                if kind not in conns:
                    conns[kind] = w.add_connection(topic, types[kind], typestore=ts)
                w.write(conns[kind], int(t_ns), ts.serialize_ros1(msg, types[kind]))

            n = 0
            for fr in seq.frames(max_frames=max_frames):
                if fr.imu is not None:
                    for k in range(len(fr.imu)):
                        t_imu = int(fr.imu.t_ns[k]) + off_ns
                        put("imu", t_imu, rb.imu_message(ts, t_imu, fr.imu.gyro[k], fr.imu.accel[k], seq=k))
                t = int(fr.t_ns)
                put("image", t, rb.image_message(ts, fr.image, t, "flir_boson", n))
                if fr.clean is not None:
                    put("clean", t, rb.image_message(ts, fr.clean, t, "flir_boson", n))
                if fr.right is not None:
                    put("right", t, rb.image_message(ts, fr.right, t, "flir_boson_right", n))
                if fr.clean_right is not None:
                    put("clean_right", t, rb.image_message(ts, fr.clean_right, t, "flir_boson_right", n))
                if fr.gt_depth is not None:
                    put("depth", t, rb.image_message(ts, np.asarray(fr.gt_depth, np.float32), t, "flir_boson", n))
                if fr.gt_pose is not None:
                    put("gt", t, rb.odometry_message(ts, t, fr.gt_pose.position, fr.gt_pose.quat_wxyz, seq=n))
                n += 1
                if progress is not None:
                    progress(n, max(total, n))
        if n == 0:
            raise HarnessError(f"{path}: sequence {seq.name!r} yielded no frames; nothing written")
        stereo = getattr(seq, "stereo", None)
        cal = format_thermal_txt(seq.camera.K, seq.camera.dist, None if stereo is None else stereo.R,
                                 None if stereo is None else stereo.t)
        atomic_write(calibration_beside(path)[0], cal)
        if getattr(seq, "T_imu_cam", None) is not None:
            atomic_write(calibration_beside(path)[1], format_kalibr_report(seq.T_imu_cam, offset_s))
        tmp.replace(path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path
