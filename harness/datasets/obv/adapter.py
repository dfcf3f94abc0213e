"""The OdomBeyondVision adapter: a sensor bag or the toolkit's extracted folder, with its calibration and GT.

Registered sequences are found by bag name anywhere under a root, or as an extracted folder
(``<root>/<folder, sequence or bag stem>/thermal/``). Calibration, first found wins: texts beside
the bag (``<stem>_thermal.txt``, ``_imu_cam.txt``), the files ``calibration:`` names (relative to
the root), the inline ``K``/``dist``/``T_imu_cam``. ``T_body_cam``: the sequence's own, else
composed from an RGB->LiDAR text (``calibration.lidar_file`` or ``<stem>_lidar.txt``), else the
dataset's. A separate GT bag (``gt_bag:``) is looked for beside, one folder up and under the root.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from harness.datasets.locate import locate_under_roots, root_of
from harness.datasets.reader import OpenOptions
from harness.datasets.schema import expand

if TYPE_CHECKING:
    from harness.core.sequence import Sequence
    from harness.datasets.schema import DatasetConfig, SequenceConfig


def _is_bag(path: Path) -> bool:
    return path.is_file() and path.suffix == ".bag" or path.is_dir() and (path / "metadata.yaml").is_file()


class ObvReader:
    """OBV sensor bags (ROS1 or ROS2) and extracted folders (``thermal/<ns>.png`` plus topic CSVs)."""

    def recognise(self, path: Path) -> bool:
        """A bag holding the OBV thermal topic, or a folder with ``thermal/*.png``."""
        from harness.datasets.obv.topics import ObvTopics
        from harness.datasets.rosbag import open_bag
        from harness.errors import HarnessError

        if _is_bag(path):
            try:
                with open_bag(path) as r:
                    topics = {c.topic for c in r.connections}
            except HarnessError:
                return False
            return ObvTopics().image in topics
        return path.is_dir() and (path / "thermal").is_dir() and any((path / "thermal").glob("*.png"))

    def locate(self, ds: DatasetConfig, seq: SequenceConfig, root: str | Path | None = None) -> Path:
        def extracted(r: Path):  # the toolkit's extracted folder, named after the sequence or the bag
            for name in [seq.folder, seq.name, *(Path(f).stem for f in seq.file)]:
                if name and (r / name / "thermal").is_dir():
                    return r / name, None
            return None, None

        return locate_under_roots(ds, seq, root, extracted)

    def open(self, ds: DatasetConfig, seq: SequenceConfig, root: str | Path | None, options: OpenOptions) -> Sequence:
        from harness.datasets.obv.bag import ObvBagSequence
        from harness.datasets.obv.calibration import body_cam_from_lidar, load_calibration
        from harness.datasets.obv.extracted import ObvExtractedSequence
        from harness.datasets.obv.gt import find_gt_bag
        from harness.datasets.obv.topics import ObvTopics

        loc = self.locate(ds, seq, root)
        base = root_of(ds, loc, root)
        topics = ObvTopics(**{**ds.topics, **seq.topics})
        f, g, inline = thermal_calibration(ds, seq, base)
        gt_bag, looked = find_gt_bag(seq.gt_bag, loc, base)
        lidar = _lidar_file(ds, seq, loc, base)
        # calibration text beside an extracted folder: <folder>_thermal.txt / <folder>_imu_cam.txt
        cal = load_calibration(loc.parent / f"{loc.name}.bag" if loc.is_dir() else loc, f, g, inline)
        # T_body_cam: the sequence's own, else composed from an RGB->LiDAR text, else the dataset's inline one
        T_bc = seq.T_body_cam
        if T_bc is None and lidar is not None:
            T_bc = body_cam_from_lidar(lidar, cal)
        if T_bc is None:
            T_bc = ds.T_body_cam
        T_bc = None if T_bc is None else np.asarray(T_bc, dtype=np.float64)
        kind = ObvExtractedSequence if loc.is_dir() else ObvBagSequence
        out = kind(loc, cal, topics, name=seq.name, dataset=ds.name, T_body_cam=T_bc, gt_bag=gt_bag,
                   gt_bag_looked=looked)
        stated = seq.calibration or ds.calibration
        out.imu_noise = None if stated is None else stated.noise(f"{ds.name}/{seq.name}")
        return out

    def open_path(self, path: Path, options: OpenOptions, ds: DatasetConfig | None) -> Sequence:
        """With a bag come the calibration texts beside it, its IMU and its GT topic; another image
        topic (``options.image_topic``) reads the bag as a plain one."""
        from harness.datasets.obv.bag import ObvBagSequence
        from harness.datasets.obv.calibration import load_calibration
        from harness.datasets.obv.extracted import ObvExtractedSequence
        from harness.datasets.obv.topics import ObvTopics
        from harness.datasets.plain.adapter import BagReader, FolderReader
        from harness.datasets.schema import SequenceConfig

        if options.image_topic and options.image_topic != ObvTopics().image:
            plain = BagReader() if BagReader().recognise(path) else FolderReader()
            return plain.open_path(path, options, None)
        inline = None
        if ds is not None:
            inline = thermal_calibration(ds, SequenceConfig(name=path.stem), path.parent)[2]
        topics = ObvTopics(**(ds.topics if ds is not None else {}))
        name = path.stem if path.is_file() else path.name
        if path.is_dir() and not (path / "metadata.yaml").is_file():
            cal = load_calibration(path.parent / f"{path.name}.bag", None, None, inline)
            return ObvExtractedSequence(path, cal, topics, name=name, dataset="obv")
        cal = load_calibration(path, None, None, inline)
        return ObvBagSequence(path, cal, topics, name=name, dataset="obv")


def thermal_calibration(ds: DatasetConfig, seq: SequenceConfig, root: Path):
    """``(thermal text, Kalibr report, inline ThermalCalibration)`` from the sequence's (else the
    dataset's) ``calibration:``; relative files are under ``root``; None where not given."""
    from harness.datasets.calib import ThermalCalibration

    cal = seq.calibration or ds.calibration
    if cal is None:
        return None, None, None
    f = Path(expand(cal.file)) if cal.file else None
    g = Path(expand(cal.imu_cam_file)) if cal.imu_cam_file else None
    f = f if f is None or f.is_absolute() else root / f
    g = g if g is None or g.is_absolute() else root / g
    inline = None
    if cal.K is not None:
        inline = ThermalCalibration(
            np.asarray(cal.K, dtype=np.float64), np.asarray(cal.dist, dtype=np.float64),
            None if cal.T_imu_cam is None else np.asarray(cal.T_imu_cam, dtype=np.float64),
            float(cal.imu_time_offset_s), source="datasets.yaml",
        )
    return f, g, inline


def _lidar_file(ds: DatasetConfig, seq: SequenceConfig, loc: Path, root: Path) -> Path | None:
    """The RGB->LiDAR text: ``calibration.lidar_file`` (relative to the root), else ``<stem>_lidar.txt`` beside."""
    cal = seq.calibration or ds.calibration
    cands = []
    if cal is not None and cal.lidar_file:
        p = Path(expand(cal.lidar_file))
        cands.append(p if p.is_absolute() else root / p)
    stem = loc.name if loc.is_dir() else loc.stem
    cands.append(loc.parent / f"{stem}_lidar.txt")
    return next((c for c in cands if c.is_file()), None)
