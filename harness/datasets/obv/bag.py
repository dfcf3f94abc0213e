"""An OdomBeyondVision sensor bag as a sequence: thermal images with their IMU, GT and auxiliary images.

Bag topics (defaults, configurable in ``datasets.yaml``; :class:`~harness.datasets.obv.topics.ObvTopics`):
thermal ``/flir_boson/image_raw`` (mono16 on handheld/UGV, mono8 on the UAV), IMU ``/imu/data``,
ground truth ``/aft_mapped_to_init`` (``nav_msgs/Odometry``, handheld), ``/odom`` (UGV) or
``/vrpn_client_node/X500_pglite/pose`` (``PoseStamped``, UAV). Synthetic bags written by
:func:`~harness.datasets.obv.writer.write_obv_bag` add ``/flir_boson/image_clean``,
``/flir_boson_right/image_raw`` (+ ``_clean``) and ``/thermal/depth`` (32FC1 metres). Frame times are
image header stamps (bag record time when a stamp is zero); IMU stamps come onto the camera clock
by the calibration's time offset (:mod:`harness.datasets.obv.calibration`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

import numpy as np

from harness.core.sequence import CameraModel, Frame, Sequence, SequenceInfo, StereoExtrinsics, Trajectory
from harness.datasets import rosbag as rb
from harness.datasets.calib import ThermalCalibration
from harness.datasets.obv.gt import apply_body_cam, gt_frame_name, read_gt_bag
from harness.datasets.obv.sync import AUX_FIELD, FrameSync
from harness.datasets.obv.topics import ObvTopics
from harness.datasets.poses import check_gt_overlap, interpolate_pose
from harness.errors import HarnessError


class ObvBagSequence(Sequence):
    """One OdomBeyondVision ROS1 bag (or a synthetic bag in the same layout), streamed.

    ``frames()`` holds at most the frames waiting for their IMU samples / auxiliary images
    (``aux_lag_s`` of bag time), so memory does not grow with the bag. The GT comes from the bag's
    GT topic, else from the separate ``gt_bag`` (:mod:`harness.datasets.obv.gt`).
    """

    def __init__(self, path: str | Path, calibration: ThermalCalibration, topics: ObvTopics | None = None,
                 name: str | None = None, dataset: str = "obv", T_body_cam: np.ndarray | None = None,
                 use_header_stamps: bool = True, bit_depth: int | None = None, aux_lag_s: float = 0.5,
                 gt_frame: str | None = None, gt_bag: str | Path | None = None, gt_bag_looked: list[str] | None = None):
        self.path = Path(path)
        #: a separate GT bag (OBV handheld: gt/gt_<N>.bag), read when this bag has no GT topic
        self.gt_bag = None if gt_bag is None else Path(gt_bag)
        self._gt_bag_looked = list(gt_bag_looked or [])
        self.topics = topics or ObvTopics()
        #: what the GT poses are poses of: "camera", the LiDAR-odometry body when T_body_cam is
        #: unknown, or wheel odometry (UGV /odom)
        self.gt_frame = gt_frame or gt_frame_name(self.topics.gt, T_body_cam)
        self.source = str(self.path)
        self.name = name or self.path.stem
        self.dataset = dataset
        self.calibration = calibration
        self.T_body_cam = None if T_body_cam is None else np.asarray(T_body_cam, dtype=np.float64)
        self.use_header = use_header_stamps
        self.aux_lag_ns = int(aux_lag_s * 1e9)
        self.imu_time_offset_ns = int(round(calibration.imu_time_offset_s * 1e9))
        self.T_imu_cam = calibration.T_imu_cam
        self._gt: Trajectory | None | bool = False  # False = not read yet
        with rb.open_bag(self.path) as reader:
            have = {c.topic for c in reader.connections}
            self._present = {k: t for k, t in vars(self.topics).items() if t is not None and t in have}
            if "image" not in self._present:
                rb.connections_for(reader, self.path, self.topics.image)  # raises with the topic list
            img_conns = rb.connections_for(reader, self.path, self.topics.image)
            self.n_frames = sum(int(c.msgcount) for c in img_conns)
            first = next(rb.iter_messages(reader, self.path, img_conns), None)
            if first is None:
                raise HarnessError(f"{self.path}: topic {self.topics.image} holds no images")
            img = rb.decode_image(first[2], f"{self.path}:{self.topics.image}")
        if img.dtype not in (np.uint8, np.uint16):
            raise HarnessError(f"{self.path}: thermal topic {self.topics.image} has {img.dtype} pixels, expected 8/16-bit")
        self._shape = img.shape
        self._dtype = img.dtype
        self.bit_depth = bit_depth or (8 if img.dtype == np.uint8 else 16)
        h, w = img.shape
        self.camera = CameraModel(w, h, calibration.K, calibration.dist)
        self.has_imu = "imu" in self._present
        self.has_depth = "depth" in self._present
        self.stereo = None
        if "right" in self._present:
            R = calibration.stereo_R if calibration.stereo_R is not None else np.eye(3)
            t = calibration.stereo_t if calibration.stereo_t is not None else np.zeros(3)
            self.stereo = StereoExtrinsics(R, t, self.camera)

    # -- ground truth -------------------------------------------------------------------------
    def ground_truth(self) -> Trajectory | None:
        if self._gt is False:
            self._gt = self._read_gt()
        return self._gt  # type: ignore[return-value]

    def _read_gt(self) -> Trajectory | None:
        topic = self.topics.gt
        if not topic:
            self.gt_missing_reason = "no GT topic configured for this sequence"
            return None
        if "gt" in self._present:
            bag = self.path
        elif self.gt_bag is not None:
            bag = self.gt_bag
        else:
            where = f" and no separate GT bag (looked for {'; '.join(self._gt_bag_looked)})" if self._gt_bag_looked else ""
            self.gt_missing_reason = f"no {topic} topic in {self.path.name}{where}"
            return None
        traj = read_gt_bag(bag, topic, self.use_header)
        if traj is None:
            self.gt_missing_reason = f"{bag}: no {topic} messages"
            return None
        self.gt_source = str(bag)
        return apply_body_cam(traj, self.T_body_cam)

    # -- frames ------------------------------------------------------------------------------
    def frames(self, max_frames: int | None = None) -> Iterator[Frame]:
        """The bag's images in record order, each with the IMU samples up to it and its auxiliary
        images (:class:`~harness.datasets.obv.sync.FrameSync` pairs them)."""
        gt = self.ground_truth()
        kinds = {t: k for k, t in self._present.items() if k != "gt"}
        aux_kinds = [k for k in AUX_FIELD if k in self._present]
        sync = FrameSync(aux_kinds, "imu" in self._present, self.aux_lag_ns, self.imu_time_offset_ns)
        with_gt = 0
        t_first = t_last = None
        src = f"{self.path}:{self.topics.image}"
        with rb.open_bag(self.path) as reader:
            conns = [c for c in reader.connections if c.topic in kinds]
            for conn, bt, msg in rb.iter_messages(reader, self.path, conns):
                kind = kinds[conn.topic]
                if kind == "image":
                    img = rb.decode_image(msg, src)
                    idx = sync.next_index()
                    if max_frames is not None and idx >= max_frames:
                        break
                    rb.check_shape(img, self._shape, src, idx)
                    if img.dtype != self._dtype:
                        raise HarnessError(f"{src}: frame {idx} is {img.dtype}, earlier frames were {self._dtype}")
                    t = rb.message_time(msg, bt, self.use_header)
                    if gt is not None and t_first is None and len(gt) and t > gt.t_ns[-1]:
                        check_gt_overlap(gt, t, t, self.path)
                    t_first = t if t_first is None else t_first
                    t_last = t
                    pose = None if gt is None else interpolate_pose(gt, t)
                    with_gt += pose is not None
                    sync.add_image(Frame(index=idx, t_ns=t, image=img, bit_depth=self.bit_depth, gt_pose=pose), bt)
                elif kind == "imu":
                    av, la = msg.angular_velocity, msg.linear_acceleration
                    sync.add_imu(rb.message_time(msg, bt, self.use_header) - self.imu_time_offset_ns,
                                 np.array([av.x, av.y, av.z]), np.array([la.x, la.y, la.z]))
                else:
                    arr = rb.decode_image(msg, f"{self.path}:{conn.topic}")
                    sync.add_aux(kind, rb.message_time(msg, bt, self.use_header), arr, bt)
                yield from sync.ready(bt)
            yield from sync.rest()
        if gt is not None and len(gt) and sync.emitted and with_gt == 0:
            check_gt_overlap(gt, t_first, t_last, self.path)

    def info(self) -> SequenceInfo:
        """One pass over stamps only (pixels are not decoded)."""
        n, t0, t1 = 0, None, None
        imu_n, it0, it1 = 0, None, None
        with rb.open_bag(self.path) as reader:
            conns = [c for c in reader.connections if c.topic in (self.topics.image, self._present.get("imu"))]
            for conn, bt, msg in rb.iter_messages(reader, self.path, conns):
                t = rb.message_time(msg, bt, self.use_header)
                if conn.topic == self.topics.image:
                    n += 1
                    t0 = t if t0 is None else min(t0, t)
                    t1 = t if t1 is None else max(t1, t)
                else:
                    imu_n += 1
                    it0 = t if it0 is None else min(it0, t)
                    it1 = t if it1 is None else max(it1, t)
        gt = self.ground_truth()
        return SequenceInfo(
            name=self.name, dataset=self.dataset, frames=n, width=self.camera.width, height=self.camera.height,
            bit_depth=self.bit_depth, duration_s=None if t0 is None else (t1 - t0) * 1e-9,
            gt_poses=0 if gt is None else len(gt), gt_length_m=None if gt is None else gt.length_m,
            imu_rate_hz=(imu_n - 1) / ((it1 - it0) * 1e-9) if imu_n > 1 and it1 > it0 else None,
            has_depth=self.has_depth, has_stereo=self.stereo is not None, source=self.source,
            gt_missing=None if gt is not None else self.gt_missing_reason,
        )
