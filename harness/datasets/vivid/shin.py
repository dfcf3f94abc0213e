"""Shin et al.'s preprocessed ViViD folder as a sequence.

**Layout** (UkcheolShin/ThermalMonoDepth ``prepare_train_data_VIVID.py``): ``<seq>/Thermal/%06d.png``
uint16 320x256, ``Depth_T/%06d.npy`` (metres), ``poses_T.txt`` N x 12 row-major 3x4 ``T_world_cam``
(one row per image), ``cam_T.txt`` 3x3; sequence folders carry the ``indoor_``/``outdoor_`` prefix
(``indoor_robust_dark``, ``indoor_aggresive_dark``, ...). It holds **no timestamps**, and frames
were subsampled by camera speed (``get_scene_imgs``, min_speed 0.15 m/s) while the file number
keeps the raw 1-based frame index; so a frame is stamped ``(number - 1) / fps`` (``fps`` from
``datasets.yaml``; the raw rate, 30 Hz, is *unverified*). ``Depth_T`` is saved at its own size, not
resized to the thermal frames: frames carry it as it is and the depth evaluation resizes the
prediction to it, as the authors' ``eval_vivid/eval_depth.py`` does
(:attr:`ShinVividSequence.resize_depth_prediction_to_gt`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

import numpy as np

from harness.core.sequence import CameraModel, Frame, Sequence, Trajectory
from harness.datasets.rosbag import read_frame_image
from harness.errors import HarnessError

DEFAULT_FPS = 30.0


class ShinVividSequence(Sequence):
    """``<seq>/Thermal/%06d.png`` + ``Depth_T/%06d.npy`` + ``poses_T.txt`` + ``cam_T.txt`` (Shin et al.).

    Frame ``i`` is file ``Thermal/<number>.png`` (sorted by number) stamped ``(number - base) / fps``:
    ``base`` is 1 (the raw 1-based index the preparation script keeps), or 0 when the folder holds
    ``000000.png`` (a 0-based folder, e.g. one :func:`write_vivid` wrote), see :attr:`number_base`.
    ``gt_depth`` is ``Depth_T/<number>.npy`` at its own size (often not the thermal frame's).
    """

    #: Depth GT is stored at its own size; the depth stage resizes the prediction to it (inverse
    #: depth, bilinear), as ThermalMonoDepth's eval_vivid/eval_depth.py does.
    resize_depth_prediction_to_gt = True

    def __init__(self, folder: str | Path, name: str | None = None, dataset: str = "vivid_shin",
                 fps: float = DEFAULT_FPS, bit_depth: int = 14):
        import cv2

        self.folder = Path(folder)
        self.name = name or self.folder.name
        self.dataset = dataset
        self.source = str(self.folder)
        if not (float(fps) > 0):
            raise HarnessError(f"{self.folder}: fps must be > 0, got {fps}")
        self.fps = float(fps)
        tdir = self.folder / "Thermal"
        numbered = []
        for p in tdir.glob("*.png") if tdir.is_dir() else []:
            try:
                numbered.append((int(p.stem), p))
            except ValueError:
                raise HarnessError(f"{p}: thermal image name is not a frame number (Thermal/%06d.png)") from None
        if not numbered:
            raise HarnessError(f"{tdir}: no Thermal/%06d.png images")
        numbered.sort()
        dup = [a for a, b in zip(numbered, numbered[1:]) if a[0] == b[0]]
        if dup:
            raise HarnessError(f"{tdir}: frame number {dup[0][0]} appears twice ({dup[0][1].name})")
        self._numbers = [n for n, _ in numbered]
        self._files = [p for _, p in numbered]
        self.n_frames = len(self._files)
        #: 1: file numbers are the raw 1-based frame index (the real layout); 0: a 0-based folder
        self.number_base = 0 if self._numbers[0] == 0 else 1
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
        self.has_depth = self.depth_dir.is_dir() and any(self.depth_dir.glob("*.npy"))
        self._gt: Trajectory | None | bool = False

    def _stamp(self, i: int) -> int:
        return int(round((self._numbers[i] - self.number_base) * 1e9 / self.fps))

    def ground_truth(self) -> Trajectory | None:
        """``poses_T.txt`` (one row per image, in file-number order), or None with :attr:`gt_missing_reason`."""
        if self._gt is False:
            p = self.folder / "poses_T.txt"
            if not p.is_file():
                self._gt = None
                self.gt_missing_reason = (f"no poses_T.txt in {self.folder} (the preparation script writes it "
                                          f"only with --with-pose)")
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
                self.gt_source = str(p)
        return self._gt  # type: ignore[return-value]

    def _depth(self, f: Path) -> np.ndarray | None:
        dp = self.depth_dir / (f.stem + ".npy")
        if not (self.has_depth and dp.is_file()):
            return None
        try:
            depth = np.load(dp)
        except (ValueError, OSError, EOFError) as exc:
            raise HarnessError(f"{dp}: cannot read depth: {exc}") from None
        depth = np.squeeze(depth) if depth.ndim == 3 and 1 in (depth.shape[0], depth.shape[-1]) else depth
        if depth.ndim != 2 or not np.issubdtype(depth.dtype, np.number):
            raise HarnessError(f"{dp}: depth must be a numeric [H, W] array, got {depth.dtype} {list(depth.shape)}")
        return depth.astype(np.float32)

    def frames(self, max_frames: int | None = None) -> Iterator[Frame]:
        gt = self.ground_truth()
        for i, f in enumerate(self._files):
            if max_frames is not None and i >= max_frames:
                return
            img = read_frame_image(f, self._shape, i)
            yield Frame(index=i, t_ns=self._stamp(i), image=img, bit_depth=self.bit_depth,
                        gt_pose=None if gt is None else gt.pose_at(i), gt_depth=self._depth(f))
