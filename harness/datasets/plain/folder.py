"""Any folder of single-channel images as a sequence (sorted names, optional timestamps file).

Stamps, in order of preference: a timestamps file (one per line, seconds or integer ns, as
:func:`harness.datasets.stamps.read_timestamps` reads); image names that are integer nanoseconds
(>= 1e12, as the OBV toolkit extracts them); else ``i / fps``. Without a calibration the camera is a
nominal pinhole (f = width, centred principal point): fine for denoising metrics, not for odometry.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

import numpy as np

from harness.core.sequence import CameraModel, Frame, Sequence, Trajectory
from harness.datasets.rosbag import nominal_camera, read_frame_image
from harness.datasets.stamps import read_timestamps
from harness.errors import HarnessError

IMAGE_SUFFIXES = (".png", ".tif", ".tiff", ".pgm", ".jpg", ".jpeg", ".bmp")


def list_images(folder: Path) -> list[Path]:
    """Image files of ``folder`` sorted by name (numeric names sort numerically)."""
    files = [p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file()]

    def key(p: Path):
        return (0, int(p.stem), "") if p.stem.isdigit() else (1, 0, p.name)

    return sorted(files, key=key)


class FolderSequence(Sequence):
    """Sorted images of one folder; 8-bit or 16-bit PNG/TIFF, optional stamps and calibration."""

    gt_missing_reason = "an image folder carries no ground truth"

    def __init__(self, folder: str | Path, camera: CameraModel | None = None, timestamps: str | Path | None = None,
                 fps: float = 30.0, bit_depth: int | None = None, name: str | None = None, dataset: str = "folder"):
        import cv2

        self.folder = Path(folder)
        self.name = name or self.folder.name
        self.dataset = dataset
        self.source = str(self.folder)
        if not self.folder.is_dir():
            raise HarnessError(f"{self.folder}: image folder not found")
        self._files = list_images(self.folder)
        if not self._files:
            raise HarnessError(f"{self.folder}: no images ({', '.join(IMAGE_SUFFIXES)})")
        self.n_frames = len(self._files)
        first = cv2.imread(str(self._files[0]), cv2.IMREAD_UNCHANGED)
        if first is None or first.ndim != 2:
            raise HarnessError(f"{self._files[0]}: unreadable or not a single-channel image")
        self._shape = first.shape
        self.bit_depth = bit_depth or (8 if first.dtype == np.uint8 else 16)
        self.camera = camera or nominal_camera(first.shape[1], first.shape[0])
        if timestamps is not None:
            self._t = read_timestamps(Path(timestamps), len(self._files))
        elif all(p.stem.isdigit() and int(p.stem) >= 10**12 for p in self._files):
            self._t = np.array([int(p.stem) for p in self._files], np.int64)
        else:
            self._t = np.round(np.arange(len(self._files)) * 1e9 / fps).astype(np.int64)

    def ground_truth(self) -> Trajectory | None:
        return None

    def frames(self, max_frames: int | None = None) -> Iterator[Frame]:
        for i, f in enumerate(self._files):
            if max_frames is not None and i >= max_frames:
                return
            img = read_frame_image(f, self._shape, i)
            yield Frame(index=i, t_ns=int(self._t[i]), image=img, bit_depth=self.bit_depth)
