"""An MS2 sequence's left thermal camera as a sequence, with its right image, depth and odometry.

The layout is the package's (:mod:`harness.datasets.ms2`). ``T_thrR`` is in millimetres; the reader
converts it to metres. ``R_thrR, T_thrR`` are taken as ``X_right = R X_left + t`` (the stereo
convention of the dataset's rectification).
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

import numpy as np

from harness.core.sequence import CameraModel, Frame, Pose, Sequence, StereoExtrinsics, Trajectory
from harness.datasets.rosbag import check_shape, read_frame_image
from harness.datasets.stamps import read_timestamps
from harness.errors import HarnessError

SPLITS = ("train", "val", "test_day", "test_night", "test_rainy")


def read_split(root: str | Path, split: str) -> list[str]:
    """Sequence names of ``<root>/<split>_list.txt`` (blank lines and ``#`` comments skipped)."""
    if split not in SPLITS:
        raise HarnessError(f"unknown MS2 split {split!r}; valid: {', '.join(SPLITS)}")
    path = Path(root) / f"{split}_list.txt"
    if not path.is_file():
        raise HarnessError(f"{path}: split list not found")
    return [ln.strip() for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")]


def load_calib(path: Path) -> dict:
    """The pickled calibration dict (``np.load(..., allow_pickle=True).item()``)."""
    if not path.is_file():
        raise HarnessError(f"{path}: MS2 calibration not found")
    try:
        obj = np.load(path, allow_pickle=True)
        d = obj.item() if isinstance(obj, np.ndarray) else dict(obj)
    except Exception as exc:
        raise HarnessError(f"{path}: cannot read calibration dict: {exc}") from None
    if not isinstance(d, dict) or "K_thrL" not in d:
        raise HarnessError(f"{path}: calibration has no K_thrL (keys: {sorted(d) if isinstance(d, dict) else type(d)})")
    return d


class MS2Sequence(Sequence):
    """One MS2 sequence's left thermal camera (right image, depth and odometry when present)."""

    def __init__(self, root: str | Path, seq: str, dataset: str = "ms2", depth_kind: str = "depth_filtered",
                 with_right: bool = True, fps: float = 15.0):
        import cv2

        self.root = Path(root)
        self.name = seq
        self.dataset = dataset
        self.seq_dir = self.root / "sync_data" / seq
        self.left_dir = self.seq_dir / "thr" / "img_left"
        self.source = str(self.seq_dir)
        if not self.left_dir.is_dir():
            raise HarnessError(f"{self.left_dir}: MS2 thermal images not found")
        self._files = sorted(self.left_dir.glob("*.png"))
        if not self._files:
            raise HarnessError(f"{self.left_dir}: no PNG images")
        self.n_frames = len(self._files)
        ts_file = self.seq_dir / "thr" / "img_left_timestamp.txt"
        if ts_file.is_file():
            self._t = read_timestamps(ts_file, len(self._files))
        else:  # documented fallback: frame index at the camera rate
            self._t = (np.arange(len(self._files)) * (1e9 / fps)).astype(np.int64)
        first = cv2.imread(str(self._files[0]), cv2.IMREAD_UNCHANGED)
        if first is None or first.ndim != 2:
            raise HarnessError(f"{self._files[0]}: unreadable or not single-channel")
        self._shape = first.shape
        self.bit_depth = 16 if first.dtype == np.uint16 else 8
        cal = load_calib(self.seq_dir / "calib.npy")
        self.calib = cal
        h, w = first.shape
        self.camera = CameraModel(w, h, np.asarray(cal["K_thrL"], dtype=np.float64).reshape(3, 3))
        self.right_dir = self.seq_dir / "thr" / "img_right"
        self.stereo = None
        if with_right and self.right_dir.is_dir() and "R_thrR" in cal and "T_thrR" in cal:
            KR = np.asarray(cal.get("K_thrR", cal["K_thrL"]), dtype=np.float64).reshape(3, 3)
            self.stereo = StereoExtrinsics(
                np.asarray(cal["R_thrR"], dtype=np.float64).reshape(3, 3),
                np.asarray(cal["T_thrR"], dtype=np.float64).reshape(3) / 1000.0,  # mm -> m
                CameraModel(w, h, KR),
            )
        self.depth_dir = self.root / "proj_depth" / seq / "thr" / depth_kind
        self.has_depth = self.depth_dir.is_dir()
        self.odom_dir = self.root / "odom" / seq / "thr"

    def _pose_file(self, stem: str) -> Path:
        return self.odom_dir / f"{stem}.txt"

    def _read_pose(self, i: int) -> Pose | None:
        p = self._pose_file(self._files[i].stem)
        if not p.is_file():
            return None
        try:
            T = np.loadtxt(p, dtype=np.float64).reshape(-1)
        except ValueError as exc:
            raise HarnessError(f"{p}: not a 4x4 matrix: {exc}") from None
        if T.size not in (12, 16):
            raise HarnessError(f"{p}: expected a 4x4 (or 3x4) matrix, found {T.size} numbers")
        M = np.eye(4)
        M[:3] = T[:12].reshape(3, 4)
        tr = Trajectory.from_matrices(np.array([self._t[i]]), M[None])
        return tr.pose_at(0)

    def ground_truth(self) -> Trajectory | None:
        if not self.odom_dir.is_dir():
            return None
        poses = [p for p in (self._read_pose(i) for i in range(len(self._files))) if p is not None]
        return Trajectory.from_poses(poses) if poses else None

    def frames(self, max_frames: int | None = None) -> Iterator[Frame]:
        import cv2

        for i, f in enumerate(self._files):
            if max_frames is not None and i >= max_frames:
                return
            img = read_frame_image(f, self._shape, i)
            right = None
            if self.stereo is not None:
                rp = self.right_dir / f.name
                right = cv2.imread(str(rp), cv2.IMREAD_UNCHANGED)
                if right is None:
                    raise HarnessError(f"{rp}: right image missing or unreadable")
                check_shape(right, self._shape, rp, i)
            depth = None
            dp = self.depth_dir / f.name
            if self.has_depth and dp.is_file():
                d = cv2.imread(str(dp), cv2.IMREAD_UNCHANGED)
                if d is None or d.dtype != np.uint16:
                    raise HarnessError(f"{dp}: depth must be a uint16 PNG (metres * 256)")
                depth = d.astype(np.float32) / 256.0
            yield Frame(index=i, t_ns=int(self._t[i]), image=img, bit_depth=self.bit_depth, right=right,
                        gt_pose=self._read_pose(i), gt_depth=depth)
