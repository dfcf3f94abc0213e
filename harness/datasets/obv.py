"""OdomBeyondVision (Li et al., IROS 2022): ROS1 bags, the toolkit's extracted folders, and a writer.

Bag topics (defaults, configurable in ``datasets.yaml``): thermal ``/flir_boson/image_raw`` (mono16 on
handheld/UGV, mono8 on the UAV), IMU ``/imu/data`` (100 Hz), ground truth ``/aft_mapped_to_init``
(``nav_msgs/Odometry``, handheld), ``/odom`` (UGV) or ``/vrpn_client_node/X500_pglite/pose``
(``PoseStamped``, UAV). Synthetic bags written by :func:`write_obv_bag` add ``/flir_boson/image_clean``,
``/flir_boson_right/image_raw`` (+ ``_clean``) and ``/thermal/depth`` (32FC1 metres).

**Clocks and extrinsic (Kalibr's conventions, checked against its sources; pinned by
tests/test_obv_conventions.py).** Frame times are image header stamps (bag record time when a stamp
is zero). OBV's ``calibration/<Platform>_imu_cam.txt`` are Kalibr result texts; Kalibr prints
``T_ci: (imu0 to cam0)`` (IMU -> camera coordinates; a camchain's ``T_cam_imu``) and ``T_ic: (cam0 to
imu0)``, its inverse (ethz-asl/kalibr, ``kalibr_imu_camera_calibration/IccUtil.py`` ``printResultTxt``;
wiki "yaml formats"). ``T_ic`` maps camera points into the IMU frame and is ``T_imu_cam`` as is. Its
``timeshift cam0 to imu0`` is ``t_imu = t_cam + shift`` (an observation stamped ``t_cam`` sits at IMU
time ``t_cam + shift``: ``IccSensors.py`` ``addCameraErrorTerms``), so IMU stamps come onto the camera
clock as ``t_cam = t_imu - offset`` (handheld offset -0.0288 s: the IMU's stamp of an instant is
28.8 ms smaller than the camera's). OBV's Kalibr cam0 is the RGB camera; the thermal camera's
extrinsic is composed with RGB->thermal and the shift is used as is (see :func:`load_calibration`).

**Ground-truth frame.** OBV's ``/aft_mapped_to_init`` is the LiDAR-odometry (A-LOAM) pose of the
LiDAR-mapping body frame, *not* the thermal camera. Unless ``T_body_cam`` (camera in that body frame)
is configured, :meth:`ObvBagSequence.ground_truth` returns ``T_world_body`` as is. Sim(3)/SE(3)
alignment in evo absorbs the different world frame, but not the body-to-camera lever arm and
rotation; for handheld sequences this offset is a few centimetres to a decimetre, so ATE values
carry that error. Synthetic bags store the camera pose directly (``T_body_cam`` = identity).

**Extracted layout** (the dataset toolkit): ``<dir>/thermal/<ns>.png`` (ns = bag record time) and
CSVs named by topic (``/`` -> ``_slash_``) with first column ``rosbagTimestamp`` (ns); Odometry and
PoseStamped columns ``x,y,z`` (position) then ``x.1,y.1,z.1,w``; IMU ``x,y,z,w`` (orientation),
``x.1,y.1,z.1`` (gyro), ``x.2,y.2,z.2`` (accel).
"""

from __future__ import annotations

import csv
import dataclasses
import os
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from harness.datasets import rosbag as rb
from harness.core.sequence import (
    CameraModel, Frame, ImuBatch, Pose, Sequence, SequenceInfo, StereoExtrinsics, Trajectory,
)
from harness.datasets.calib import ThermalCalibration, format_kalibr_report, format_thermal_txt, parse_thermal_txt
from harness.errors import HarnessError
from tidy.fileio import atomic_write

Progress = Callable[[int, int], None] | None


@dataclass
class ObvTopics:
    """Topic names of one OBV platform. Optional topics are used when the bag has them."""

    image: str = "/flir_boson/image_raw"
    imu: str | None = "/imu/data"
    gt: str | None = "/aft_mapped_to_init"
    clean: str | None = "/flir_boson/image_clean"
    right: str | None = "/flir_boson_right/image_raw"
    clean_right: str | None = "/flir_boson_right/image_clean"
    depth: str | None = "/thermal/depth"


def calibration_beside(bag: Path) -> list[Path]:
    """Where a calibration text for ``bag`` may lie: ``<stem>_thermal.txt`` and ``<stem>_imu_cam.txt``."""
    return [bag.with_name(bag.stem + "_thermal.txt"), bag.with_name(bag.stem + "_imu_cam.txt")]


def load_calibration(bag: Path, calib_file: str | Path | None, imu_cam_file: str | Path | None,
                     inline: ThermalCalibration | None) -> ThermalCalibration:
    """Calibration from an explicit file, else the text beside the bag, else the inline values.

    Raises :class:`HarnessError` naming every place it looked when none is found.
    """
    from harness.datasets.calib import parse_kalibr_report

    looked: list[str] = []
    cal = None
    cands = [Path(calib_file)] if calib_file else []
    cands.append(calibration_beside(bag)[0])
    for c in cands:
        looked.append(str(c))
        if c.is_file():
            cal = parse_thermal_txt(c)
            break
    if cal is None and inline is not None:
        cal = inline
    if cal is None:
        raise HarnessError(
            f"{bag}: no thermal calibration found (looked at {', '.join(looked)} and datasets.yaml inline "
            f"'calibration'); put the OBV calibration/*_thermal.txt there or give K and dist in datasets.yaml"
        )
    imu_files = [Path(imu_cam_file)] if imu_cam_file else []
    imu_files.append(calibration_beside(bag)[1])
    for f in imu_files:
        if f.is_file():
            T, shift = parse_kalibr_report(f)
            cal = dataclasses.replace(cal, T_imu_cam=T, imu_time_offset_s=shift,
                                      notes=cal.notes + (f"T_imu_cam from {f.name}",))
            cal = _thermal_in_imu(cal, f)
            break
    return cal


def _thermal_in_imu(cal: ThermalCalibration, kalibr: Path) -> ThermalCalibration:
    """Kalibr's cam0 in OBV's ``Handheld_imu_cam.txt`` has f ~585 px: the RGB camera, not the thermal
    one (f ~418). When its focal length differs from the thermal K by more than 10 % and the thermal
    calibration gives the RGB->thermal transform, compose: ``T_imu_thermal = T_imu_rgb T_rgb_thermal``."""
    from harness.datasets.calib import kalibr_cam0_focal

    f0 = kalibr_cam0_focal(kalibr)
    fx = 0.5 * (float(cal.K[0, 0]) + float(cal.K[1, 1]))
    if f0 is None or abs(f0 - fx) <= 0.1 * fx:
        return cal  # cam0 is the thermal camera (or the report does not say)
    if cal.T_rgb_cam is None:
        return dataclasses.replace(cal, notes=cal.notes + (
            f"{kalibr.name}: cam0 (f {f0:.0f} px) is not the thermal camera (f {fx:.0f} px) and no "
            f"RGB->thermal transform was found: T_imu_cam is cam0's",))
    return dataclasses.replace(cal, T_imu_cam=cal.T_imu_cam @ cal.T_rgb_cam, notes=cal.notes + (
        f"{kalibr.name}: cam0 (f {f0:.0f} px) is the RGB camera; T_imu_cam = T_imu_rgb T_rgb_thermal",))


def body_cam_from_lidar(lidar_txt: Path, cal: ThermalCalibration) -> np.ndarray | None:
    """``T_body_cam`` for the handheld GT (the A-LOAM body is the LiDAR): ``T_lidar_rgb T_rgb_thermal``
    from ``Handheld_lidar.txt``'s RGB->LiDAR and the thermal text's RGB->thermal; None without both."""
    from harness.datasets.calib import parse_rgb_to, rgb_extrinsic_as_pose

    if cal.T_rgb_cam is None or not lidar_txt.is_file():
        return None
    T = parse_rgb_to(lidar_txt, "lidar")
    if T is None:
        return None
    return np.linalg.inv(rgb_extrinsic_as_pose(T)) @ cal.T_rgb_cam


def interpolate_pose(gt: Trajectory, t_ns: int) -> Pose | None:
    """Pose at ``t_ns`` by linear position and spherical orientation interpolation; None outside."""
    if len(gt) == 0 or t_ns < gt.t_ns[0] or t_ns > gt.t_ns[-1]:
        return None
    j = int(np.searchsorted(gt.t_ns, t_ns, side="left"))
    if gt.t_ns[j] == t_ns or j == 0:
        return gt.pose_at(j)
    i = j - 1
    a = (t_ns - gt.t_ns[i]) / float(gt.t_ns[j] - gt.t_ns[i])
    p = (1 - a) * gt.positions[i] + a * gt.positions[j]
    q0, q1 = gt.quats_wxyz[i], gt.quats_wxyz[j]
    if np.dot(q0, q1) < 0:
        q1 = -q1
    dot = float(np.clip(np.dot(q0, q1), -1.0, 1.0))
    if dot > 0.9995:
        q = (1 - a) * q0 + a * q1
    else:
        th = np.arccos(dot)
        q = (np.sin((1 - a) * th) * q0 + np.sin(a * th) * q1) / np.sin(th)
    return Pose(int(t_ns), p, q / np.linalg.norm(q))


def _gt_frame(topic: str | None, T_body_cam) -> str:
    """What the GT poses are poses of, as ``harness info`` says it. The UGV's ``/odom`` is wheel
    odometry (the dataset's README), not ground truth."""
    if topic == "/odom":
        return "wheel_odometry (UGV /odom: not ground truth)"
    return "camera" if T_body_cam is not None else "lidar_odometry_body"


def read_gt_bag(bag: Path, topic: str, use_header: bool = True) -> Trajectory | None:
    """The poses of ``topic`` (Odometry or PoseStamped) in ``bag``, time-sorted; None when it has none.

    Raises :class:`HarnessError` naming the bag and its topics when ``topic`` is not in it.
    """
    t, pos, quat = [], [], []
    with rb.open_bag(bag) as reader:
        conns = rb.connections_for(reader, bag, topic)
        for _c, bt, msg in rb.iter_messages(reader, bag, conns):
            p, q = rb.pose_of(msg)
            t.append(rb.message_time(msg, bt, use_header))
            pos.append(p)
            quat.append(q)
    if not t:
        return None
    order = np.argsort(np.asarray(t), kind="stable")
    return Trajectory(np.asarray(t)[order], np.asarray(pos)[order], np.asarray(quat)[order])


def _apply_body_cam(traj: Trajectory, T_body_cam: np.ndarray | None) -> Trajectory:
    if T_body_cam is None or len(traj) == 0:
        return traj
    return Trajectory.from_matrices(traj.t_ns, traj.matrices() @ np.asarray(T_body_cam, dtype=np.float64))


def _check_gt_overlap(gt: Trajectory, t_first: int, t_last: int, source) -> None:
    if len(gt) and (t_last < gt.t_ns[0] or t_first > gt.t_ns[-1]):
        raise HarnessError(
            f"{source}: ground truth [{gt.t_ns[0] * 1e-9:.3f}, {gt.t_ns[-1] * 1e-9:.3f}] s does not overlap "
            f"the images [{t_first * 1e-9:.3f}, {t_last * 1e-9:.3f}] s"
        )


class ObvBagSequence(Sequence):
    """One OdomBeyondVision ROS1 bag (or a synthetic bag in the same layout), streamed.

    ``frames()`` holds at most the frames waiting for their IMU samples / auxiliary images
    (``aux_lag_s`` of bag time), so memory does not grow with the bag.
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
        self.gt_frame = gt_frame or _gt_frame(self.topics.gt, T_body_cam)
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
            self._count = sum(int(c.msgcount) for c in img_conns)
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

    def __len__(self) -> int:
        return self._count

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
        return _apply_body_cam(traj, self.T_body_cam)

    # -- frames ------------------------------------------------------------------------------
    def frames(self, max_frames: int | None = None) -> Iterator[Frame]:
        gt = self.ground_truth()
        kinds = {t: k for k, t in self._present.items() if k != "gt"}
        aux_kinds = [k for k in ("clean", "right", "clean_right", "depth") if k in self._present]
        pending: deque[tuple[Frame, int]] = deque()
        aux: dict[tuple[str, int], tuple[np.ndarray, int]] = {}
        imu_t: list[int] = []
        imu_g: list[np.ndarray] = []
        imu_a: list[np.ndarray] = []
        has_imu = "imu" in self._present
        emitted = 0
        with_gt = 0
        t_first = t_last = None
        src = f"{self.path}:{self.topics.image}"

        imu_wait = 4 * self.aux_lag_ns + abs(self.imu_time_offset_ns)

        def ready(fr: Frame, bt0: int, now: int) -> bool:
            # A frame leaves once an IMU sample after it was seen (or the IMU went quiet for a while)
            # and its auxiliary images arrived (or aux_lag_s of bag time passed without them).
            late = now - bt0
            if has_imu and not (imu_t and imu_t[-1] > fr.t_ns) and late <= imu_wait:
                return False
            missing = [k for k in aux_kinds if getattr(fr, _AUX_FIELD[k]) is None]
            return not missing or late > self.aux_lag_ns

        def pop(fr: Frame) -> Frame:
            n = 0
            while n < len(imu_t) and imu_t[n] <= fr.t_ns:
                n += 1
            if has_imu:
                fr.imu = ImuBatch(np.array(imu_t[:n], np.int64), np.array(imu_g[:n]).reshape(-1, 3),
                                  np.array(imu_a[:n]).reshape(-1, 3))
                del imu_t[:n], imu_g[:n], imu_a[:n]
            return fr

        with rb.open_bag(self.path) as reader:
            conns = [c for c in reader.connections if c.topic in kinds]
            now = 0
            for conn, bt, msg in rb.iter_messages(reader, self.path, conns):
                now = bt
                kind = kinds[conn.topic]
                if kind == "image":
                    img = rb.decode_image(msg, src)
                    idx = emitted + len(pending)
                    if max_frames is not None and idx >= max_frames:
                        break
                    rb.check_shape(img, self._shape, src, idx)
                    if img.dtype != self._dtype:
                        raise HarnessError(f"{src}: frame {idx} is {img.dtype}, earlier frames were {self._dtype}")
                    t = rb.message_time(msg, bt, self.use_header)
                    if gt is not None and t_first is None and len(gt) and t > gt.t_ns[-1]:
                        _check_gt_overlap(gt, t, t, self.path)
                    t_first = t if t_first is None else t_first
                    t_last = t
                    pose = None if gt is None else interpolate_pose(gt, t)
                    with_gt += pose is not None
                    fr = Frame(index=idx, t_ns=t, image=img, bit_depth=self.bit_depth, gt_pose=pose)
                    for k in aux_kinds:
                        hit = aux.pop((k, t), None)
                        if hit is not None:
                            setattr(fr, _AUX_FIELD[k], hit[0])
                    pending.append((fr, bt))
                elif kind == "imu":
                    imu_t.append(rb.message_time(msg, bt, self.use_header) - self.imu_time_offset_ns)
                    av, la = msg.angular_velocity, msg.linear_acceleration
                    imu_g.append(np.array([av.x, av.y, av.z]))
                    imu_a.append(np.array([la.x, la.y, la.z]))
                    if len(imu_t) > 1 and imu_t[-1] < imu_t[-2]:  # out of order stamps: keep sorted
                        order = np.argsort(imu_t, kind="stable")
                        imu_t[:] = [imu_t[i] for i in order]
                        imu_g[:] = [imu_g[i] for i in order]
                        imu_a[:] = [imu_a[i] for i in order]
                else:
                    arr = rb.decode_image(msg, f"{self.path}:{conn.topic}")
                    t = rb.message_time(msg, bt, self.use_header)
                    for fr, _b in pending:
                        if fr.t_ns == t:
                            setattr(fr, _AUX_FIELD[kind], arr)
                            break
                    else:
                        aux[(kind, t)] = (arr, bt)
                    for key in [k for k, v in aux.items() if bt - v[1] > self.aux_lag_ns]:
                        del aux[key]  # an auxiliary image whose frame never came
                while pending and ready(pending[0][0], pending[0][1], now):
                    yield pop(pending.popleft()[0])
                    emitted += 1
            while pending:
                yield pop(pending.popleft()[0])
                emitted += 1
        if gt is not None and len(gt) and emitted and with_gt == 0:
            _check_gt_overlap(gt, t_first, t_last, self.path)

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


_AUX_FIELD = {"clean": "clean", "right": "right", "clean_right": "clean_right", "depth": "gt_depth"}


# ---------------------------------------------------------------------------------------------
# Extracted (toolkit) layout
# ---------------------------------------------------------------------------------------------

def topic_csv_name(topic: str) -> str:
    """``/imu/data`` -> ``_slash_imu_slash_data.csv`` (the OBV toolkit's naming)."""
    return topic.replace("/", "_slash_") + ".csv"


def read_topic_csv(path: Path) -> tuple[list[str], np.ndarray]:
    """Header (duplicate names suffixed ``.1``, ``.2`` as pandas does) and numeric rows (NaN for text)."""
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except OSError as exc:
        raise HarnessError(f"{path}: cannot read: {exc.strerror}") from None
    if not rows:
        raise HarnessError(f"{path}: empty CSV")
    seen: dict[str, int] = {}
    names = []
    for h in rows[0]:
        h = h.strip()
        if h in seen:
            seen[h] += 1
            names.append(f"{h}.{seen[h]}")
        else:
            seen[h] = 0
            names.append(h)
    data = np.full((len(rows) - 1, len(names)), np.nan)
    for i, r in enumerate(rows[1:]):
        for j, v in enumerate(r[: len(names)]):
            try:
                data[i, j] = float(v)
            except ValueError:
                pass
    if "rosbagTimestamp" not in names:
        raise HarnessError(f"{path}: no rosbagTimestamp column (columns: {', '.join(names)})")
    return names, data


def csv_stamps(path: Path) -> np.ndarray:
    """The ``rosbagTimestamp`` column as exact int64 ns (float64 would lose ~100 ns at 1.6e18)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    j = [h.strip() for h in rows[0]].index("rosbagTimestamp")
    try:
        return np.array([int(r[j]) for r in rows[1:]], dtype=np.int64)
    except ValueError as exc:
        raise HarnessError(f"{path}: rosbagTimestamp is not an integer ns stamp: {exc}") from None


def _cols(names: list[str], data: np.ndarray, wanted: list[str], path: Path) -> np.ndarray:
    missing = [w for w in wanted if w not in names]
    if missing:
        raise HarnessError(f"{path}: columns {missing} missing (columns: {', '.join(names)})")
    return data[:, [names.index(w) for w in wanted]]


class ObvExtractedSequence(Sequence):
    """The toolkit's extracted folder: ``thermal/<ns>.png`` plus topic CSVs beside it."""

    def __init__(self, folder: str | Path, calibration: ThermalCalibration, topics: ObvTopics | None = None,
                 name: str | None = None, dataset: str = "obv", T_body_cam: np.ndarray | None = None,
                 bit_depth: int | None = None, gt_bag: str | Path | None = None, gt_bag_looked: list[str] | None = None):
        import cv2

        self.folder = Path(folder)
        self.gt_bag = None if gt_bag is None else Path(gt_bag)
        self._gt_bag_looked = list(gt_bag_looked or [])
        self._gt: Trajectory | None | bool = False  # False = not read yet
        self.gt_frame = _gt_frame((topics or ObvTopics()).gt, T_body_cam)
        self.source = str(self.folder)
        self.name = name or self.folder.name
        self.dataset = dataset
        self.topics = topics or ObvTopics()
        self.T_body_cam = T_body_cam
        self.T_imu_cam = calibration.T_imu_cam
        self.imu_time_offset_ns = int(round(calibration.imu_time_offset_s * 1e9))
        tdir = self.folder / "thermal"
        files = []
        for p in tdir.glob("*.png") if tdir.is_dir() else []:
            try:
                files.append((int(p.stem), p))
            except ValueError:
                raise HarnessError(f"{p}: thermal image name is not an integer ns timestamp") from None
        if not files:
            raise HarnessError(f"{tdir}: no thermal/<ns>.png images")
        files.sort()
        self._files = files
        img = cv2.imread(str(files[0][1]), cv2.IMREAD_UNCHANGED)
        if img is None or img.ndim != 2:
            raise HarnessError(f"{files[0][1]}: unreadable or not a single-channel image")
        self._shape = img.shape
        self.bit_depth = bit_depth or (8 if img.dtype == np.uint8 else 16)
        self.camera = CameraModel(img.shape[1], img.shape[0], calibration.K, calibration.dist)
        self._imu_csv = self.folder / topic_csv_name(self.topics.imu) if self.topics.imu else None
        self.has_imu = bool(self._imu_csv and self._imu_csv.is_file())

    def __len__(self) -> int:
        return len(self._files)

    def ground_truth(self) -> Trajectory | None:
        """The GT topic's CSV in the folder, else the separate GT bag (``gt_bag``), else None with
        :attr:`gt_missing_reason` saying where it looked. Read once (``frames()`` and ``info()`` ask again)."""
        if self._gt is False:
            self._gt = self._read_gt()
        return self._gt  # type: ignore[return-value]

    def _read_gt(self) -> Trajectory | None:
        if not self.topics.gt:
            self.gt_missing_reason = "no GT topic configured for this sequence"
            return None
        path = self.folder / topic_csv_name(self.topics.gt)
        if not path.is_file():
            if self.gt_bag is not None:
                traj = read_gt_bag(self.gt_bag, self.topics.gt)
                if traj is not None:
                    return _apply_body_cam(traj, self.T_body_cam)
                self.gt_missing_reason = f"{self.gt_bag}: no {self.topics.gt} messages"
                return None
            where = f", and no separate GT bag (looked for {'; '.join(self._gt_bag_looked)})" if self._gt_bag_looked else ""
            self.gt_missing_reason = f"no {path.name} in {self.folder}{where}"
            return None
        names, data = read_topic_csv(path)
        t = csv_stamps(path)
        xyz = _cols(names, data, ["x", "y", "z"], path)
        q = _cols(names, data, ["w", "x.1", "y.1", "z.1"], path)
        return _apply_body_cam(Trajectory(t, xyz, q), self.T_body_cam)

    def _imu(self):
        names, data = read_topic_csv(self._imu_csv)
        t = csv_stamps(self._imu_csv) - self.imu_time_offset_ns
        g = _cols(names, data, ["x.1", "y.1", "z.1"], self._imu_csv)
        a = _cols(names, data, ["x.2", "y.2", "z.2"], self._imu_csv)
        return t, g, a

    def frames(self, max_frames: int | None = None) -> Iterator[Frame]:
        import cv2

        gt = self.ground_truth()
        imu = self._imu() if self.has_imu else None
        lo = 0
        with_gt = 0
        for i, (t, p) in enumerate(self._files):
            if max_frames is not None and i >= max_frames:
                return
            img = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
            if img is None:
                raise HarnessError(f"{p}: unreadable image")
            rb.check_shape(img, self._shape, p, i)
            batch = None
            if imu is not None:
                hi = int(np.searchsorted(imu[0], t, side="right"))
                batch = ImuBatch(imu[0][lo:hi].copy(), imu[1][lo:hi].copy(), imu[2][lo:hi].copy())
                lo = hi
            pose = None if gt is None else interpolate_pose(gt, t)
            with_gt += pose is not None
            yield Frame(index=i, t_ns=t, image=img, bit_depth=self.bit_depth, imu=batch, gt_pose=pose)
        if gt is not None and len(gt) and with_gt == 0:
            _check_gt_overlap(gt, self._files[0][0], self._files[-1][0], self.folder)


# ---------------------------------------------------------------------------------------------
# Writer
# ---------------------------------------------------------------------------------------------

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
    try:
        total = len(seq)
    except TypeError:
        total = 0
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
