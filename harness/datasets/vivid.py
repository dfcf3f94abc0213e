"""ViViD++ (Lee et al., RA-L 2022) bags and ViViD as preprocessed by Shin et al.; folder writer.

**ViViD++ bags**: ``handheld_indoor/{dark,global,local,varying}_{aggressive|aggresive,robust,unstable}.bag``
with ground truth CSVs in ``pose/``. Thermal is 640x512 14-bit radiometric (FLIR A65) on a topic
that is configured in ``datasets.yaml`` (the handheld topic name is not documented). Times are the
**header stamps** (the dataset says so), not bag record times. The GT CSV layout is not documented
either: :func:`read_pose_csv` accepts a header naming time, x/y/z and qx/qy/qz/qw columns, or, without
a header, TUM order ``t x y z qx qy qz qw``; times >= 1e12 are ns, else seconds.

**Shin et al.'s folder** (``<seq>/Thermal/%06d.png`` uint16 320x256, ``Depth_T/%06d.npy`` metres,
``poses_T.txt`` N x 12 row-major 3x4 ``T_world_cam`` (KITTI convention), ``cam_T.txt`` 3x3): it holds
**no timestamps**; frame ``i`` is stamped ``i / fps`` with ``fps`` from ``datasets.yaml`` (default 30 Hz,
an assumption: the A65 runs at 30 Hz and the preprocessing keeps consecutive frames).
"""

from __future__ import annotations

import csv
import os
import shutil
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from harness.core.sequence import CameraModel, Frame, Sequence, Trajectory
from harness.datasets.rosbag import BagSequence, check_shape, read_frame_image
from harness.errors import HarnessError

DEFAULT_FPS = 30.0


def read_pose_csv(path: str | Path) -> Trajectory:
    """A pose CSV -> :class:`Trajectory` (see the module docstring for the accepted layouts)."""
    path = Path(path)
    try:
        with open(path, newline="") as f:
            text = f.read()
    except OSError as exc:
        raise HarnessError(f"{path}: cannot read: {exc.strerror}") from None
    delim = "," if "," in text.splitlines()[0] else None
    rows = [r for r in (csv.reader(text.splitlines()) if delim else (ln.split() for ln in text.splitlines())) if r]
    first = [c.strip().lstrip("#").strip().lower() for c in rows[0]]

    def isnum(v: str) -> bool:
        try:
            float(v)
            return True
        except ValueError:
            return False

    if all(isnum(c) for c in first):
        names = ["t", "x", "y", "z", "qx", "qy", "qz", "qw"]
        body = rows
    else:
        names, body = first, rows[1:]
    try:
        data = np.array([[float(v) for v in r] for r in body], dtype=np.float64)
        raw_t = [r for r in body]
    except ValueError as exc:
        raise HarnessError(f"{path}: non-numeric value in pose CSV: {exc}") from None

    def col(*cands: str) -> int:
        for c in cands:
            for j, n in enumerate(names):
                if n == c or n.endswith("." + c) or n.endswith("_" + c) or n.endswith("/" + c):
                    return j
        raise HarnessError(f"{path}: no column among {cands} (columns: {', '.join(names)})")

    jt = col("t", "time", "timestamp", "stamp", "time_s", "time_ns", "timestamp_ns")
    jp = [col("x", "px", "tx", "pos_x"), col("y", "py", "ty", "pos_y"), col("z", "pz", "tz", "pos_z")]
    jq = [col("qw", "ow", "rw", "w"), col("qx", "ox", "rx"), col("qy", "oy", "ry"), col("qz", "oz", "rz")]
    from harness.datasets.folder import stamp_to_ns

    t_ns = np.array([stamp_to_ns(r[jt]) for r in raw_t], dtype=np.int64)
    return Trajectory(t_ns, data[:, jp], data[:, jq])


class VividBagSequence(BagSequence):
    """A ViViD++ bag's thermal topic (14-bit, header stamps) with ground truth from a pose CSV."""

    def __init__(self, path: str | Path, image_topic: str, camera: CameraModel | None = None,
                 gt_csv: str | Path | None = None, name: str | None = None, dataset: str = "vivid"):
        super().__init__(path, image_topic, camera=camera, name=name, dataset=dataset, use_header_stamps=True,
                         bit_depth=14)
        self.gt_csv = Path(gt_csv) if gt_csv else None

    def ground_truth(self) -> Trajectory | None:
        if self.gt_csv is None:
            return None
        if not self.gt_csv.is_file():
            raise HarnessError(f"{self.gt_csv}: ground-truth CSV not found")
        return read_pose_csv(self.gt_csv)

    def frames(self, max_frames: int | None = None) -> Iterator[Frame]:
        from harness.datasets.obv import _check_gt_overlap, interpolate_pose

        gt = self.ground_truth()
        hits, t0, t1 = 0, None, None
        for fr in super().frames(max_frames):
            t0 = fr.t_ns if t0 is None else t0
            t1 = fr.t_ns
            if gt is not None:
                fr.gt_pose = interpolate_pose(gt, fr.t_ns)
                hits += fr.gt_pose is not None
            yield fr
        if gt is not None and len(gt) and t0 is not None and hits == 0:
            _check_gt_overlap(gt, t0, t1, self.gt_csv)


class ShinVividSequence(Sequence):
    """``<seq>/Thermal/%06d.png`` + ``Depth_T/%06d.npy`` + ``poses_T.txt`` + ``cam_T.txt``."""

    def __init__(self, folder: str | Path, name: str | None = None, dataset: str = "vivid_shin",
                 fps: float = DEFAULT_FPS, bit_depth: int = 14):
        import cv2

        self.folder = Path(folder)
        self.name = name or self.folder.name
        self.dataset = dataset
        self.source = str(self.folder)
        self.fps = float(fps)
        tdir = self.folder / "Thermal"
        self._files = sorted(tdir.glob("*.png")) if tdir.is_dir() else []
        if not self._files:
            raise HarnessError(f"{tdir}: no Thermal/%06d.png images")
        first = cv2.imread(str(self._files[0]), cv2.IMREAD_UNCHANGED)
        if first is None or first.ndim != 2:
            raise HarnessError(f"{self._files[0]}: unreadable or not single-channel")
        self._shape = first.shape
        self.bit_depth = bit_depth if first.dtype == np.uint16 else 8
        cam = self.folder / "cam_T.txt"
        if not cam.is_file():
            raise HarnessError(f"{cam}: camera intrinsics (3x3) not found")
        try:
            K = np.loadtxt(cam, dtype=np.float64).reshape(3, 3)
        except ValueError as exc:
            raise HarnessError(f"{cam}: not a 3x3 matrix: {exc}") from None
        self.camera = CameraModel(first.shape[1], first.shape[0], K)
        self.depth_dir = self.folder / "Depth_T"
        self.has_depth = self.depth_dir.is_dir()
        self._gt: Trajectory | None | bool = False

    def __len__(self) -> int:
        return len(self._files)

    def _stamp(self, i: int) -> int:
        return int(round(i * 1e9 / self.fps))

    def ground_truth(self) -> Trajectory | None:
        if self._gt is False:
            p = self.folder / "poses_T.txt"
            if not p.is_file():
                self._gt = None
            else:
                try:
                    rows = np.loadtxt(p, dtype=np.float64, ndmin=2)
                except ValueError as exc:
                    raise HarnessError(f"{p}: cannot parse poses: {exc}") from None
                if rows.shape[1] != 12:
                    raise HarnessError(f"{p}: expected N x 12 (row-major 3x4) poses, found {rows.shape[1]} columns")
                if len(rows) != len(self._files):
                    raise HarnessError(f"{p}: {len(rows)} poses for {len(self._files)} thermal images")
                T = np.tile(np.eye(4), (len(rows), 1, 1))
                T[:, :3, :] = rows.reshape(-1, 3, 4)
                self._gt = Trajectory.from_matrices(np.array([self._stamp(i) for i in range(len(rows))]), T)
        return self._gt  # type: ignore[return-value]

    def frames(self, max_frames: int | None = None) -> Iterator[Frame]:
        gt = self.ground_truth()
        for i, f in enumerate(self._files):
            if max_frames is not None and i >= max_frames:
                return
            img = read_frame_image(f, self._shape, i)
            depth = None
            dp = self.depth_dir / (f.stem + ".npy")
            if self.has_depth and dp.is_file():
                try:
                    depth = np.load(dp).astype(np.float32)
                except ValueError as exc:
                    raise HarnessError(f"{dp}: cannot read depth: {exc}") from None
                if depth.shape != img.shape:
                    raise HarnessError(f"{dp}: depth {depth.shape} does not match image {img.shape}")
            yield Frame(index=i, t_ns=self._stamp(i), image=img, bit_depth=self.bit_depth,
                        gt_pose=None if gt is None else gt.pose_at(i), gt_depth=depth)


def write_vivid(seq: Sequence, folder: str | Path, progress: Callable[[int, int], None] | None = None,
                max_frames: int | None = None) -> Path:
    """Write ``seq`` in Shin et al.'s ViViD layout (``Thermal/``, ``Depth_T/``, ``poses_T.txt``,
    ``cam_T.txt``); written to a temporary folder renamed at the end. Stamps are not stored."""
    import cv2

    folder = Path(folder)
    if folder.exists():
        raise HarnessError(f"{folder}: already exists; remove it or choose another folder")
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = folder.with_name(f".{folder.name}.part{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    (tmp / "Thermal").mkdir(parents=True)
    try:
        total = len(seq)
    except TypeError:
        total = 0
    poses = []
    n = 0
    try:
        for fr in seq.frames(max_frames=max_frames):
            if not cv2.imwrite(str(tmp / "Thermal" / f"{n:06d}.png"), fr.image):
                raise HarnessError(f"{tmp}: cannot write image {n}")
            if fr.gt_depth is not None:
                (tmp / "Depth_T").mkdir(exist_ok=True)
                np.save(tmp / "Depth_T" / f"{n:06d}.npy", np.asarray(fr.gt_depth, np.float32))
            if fr.gt_pose is not None:
                poses.append(fr.gt_pose.matrix()[:3].reshape(-1))
            n += 1
            if progress is not None:
                progress(n, max(total, n))
        if n == 0:
            raise HarnessError(f"{folder}: sequence {seq.name!r} yielded no frames; nothing written")
        if poses:
            if len(poses) != n:
                raise HarnessError(f"{folder}: {len(poses)} of {n} frames have a pose; poses_T.txt needs all")
            np.savetxt(tmp / "poses_T.txt", np.array(poses), fmt="%.9e")
        np.savetxt(tmp / "cam_T.txt", np.asarray(seq.camera.K), fmt="%.9f")
        tmp.rename(folder)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return folder
