"""Tiny fixtures in the real dataset formats, built directly with rosbags / cv2 / numpy.

These helpers deliberately do not use the harness writers or message helpers, so reader tests
check the readers against independently written files.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

import numpy as np

from harness.core.sequence import CameraModel, Frame, ImuBatch, Pose, Sequence, StereoExtrinsics, Trajectory

W, H = 64, 48
K_HANDHELD = np.array([[418.36655225, 0, 314.46372441], [0, 418.24870226, 249.93661988], [0, 0, 1]])
DIST_HANDHELD = np.array([-0.447576491, 0.280040449, -0.000433974174, 0.00000313641216, -0.105753128])

THERMAL_TXT = """Thermal camera intrinsics (from MATLAB calibrator)
camera matrix:
[[418.36655225   0.         314.46372441]
 [  0.         418.24870226 249.93661988]
 [  0.           0.           1.        ]]
distortion coefficients:
[[-4.47576491e-01  2.80040449e-01 -4.33974174e-04  3.13641216e-06
  -1.05753128e-01]]
"""

KALIBR_TXT = """Calibration results
===================
Normalized Residuals
----------------------------
Reprojection error (cam0):     mean 0.2, median 0.18, std: 0.1

Transformation (cam0):
-----------------------
T_ci:  (imu0 to cam0):
[[-0.99927193  0.00081491  0.03814202  0.0318331 ]
 [-0.03814874 -0.01113781 -0.99921    -0.09835051]
 [-0.00038945 -0.99993764  0.01116079 -0.06065548]
 [ 0.          0.          0.          1.        ]]

T_ic:  (cam0 to imu0):
[[-0.999272   -0.03814874 -0.00038945  0.02803435]
 [ 0.00081491 -0.01113781 -0.99993764 -0.06177305]
 [ 0.03814202 -0.99921     0.01116079 -0.09881003]
 [ 0.          0.          0.          1.        ]]

timeshift cam0 to imu0: [s] (t_imu = t_cam + shift)
-0.0288
"""


def pattern(i: int, dtype=np.uint16, w: int = W, h: int = H) -> np.ndarray:
    """Frame ``i``'s known pixels: value(y, x) = 1000*i + 10*y + x (mod the dtype range)."""
    yy, xx = np.mgrid[0:h, 0:w]
    v = 1000 * i + 10 * yy + xx
    if dtype == np.uint8:
        v = (i * 7 + yy + 2 * xx) % 256
    return v.astype(dtype)


def ros1_store():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS1_NOETIC)


def header(ts, t_ns: int, frame_id: str = "f"):
    T = ts.types["builtin_interfaces/msg/Time"]
    Hd = ts.types["std_msgs/msg/Header"]
    st = T(sec=t_ns // 10**9, nanosec=t_ns % 10**9)
    if "seq" in Hd.__dataclass_fields__:
        return Hd(seq=0, stamp=st, frame_id=frame_id)
    return Hd(stamp=st, frame_id=frame_id)


def image_msg(ts, img: np.ndarray, t_ns: int, encoding: str | None = None, bigendian: bool = False, pad: int = 0):
    h, w = img.shape
    bpp = img.dtype.itemsize
    enc = encoding or {1: "mono8", 2: "mono16", 4: "32FC1"}[bpp]
    arr = img.astype(img.dtype.newbyteorder(">" if bigendian else "<"))
    rows = arr.view(np.uint8).reshape(h, w * bpp)
    if pad:
        rows = np.hstack([rows, np.full((h, pad), 0xAB, np.uint8)])
    return ts.types["sensor_msgs/msg/Image"](
        header=header(ts, t_ns), height=h, width=w, encoding=enc, is_bigendian=int(bigendian),
        step=w * bpp + pad, data=np.ascontiguousarray(rows).reshape(-1),
    )


def imu_msg(ts, t_ns: int, gyro, accel):
    V3 = ts.types["geometry_msgs/msg/Vector3"]
    Q = ts.types["geometry_msgs/msg/Quaternion"]
    return ts.types["sensor_msgs/msg/Imu"](
        header=header(ts, t_ns), orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0), orientation_covariance=np.zeros(9),
        angular_velocity=V3(x=gyro[0], y=gyro[1], z=gyro[2]), angular_velocity_covariance=np.zeros(9),
        linear_acceleration=V3(x=accel[0], y=accel[1], z=accel[2]), linear_acceleration_covariance=np.zeros(9),
    )


def _pose(ts, p, q_xyzw):
    P = ts.types["geometry_msgs/msg/Point"]
    Q = ts.types["geometry_msgs/msg/Quaternion"]
    return ts.types["geometry_msgs/msg/Pose"](
        position=P(x=p[0], y=p[1], z=p[2]), orientation=Q(x=q_xyzw[0], y=q_xyzw[1], z=q_xyzw[2], w=q_xyzw[3])
    )


def odom_msg(ts, t_ns: int, p, q_xyzw):
    V3 = ts.types["geometry_msgs/msg/Vector3"]
    z = V3(x=0.0, y=0.0, z=0.0)
    return ts.types["nav_msgs/msg/Odometry"](
        header=header(ts, t_ns, "camera_init"), child_frame_id="aft_mapped",
        pose=ts.types["geometry_msgs/msg/PoseWithCovariance"](pose=_pose(ts, p, q_xyzw), covariance=np.zeros(36)),
        twist=ts.types["geometry_msgs/msg/TwistWithCovariance"](
            twist=ts.types["geometry_msgs/msg/Twist"](linear=z, angular=z), covariance=np.zeros(36)),
    )


def pose_stamped_msg(ts, t_ns: int, p, q_xyzw):
    return ts.types["geometry_msgs/msg/PoseStamped"](header=header(ts, t_ns, "world"), pose=_pose(ts, p, q_xyzw))


def write_ros1(path: Path, messages: list[tuple[str, str, int, object]]) -> Path:
    """``messages``: ``(topic, msgtype, bag_time_ns, msg)``; written in the given order."""
    from rosbags.rosbag1 import Writer

    ts = ros1_store()
    conns = {}
    with Writer(path) as w:
        for topic, mt, t, msg in messages:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, mt, typestore=ts)
            w.write(conns[topic], t, ts.serialize_ros1(msg, mt))
    return path


T0 = 1_581_095_516_000_000_000  # 2020-02-07 17:11:56 UTC in ns
DT = 33_333_333  # 30 Hz


def obv_messages(n_frames: int = 5, imu_per_frame: int = 3, with_gt: bool = True, gt_topic="/aft_mapped_to_init",
                 dtype=np.uint16, imu_offset_ns: int = 0, encoding: str | None = None, ts=None):
    """Messages of a tiny OBV bag: frames at ``T0 + i*DT`` with :func:`pattern` pixels, IMU at
    ``imu_per_frame`` samples per frame interval stamped on the IMU clock (``t_cam + offset``),
    GT Odometry at every frame with position (i, 2i, 3i)/10 m and a rotation about z of 0.1*i rad."""
    ts = ts or ros1_store()
    msgs = []
    for i in range(n_frames):
        t = T0 + i * DT
        for k in range(imu_per_frame):
            t_cam = T0 + (i - 1) * DT + (k + 1) * DT // imu_per_frame
            msgs.append(("/imu/data", "sensor_msgs/msg/Imu", t_cam + imu_offset_ns,
                         imu_msg(ts, t_cam + imu_offset_ns, [0.01 * i, 0.0, k], [0.0, 9.81, float(i)])))
        msgs.append(("/flir_boson/image_raw", "sensor_msgs/msg/Image", t, image_msg(ts, pattern(i, dtype), t, encoding)))
        if with_gt:
            th = 0.1 * i
            q = [0.0, 0.0, np.sin(th / 2), np.cos(th / 2)]  # xyzw
            if gt_topic.endswith("pose"):
                msgs.append((gt_topic, "geometry_msgs/msg/PoseStamped", t, pose_stamped_msg(ts, t, [i / 10, 2 * i / 10, 3 * i / 10], q)))
            else:
                msgs.append((gt_topic, "nav_msgs/msg/Odometry", t, odom_msg(ts, t, [i / 10, 2 * i / 10, 3 * i / 10], q)))
    return msgs


class TinySequence(Sequence):
    """A hand-made sequence: ``n`` 64x48 frames with :func:`pattern` pixels, stamps ``T0 + i*DT``,
    poses (i/10, 2i/10, 3i/10) m with yaw 0.1 i rad, 2 IMU samples per frame, clean = image + 1,
    depth = 1 + i/10 m (constant per frame), optional stereo right = image + 2."""

    def __init__(self, n: int = 4, stereo: bool = False, dtype=np.uint16):
        self.name = "tiny"
        self.dataset = "test"
        self.n = self.n_frames = n
        self.dtype = dtype
        self.camera = CameraModel(W, H, np.array([[50.0, 0, 31.5], [0, 51.0, 23.5], [0, 0, 1]]),
                                  np.array([-0.1, 0.01, 0.001, -0.002, 0.0]))
        self.stereo = StereoExtrinsics(np.eye(3), np.array([-0.1, 0.0, 0.0])) if stereo else None
        T = np.eye(4)
        T[:3, 3] = [0.01, 0.02, 0.03]
        self.T_imu_cam = T
        self.imu_time_offset_s = -0.0288
        self.bit_depth = 16 if dtype == np.uint16 else 8
        self.has_imu = True
        self.has_depth = True
        self.source = "tiny"

    def pose(self, i: int) -> Pose:
        th = 0.1 * i
        return Pose(T0 + i * DT, np.array([i / 10, 2 * i / 10, 3 * i / 10]), np.array([np.cos(th / 2), 0, 0, np.sin(th / 2)]))

    def frames(self, max_frames: int | None = None) -> Iterator[Frame]:
        for i in range(self.n if max_frames is None else min(self.n, max_frames)):
            t = T0 + i * DT
            img = pattern(i, self.dtype)
            imu_t = np.array([t - DT // 2, t], np.int64) if i else np.array([t], np.int64)
            imu = ImuBatch(imu_t, np.tile([0.1, 0.2, 0.3 + i], (len(imu_t), 1)), np.tile([0.0, 9.81, i], (len(imu_t), 1)))
            yield Frame(
                index=i, t_ns=t, image=img, bit_depth=self.bit_depth, imu=imu, gt_pose=self.pose(i),
                gt_depth=np.full((H, W), 1 + i / 10, np.float32), clean=img + 1,
                right=img + 2 if self.stereo else None, clean_right=img + 3 if self.stereo else None,
            )

    def ground_truth(self) -> Trajectory | None:
        return Trajectory.from_poses([self.pose(i) for i in range(self.n)])
