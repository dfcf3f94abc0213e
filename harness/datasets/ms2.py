"""MS2 multi-spectral stereo (Shin et al., CVPR 2023): thermal folder tree reader and writer.

Layout under the root::

    sync_data/<seq>/thr/img_left/NNNNNN.png      uint16 raw, rectified 640x256
    sync_data/<seq>/thr/img_right/NNNNNN.png     (stereo right, optional)
    sync_data/<seq>/thr/img_left_timestamp.txt   one stamp per frame (seconds, or integer ns)
    sync_data/<seq>/calib.npy                    pickled dict: K_thrL, K_thrR, R_thrR, T_thrR (mm), ...
    proj_depth/<seq>/thr/depth_filtered/NNNNNN.png  uint16 = metres * 256, 0 = invalid
    odom/<seq>/thr/NNNNNN.txt                    4x4 pose of the left thermal camera w.r.t. the first frame
    train_list.txt, val_list.txt, test_{day,night,rainy}_list.txt

``T_thrR`` is in millimetres; the reader converts it to metres. ``R_thrR, T_thrR`` are taken as
``X_right = R X_left + t`` (the stereo convention of the dataset's rectification).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from harness.core.sequence import CameraModel, Frame, Pose, Sequence, StereoExtrinsics, Trajectory
from harness.datasets.folder import read_timestamps
from harness.datasets.rosbag import check_shape, read_frame_image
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

    def __len__(self) -> int:
        return len(self._files)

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


def write_ms2(seq: Sequence, root: str | Path, seq_name: str, progress: Callable[[int, int], None] | None = None,
              max_frames: int | None = None) -> Path:
    """Write ``seq`` as an MS2 tree under ``root`` (thermal PNGs, timestamps, depth PNG = m*256,
    per-frame 4x4 odometry relative to the first frame, ``calib.npy`` with ``T_thrR`` in mm).

    Each of the three sub-trees is written to a temporary folder and renamed at the end.
    """
    import cv2

    root = Path(root)
    parts = {
        "sync": root / "sync_data" / seq_name,
        "depth": root / "proj_depth" / seq_name / "thr" / "depth_filtered",
        "odom": root / "odom" / seq_name / "thr",
    }
    tmps = {k: p.with_name(f".{p.name}.part{os.getpid()}") for k, p in parts.items()}
    for k, p in parts.items():
        if p.exists():
            raise HarnessError(f"{p}: already exists; remove it or choose another sequence name")
        p.parent.mkdir(parents=True, exist_ok=True)
        shutil.rmtree(tmps[k], ignore_errors=True)
        tmps[k].mkdir(parents=True)
    try:
        total = len(seq)
    except TypeError:
        total = 0
    left = tmps["sync"] / "thr" / "img_left"
    right = tmps["sync"] / "thr" / "img_right"
    left.mkdir(parents=True)
    stamps: list[int] = []
    T0_inv = None
    n = 0
    try:
        for fr in seq.frames(max_frames=max_frames):
            name = f"{n:06d}.png"
            _imwrite(left / name, fr.image)
            if fr.right is not None:
                right.mkdir(exist_ok=True)
                _imwrite(right / name, fr.right)
            if fr.gt_depth is not None:
                d = np.clip(np.nan_to_num(np.asarray(fr.gt_depth, np.float64)) * 256.0, 0, 65535)
                _imwrite(tmps["depth"] / name, np.round(d).astype(np.uint16))
            if fr.gt_pose is not None:
                T = fr.gt_pose.matrix()
                if T0_inv is None:
                    T0_inv = np.linalg.inv(T)
                np.savetxt(tmps["odom"] / f"{n:06d}.txt", T0_inv @ T, fmt="%.9f")
            stamps.append(int(fr.t_ns))
            n += 1
            if progress is not None:
                progress(n, max(total, n))
        if n == 0:
            raise HarnessError(f"{root}: sequence {seq.name!r} yielded no frames; nothing written")
        # integer nanoseconds, one per line, as the real files hold them (the reader takes seconds too)
        (tmps["sync"] / "thr" / "img_left_timestamp.txt").write_text("".join(f"{int(t)}\n" for t in stamps))
        cal = {"K_thrL": np.asarray(seq.camera.K, np.float64)}
        st = getattr(seq, "stereo", None)
        if st is not None:
            cal["K_thrR"] = np.asarray((st.right_camera or seq.camera).K, np.float64)
            cal["R_thrR"] = np.asarray(st.R, np.float64)
            cal["T_thrR"] = np.asarray(st.t, np.float64).reshape(3, 1) * 1000.0  # m -> mm
        np.save(tmps["sync"] / "calib.npy", np.array(cal, dtype=object), allow_pickle=True)
        for k, p in parts.items():
            tmps[k].rename(p)
    finally:
        for t in tmps.values():
            shutil.rmtree(t, ignore_errors=True)
    return parts["sync"]


def _imwrite(path: Path, img: np.ndarray) -> None:
    import cv2

    if not cv2.imwrite(str(path), img):
        raise HarnessError(f"{path}: cannot write image")
