"""The OdomBeyondVision toolkit's extracted folder as a sequence: ``thermal/<ns>.png`` plus topic CSVs.

**Layout**: ``<dir>/thermal/<ns>.png`` (ns = bag record time) and CSVs named by topic (``/`` ->
``_slash_``, :func:`~harness.datasets.obv.topics.topic_csv_name`) with first column
``rosbagTimestamp`` (ns); Odometry and PoseStamped columns ``x,y,z`` (position) then
``x.1,y.1,z.1,w``; IMU ``x,y,z,w`` (orientation), ``x.1,y.1,z.1`` (gyro), ``x.2,y.2,z.2`` (accel).
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Iterator

import numpy as np

from harness.core.sequence import CameraModel, Frame, ImuBatch, Sequence, Trajectory
from harness.datasets import rosbag as rb
from harness.datasets.calib import ThermalCalibration
from harness.datasets.obv.gt import apply_body_cam, gt_frame_name, read_gt_bag
from harness.datasets.obv.topics import ObvTopics, topic_csv_name
from harness.datasets.poses import check_gt_overlap, interpolate_pose
from harness.errors import HarnessError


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
    """The ``rosbagTimestamp`` column as exact int64 ns (float64 cannot hold epoch nanoseconds exactly)."""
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
        self.gt_frame = gt_frame_name((topics or ObvTopics()).gt, T_body_cam)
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
        self.n_frames = len(files)
        img = cv2.imread(str(files[0][1]), cv2.IMREAD_UNCHANGED)
        if img is None or img.ndim != 2:
            raise HarnessError(f"{files[0][1]}: unreadable or not a single-channel image")
        self._shape = img.shape
        self.bit_depth = bit_depth or (8 if img.dtype == np.uint8 else 16)
        self.camera = CameraModel(img.shape[1], img.shape[0], calibration.K, calibration.dist)
        self._imu_csv = self.folder / topic_csv_name(self.topics.imu) if self.topics.imu else None
        self.has_imu = bool(self._imu_csv and self._imu_csv.is_file())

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
                    return apply_body_cam(traj, self.T_body_cam)
                self.gt_missing_reason = f"{self.gt_bag}: no {self.topics.gt} messages"
                return None
            where = f", and no separate GT bag (looked for {'; '.join(self._gt_bag_looked)})" if self._gt_bag_looked else ""
            self.gt_missing_reason = f"no {path.name} in {self.folder}{where}"
            return None
        names, data = read_topic_csv(path)
        t = csv_stamps(path)
        xyz = _cols(names, data, ["x", "y", "z"], path)
        q = _cols(names, data, ["w", "x.1", "y.1", "z.1"], path)
        return apply_body_cam(Trajectory(t, xyz, q), self.T_body_cam)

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
            check_gt_overlap(gt, self._files[0][0], self._files[-1][0], self.folder)
