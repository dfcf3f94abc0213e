"""The schema of ``datasets.yaml``: a dataset, its sequences and their calibration, as typed dataclasses.

Shared by the registry that loads them (:mod:`harness.datasets.registry`), the reader protocol
(:mod:`harness.datasets.reader`) and every reader; it imports none of them. Paths and roots in it
may hold ``${VAR}`` / ``${VAR:-default}`` and a leading ``~``, expanded by :func:`expand` when used.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from harness.config import from_dict
from harness.core.sequence import CameraModel, ImuNoise

#: The user's registry file, merged over the package's.
USER_FILE = "${TIDY_DATASETS:-~/.config/tidy-harness/datasets.yaml}"

_VAR = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)(?::-([^}]*))?\}")


def expand(text: str) -> str:
    """Expand ``${VAR}`` / ``${VAR:-default}`` (nested defaults allowed) and a leading ``~``."""
    prev = None
    while prev != text:
        prev = text
        text = _VAR.sub(lambda m: os.environ.get(m.group(1)) or (m.group(2) or ""), text)
    return os.path.expanduser(text)


@dataclass
class CalibrationConfig:
    """Inline calibration, or files (relative to the dataset root) holding it."""

    K: list | None = None  #: 3x3 camera matrix
    dist: list | None = None  #: k1 k2 p1 p2 k3
    T_imu_cam: list | None = None  #: 4x4, camera points -> IMU frame
    imu_time_offset_s: float = 0.0  #: t_imu = t_cam + offset
    imu_noise: dict | None = None  #: :class:`~harness.core.sequence.ImuNoise` fields (densities, random walks)
    file: str | None = None  #: numpy-dump calibration text
    imu_cam_file: str | None = None  #: Kalibr results-imucam report
    lidar_file: str | None = None  #: OBV ``Handheld_lidar.txt`` (RGB->LiDAR): T_body_cam when not given

    def noise(self, where: str) -> ImuNoise | None:
        """The stated IMU noise as an :class:`ImuNoise` (``None`` when not given)."""
        if self.imu_noise is None:
            return None
        return from_dict(ImuNoise, {**self.imu_noise, "source": where}, f"{where}: calibration.imu_noise")

    def camera(self, width: int, height: int) -> CameraModel | None:
        """The inline ``K``/``dist`` as a camera of ``width`` x ``height`` pixels; None without them."""
        if self.K is None:
            return None
        return CameraModel(width, height, np.asarray(self.K, dtype=np.float64), np.asarray(self.dist, dtype=np.float64))


@dataclass
class SequenceConfig:
    name: str
    file: list[str] = field(default_factory=list)  #: bag file names (any one found under a root)
    folder: str | None = None  #: folder relative to the root
    gt_csv: str | None = None  #: ground-truth CSV relative to the bag's folder or the root
    gt_bag: str | None = None  #: OBV: a separate ground-truth bag (``gt/gt_<N>.bag``), used when the sensor bag has no GT topic
    split: str | None = None
    topics: dict = field(default_factory=dict)
    calibration: CalibrationConfig | None = None
    T_body_cam: list | None = None
    fps: float | None = None
    params: dict = field(default_factory=dict)  #: synthetic: scene, trajectory, noise, frames, seed, ...


@dataclass
class DatasetConfig:
    name: str
    reader: str
    root: str
    roots: list[str] = field(default_factory=list)
    url: str = ""
    description: str = ""
    topics: dict = field(default_factory=dict)
    calibration: CalibrationConfig | None = None
    T_body_cam: list | None = None
    fps: float | None = None
    sequences: dict[str, SequenceConfig] = field(default_factory=dict)
    aliases: dict[str, list[str]] = field(default_factory=dict)

    def search_roots(self, override: str | Path | None = None) -> list[Path]:
        """``--root`` alone when given, else ``root`` then the extra ``roots`` (expanded)."""
        if override is not None:
            return [Path(expand(str(override)))]
        return [Path(expand(r)) for r in [self.root, *self.roots]]
