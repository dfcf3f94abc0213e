"""Writing any sequence in Shin et al.'s ViViD folder layout (:mod:`harness.datasets.vivid.shin` reads it)."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from harness.core.sequence import Sequence
from harness.errors import HarnessError
from tidy.fileio import atomic_folder


def write_vivid(seq: Sequence, folder: str | Path, progress: Callable[[int, int], None] | None = None,
                max_frames: int | None = None) -> Path:
    """Write ``seq`` in Shin et al.'s ViViD layout (``Thermal/``, ``Depth_T/``, ``poses_T.txt``,
    ``cam_T.txt``); written to a temporary folder renamed at the end. Stamps are not stored: files are
    numbered 0, 1, 2, ... (0-based, which :class:`ShinVividSequence` recognises by ``000000.png``)."""
    import cv2

    folder = Path(folder)
    if folder.exists():
        raise HarnessError(f"{folder}: already exists; remove it or choose another folder")
    total = seq.n_frames or 0
    poses = []
    n = 0
    with atomic_folder(folder) as tmp:
        (tmp / "Thermal").mkdir(parents=True)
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
    return folder
