"""Generic ROS1/ROS2 bag access through ``rosbags``: image decoding, stamps, a bag image sequence.

Shared by the OdomBeyondVision and ViViD++ readers and by the bag writers:

* :func:`open_bag` opens a ROS1 ``.bag`` file or a ROS2 bag folder (sqlite3 or mcap storage) and
  turns every ``rosbags`` failure (truncated file, bad header, unknown storage) into one
  :class:`~harness.errors.HarnessError` naming the file.
* :func:`decode_image` turns a ``sensor_msgs/Image`` into an ``[H, W]`` array by its ``encoding``
  (``mono16``/``16UC1`` -> uint16, ``mono8``/``8UC1`` -> uint8, ``32FC1`` -> float32), falling back to
  ``step / width`` bytes per pixel when the encoding string is unknown; ``is_bigendian`` and row
  padding (``step > width * bytes``) are honoured.
* :func:`image_message` / :func:`imu_message` / :func:`odometry_message` build messages for writers.
* :class:`BagSequence` streams a named image topic of any bag as :class:`~harness.core.sequence.Frame`.
"""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from harness.core.sequence import CameraModel, Frame, Sequence, Trajectory
from harness.errors import HarnessError

# encoding -> (numpy dtype char, bytes per pixel)
_ENCODINGS = {
    "mono16": ("u2", 2),
    "16uc1": ("u2", 2),
    "mono8": ("u1", 1),
    "8uc1": ("u1", 1),
    "32fc1": ("f4", 4),
}


def typestore_for(ros2: bool = False):
    """The ``rosbags`` typestore used for writing (ROS1 Noetic or ROS2 Humble)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE if ros2 else Stores.ROS1_NOETIC)


@contextmanager
def open_bag(path: str | Path):
    """``AnyReader`` over one bag (ROS1 file or ROS2 folder); failures become one HarnessError."""
    from rosbags.highlevel import AnyReader

    path = Path(path)
    if not path.exists():
        raise HarnessError(f"{path}: bag not found")
    reader = AnyReader([path], default_typestore=typestore_for(ros2=path.is_dir()))
    try:
        reader.open()
    except Exception as exc:  # rosbags raises several unrelated types for broken files
        raise HarnessError(f"{path}: cannot open bag (truncated or corrupt?): {exc}") from None
    try:
        yield reader
    finally:
        reader.close()


def iter_messages(reader, path: Path, connections) -> Iterator[tuple[Any, int, Any]]:
    """``(connection, bag_time_ns, message)`` in bag-time order; decoding errors name the file."""
    it = reader.messages(connections=connections)
    while True:
        try:
            conn, t, raw = next(it)
        except StopIteration:
            return
        except HarnessError:
            raise
        except Exception as exc:
            raise HarnessError(f"{path}: bag is truncated or corrupt while reading: {exc}") from None
        try:
            msg = reader.deserialize(raw, conn.msgtype)
        except Exception as exc:
            raise HarnessError(f"{path}: cannot decode a {conn.msgtype} message on {conn.topic}: {exc}") from None
        yield conn, int(t), msg


def connections_for(reader, path: Path, topic: str | None, required: bool = True):
    """The connections of ``topic`` (all of them, ROS1 bags may hold several)."""
    if topic is None:
        return []
    conns = [c for c in reader.connections if c.topic == topic]
    if not conns and required:
        topics = sorted({c.topic for c in reader.connections})
        raise HarnessError(f"{path}: topic {topic!r} not in bag; topics there: {', '.join(topics) or 'none'}")
    return conns


def stamp_ns(header) -> int:
    """Header stamp in integer nanoseconds."""
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def decode_image(msg, source: str | Path = "") -> np.ndarray:
    """``sensor_msgs/Image`` -> ``[H, W]`` uint8 / uint16 / float32 (a copy, native byte order)."""
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    enc = str(msg.encoding).strip().lower()
    data = np.asarray(msg.data, dtype=np.uint8).reshape(-1)
    if h <= 0 or w <= 0:
        raise HarnessError(f"{source}: image message with size {w}x{h}")
    if enc in _ENCODINGS:
        kind, bpp = _ENCODINGS[enc]
    else:
        # Odd or empty encoding string: infer the pixel size from the row stride.
        bpp = step // w if step else len(data) // (h * w)
        kinds = {1: "u1", 2: "u2", 4: "f4"}
        if bpp not in kinds:
            raise HarnessError(
                f"{source}: unexpected image encoding {msg.encoding!r} (step {step}, width {w}); "
                f"expected one of mono16, 16UC1, mono8, 8UC1, 32FC1"
            )
        kind = kinds[bpp]
    if step == 0:
        step = w * bpp
    if step < w * bpp or len(data) < h * step:
        raise HarnessError(
            f"{source}: image data too short for {w}x{h} {msg.encoding!r}: {len(data)} bytes, step {step}"
        )
    rows = data[: h * step].reshape(h, step)[:, : w * bpp]
    order = ">" if int(msg.is_bigendian) and bpp > 1 else "<"
    img = np.ascontiguousarray(rows).view(f"{order}{kind}").reshape(h, w)
    return img.astype(img.dtype.newbyteorder("=")) if order == ">" else img.copy()


def _header(ts, t_ns: int, frame_id: str, seq: int = 0):
    Time = ts.types["builtin_interfaces/msg/Time"]
    Header = ts.types["std_msgs/msg/Header"]
    stamp = Time(sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000))
    if "seq" in Header.__dataclass_fields__:
        return Header(seq=seq, stamp=stamp, frame_id=frame_id)
    return Header(stamp=stamp, frame_id=frame_id)


def image_message(ts, img: np.ndarray, t_ns: int, frame_id: str = "thermal", seq: int = 0):
    """``sensor_msgs/Image`` for an ``[H, W]`` uint8 (mono8), uint16 (mono16) or float32 (32FC1) array."""
    img = np.asarray(img)
    if img.ndim != 2:
        raise HarnessError(f"image_message wants an [H, W] array, got shape {img.shape}")
    encs = {np.dtype(np.uint8): ("mono8", "<u1"), np.dtype(np.uint16): ("mono16", "<u2"), np.dtype(np.float32): ("32FC1", "<f4")}
    if img.dtype not in encs:
        raise HarnessError(f"image_message: unsupported dtype {img.dtype} (uint8, uint16, float32)")
    enc, le = encs[img.dtype]
    h, w = img.shape
    data = np.ascontiguousarray(img.astype(le)).view(np.uint8).reshape(-1)
    Image = ts.types["sensor_msgs/msg/Image"]
    return Image(
        header=_header(ts, t_ns, frame_id, seq), height=h, width=w, encoding=enc,
        is_bigendian=0, step=w * img.dtype.itemsize, data=data,
    )


def imu_message(ts, t_ns: int, gyro, accel, frame_id: str = "imu", seq: int = 0):
    """``sensor_msgs/Imu`` (orientation unknown: covariance[0] = -1 as REP 145 says)."""
    V3 = ts.types["geometry_msgs/msg/Vector3"]
    Q = ts.types["geometry_msgs/msg/Quaternion"]
    Imu = ts.types["sensor_msgs/msg/Imu"]
    cov = np.zeros(9)
    ocov = cov.copy()
    ocov[0] = -1.0
    g = np.asarray(gyro, dtype=np.float64)
    a = np.asarray(accel, dtype=np.float64)
    return Imu(
        header=_header(ts, t_ns, frame_id, seq), orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=ocov, angular_velocity=V3(x=g[0], y=g[1], z=g[2]),
        angular_velocity_covariance=cov.copy(), linear_acceleration=V3(x=a[0], y=a[1], z=a[2]),
        linear_acceleration_covariance=cov.copy(),
    )


def _pose_msg(ts, position, quat_wxyz):
    P = ts.types["geometry_msgs/msg/Point"]
    Q = ts.types["geometry_msgs/msg/Quaternion"]
    Pose = ts.types["geometry_msgs/msg/Pose"]
    p = np.asarray(position, dtype=np.float64)
    w, x, y, z = np.asarray(quat_wxyz, dtype=np.float64)
    return Pose(position=P(x=p[0], y=p[1], z=p[2]), orientation=Q(x=x, y=y, z=z, w=w))


def odometry_message(ts, t_ns: int, position, quat_wxyz, frame_id: str = "camera_init",
                     child_frame_id: str = "aft_mapped", seq: int = 0):
    """``nav_msgs/Odometry`` with the pose (ROS quaternion order is xyzw in the message)."""
    PWC = ts.types["geometry_msgs/msg/PoseWithCovariance"]
    TWC = ts.types["geometry_msgs/msg/TwistWithCovariance"]
    Twist = ts.types["geometry_msgs/msg/Twist"]
    V3 = ts.types["geometry_msgs/msg/Vector3"]
    Odom = ts.types["nav_msgs/msg/Odometry"]
    zero = V3(x=0.0, y=0.0, z=0.0)
    return Odom(
        header=_header(ts, t_ns, frame_id, seq), child_frame_id=child_frame_id,
        pose=PWC(pose=_pose_msg(ts, position, quat_wxyz), covariance=np.zeros(36)),
        twist=TWC(twist=Twist(linear=zero, angular=zero), covariance=np.zeros(36)),
    )


def pose_of(msg) -> tuple[np.ndarray, np.ndarray]:
    """Position ``[3]`` and quaternion ``[4]`` wxyz of an Odometry, PoseStamped or PoseWithCovarianceStamped."""
    pose = msg.pose
    if hasattr(pose, "pose"):  # Odometry / PoseWithCovarianceStamped
        pose = pose.pose
    p, q = pose.position, pose.orientation
    return np.array([p.x, p.y, p.z], dtype=np.float64), np.array([q.w, q.x, q.y, q.z], dtype=np.float64)


def message_time(msg, bag_t: int, use_header: bool) -> int:
    """Header stamp when asked for and non-zero, else the bag record time."""
    if use_header and hasattr(msg, "header"):
        t = stamp_ns(msg.header)
        if t > 0:
            return t
    return bag_t


def nominal_camera(width: int, height: int) -> CameraModel:
    """A nominal pinhole (f = width, principal point at the centre) for uncalibrated sources."""
    K = np.array([[float(width), 0, (width - 1) / 2], [0, float(width), (height - 1) / 2], [0, 0, 1]])
    return CameraModel(width, height, K)


def scan_image_topic(path: Path, topic: str) -> tuple[int, int, int, np.dtype]:
    """``(count, width, height, dtype)`` of an image topic from its first message (cheap)."""
    with open_bag(path) as reader:
        conns = connections_for(reader, path, topic)
        count = sum(int(c.msgcount) for c in conns)
        for _conn, _t, msg in iter_messages(reader, path, conns):
            img = decode_image(msg, f"{path}:{topic}")
            return count, img.shape[1], img.shape[0], img.dtype
    raise HarnessError(f"{path}: topic {topic!r} holds no messages")


class BagSequence(Sequence):
    """Any ROS1/ROS2 bag's image topic as a sequence (no IMU, no ground truth)."""

    gt_missing_reason = ("a bag read by its image topic alone carries no ground truth; register it in "
                         "datasets.yaml (topics: gt) to read one")

    def __init__(self, path: str | Path, image_topic: str, camera: CameraModel | None = None,
                 name: str | None = None, dataset: str = "rosbag", use_header_stamps: bool = True,
                 bit_depth: int | None = None):
        self.path = Path(path)
        self.topic = image_topic
        self.use_header = use_header_stamps
        self.source = str(self.path)
        self.name = name or self.path.stem
        self.dataset = dataset
        self.n_frames, w, h, dtype = scan_image_topic(self.path, image_topic)
        self.bit_depth = bit_depth or (8 if dtype == np.uint8 else 16)
        self.camera = camera or nominal_camera(w, h)

    def frames(self, max_frames: int | None = None) -> Iterator[Frame]:
        with open_bag(self.path) as reader:
            conns = connections_for(reader, self.path, self.topic)
            shape = (self.camera.height, self.camera.width)
            for i, (_c, t, msg) in enumerate(iter_messages(reader, self.path, conns)):
                if max_frames is not None and i >= max_frames:
                    return
                img = decode_image(msg, f"{self.path}:{self.topic}")
                check_shape(img, shape, self.path, i)
                yield Frame(index=i, t_ns=message_time(msg, t, self.use_header), image=img, bit_depth=self.bit_depth)

    def ground_truth(self) -> Trajectory | None:
        return None


def check_shape(img: np.ndarray, shape: tuple[int, int], source, index: int) -> None:
    """Frames of changing size are an error naming the file and the frame."""
    if img.shape != tuple(shape):
        raise HarnessError(
            f"{source}: frame {index} is {img.shape[1]}x{img.shape[0]}, earlier frames were {shape[1]}x{shape[0]}"
        )


def read_frame_image(path, shape: tuple[int, int], index: int) -> np.ndarray:
    """A frame image file as stored (``cv2.IMREAD_UNCHANGED``), checked readable and of ``shape``."""
    import cv2

    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise HarnessError(f"{path}: unreadable image")
    check_shape(img, shape, path, index)
    return img
