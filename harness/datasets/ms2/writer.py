"""Writing any sequence as an MS2 tree (:mod:`harness.datasets.ms2.reader` reads it)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Callable

import numpy as np

from harness.core.sequence import Sequence
from harness.errors import HarnessError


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
    total = seq.n_frames or 0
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
