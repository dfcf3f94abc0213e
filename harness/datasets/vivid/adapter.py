"""The ViViD adapters: ViViD++ bags (header stamps, Vicon GT CSV) and Shin et al.'s preprocessed folders.

ViViD++ intrinsics, first found wins: an inline ``calibration: {K, dist}``, the official
``calibration_results.zip`` (beside the bag, one folder up or at the root), else a nominal pinhole.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from harness.datasets.locate import locate_under_roots, root_of, sequence_folder
from harness.datasets.reader import OpenOptions, ReaderBase
from harness.errors import HarnessError

if TYPE_CHECKING:
    from harness.core.sequence import Sequence
    from harness.datasets.schema import DatasetConfig, SequenceConfig


class VividBagReader(ReaderBase):
    """ViViD++ ROS1 bags; a bare bag is not told apart from any other, so paths go to the plain bag reader."""

    def locate(self, ds: DatasetConfig, seq: SequenceConfig, root: str | Path | None = None) -> Path:
        return locate_under_roots(ds, seq, root)

    def open(self, ds: DatasetConfig, seq: SequenceConfig, root: str | Path | None, options: OpenOptions) -> Sequence:
        from harness.core.sequence import CameraModel
        from harness.datasets.rosbag import scan_image_topic
        from harness.datasets.vivid.bag import VividBagSequence
        from harness.datasets.vivid.calibration_zip import find_calibration_zip, read_calibration_zip

        loc = self.locate(ds, seq, root)
        topic = options.image_topic or seq.topics.get("image") or ds.topics.get("image")
        if not topic:
            raise HarnessError(f"{ds.name}: no thermal topic configured (topics.image in datasets.yaml)")
        base = root_of(ds, loc, root)
        gt, gt_why = None, f"no gt_csv for {ds.name}/{seq.name} in datasets.yaml"
        if seq.gt_csv:
            cands = list(dict.fromkeys([loc.parent / seq.gt_csv, base / seq.gt_csv]))
            gt = next((c for c in cands if c.is_file()), None)
            gt_why = f"ground-truth CSV not found (looked for {'; '.join(map(str, cands))})"
        # intrinsics: inline datasets.yaml, else the official calibration_results.zip, else nominal
        camera, cal_src = None, None
        cal = seq.calibration or ds.calibration
        zpath = None if cal is not None and cal.K is not None else find_calibration_zip(loc, base)
        if cal is not None and cal.K is not None or zpath is not None:
            _n, w, h, _d = scan_image_topic(loc, topic)
            if zpath is None:
                camera, cal_src = cal.camera(w, h), "datasets.yaml"
            else:
                zc = read_calibration_zip(zpath, image_topic=topic, size=(w, h))
                camera, cal_src = CameraModel(w, h, zc.K, zc.dist), zc.source
        T_bc = seq.T_body_cam if seq.T_body_cam is not None else ds.T_body_cam
        return VividBagSequence(loc, topic, camera=camera, gt_csv=gt, name=seq.name, dataset=ds.name, T_body_cam=T_bc,
                                gt_missing_reason=gt_why, calibration_source=cal_src)


class VividFolderReader:
    """Shin et al.'s ViViD: ``<seq>/Thermal/%06d.png``, ``poses_T.txt``, ``cam_T.txt``."""

    def recognise(self, path: Path) -> bool:
        return path.is_dir() and (path / "Thermal").is_dir() and (path / "poses_T.txt").is_file()

    def locate(self, ds: DatasetConfig, seq: SequenceConfig, root: str | Path | None = None) -> Path:
        return locate_under_roots(ds, seq, root, sequence_folder(seq))

    def open(self, ds: DatasetConfig, seq: SequenceConfig, root: str | Path | None, options: OpenOptions) -> Sequence:
        from harness.datasets.vivid.shin import DEFAULT_FPS, ShinVividSequence

        loc = self.locate(ds, seq, root)
        fps = options.fps or seq.fps or ds.fps or DEFAULT_FPS
        return ShinVividSequence(loc, name=seq.name, dataset=ds.name, fps=fps)

    def open_path(self, path: Path, options: OpenOptions, ds: DatasetConfig | None) -> Sequence:
        from harness.datasets.vivid.shin import DEFAULT_FPS, ShinVividSequence

        return ShinVividSequence(path, fps=options.fps or DEFAULT_FPS)
