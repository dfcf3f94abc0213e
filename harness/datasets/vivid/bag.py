"""A ViViD++ bag as a sequence: its thermal topic (header stamps) with the Vicon GT of a pose CSV.

**ViViD++ bags**: ``handheld_indoor/{dark,global,local,varying}_{aggressive|aggresive,robust,unstable}.bag``
(both spellings occur) with ground truth CSVs ``pose/indoor_<motion>_<light>_gt.csv``, the aggressive
ones spelled ``indoor_aggresive_{dark,global,local}_gt.csv`` (one s, the dataset's own spelling).
Thermal is 640x512 14-bit radiometric (FLIR A65) on a topic configured in ``datasets.yaml``
(``/thermal/image_raw`` comes from third-party extractors only: *unverified*). Times are the
**header stamps** (the dataset says so), not bag record times.

The GT is Vicon, poses of the **Vicon body**, not of the thermal camera. With ``T_body_cam`` (the
camera in the body frame, 4x4, ``datasets.yaml``) :meth:`VividBagSequence.ground_truth` returns
``T_world_body @ T_body_cam`` (``gt_frame = "camera"``); without it the body poses as they are
(``gt_frame = "vicon_body"``). The CSV is read by :func:`~harness.datasets.vivid.pose_csv.read_pose_csv`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

import numpy as np

from harness.core.sequence import CameraModel, Frame, Trajectory
from harness.datasets.poses import check_gt_overlap, interpolate_pose
from harness.datasets.rosbag import BagSequence
from harness.datasets.vivid.calibration_zip import CALIBRATION_ZIP
from harness.datasets.vivid.pose_csv import read_pose_csv
from harness.errors import HarnessError


def body_cam_matrix(T, where: str) -> np.ndarray | None:
    """``T_body_cam`` from ``datasets.yaml`` (4x4, or None) as float64, or an error naming ``where``."""
    if T is None:
        return None
    try:
        M = np.asarray(T, dtype=np.float64)
    except (TypeError, ValueError):
        raise HarnessError(f"{where}: T_body_cam is not a 4x4 matrix of numbers") from None
    if M.shape != (4, 4) or not np.allclose(M[3], [0, 0, 0, 1]):
        raise HarnessError(f"{where}: T_body_cam must be a 4x4 homogeneous matrix, got shape {list(M.shape)}")
    R = M[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-4) or np.linalg.det(R) < 0:
        raise HarnessError(f"{where}: T_body_cam's rotation block is not a rotation")
    return M


class VividBagSequence(BagSequence):
    """A ViViD++ bag's thermal topic (14-bit, header stamps) with ground truth from a pose CSV.

    ``T_body_cam`` [4, 4]: the thermal camera in the Vicon body frame; applied to the GT when given
    (see the module docstring). ``gt_missing_reason``: why there is no GT when ``gt_csv`` is None
    (the registry says where it looked). ``calibration_source``: where ``camera`` came from.
    """

    def __init__(self, path: str | Path, image_topic: str, camera: CameraModel | None = None,
                 gt_csv: str | Path | None = None, name: str | None = None, dataset: str = "vivid",
                 T_body_cam: np.ndarray | None = None, gt_missing_reason: str | None = None,
                 calibration_source: str | None = None):
        super().__init__(path, image_topic, camera=camera, name=name, dataset=dataset, use_header_stamps=True,
                         bit_depth=14)
        self.gt_csv = Path(gt_csv) if gt_csv else None
        self.T_body_cam = body_cam_matrix(T_body_cam, f"{dataset}/{self.name}")
        #: what the GT poses are poses of: the thermal camera when T_body_cam is known, else the Vicon body
        self.gt_frame = "camera" if self.T_body_cam is not None else "vicon_body"
        self.gt_missing_reason = None if self.gt_csv else (gt_missing_reason or "no ground-truth CSV given")
        self.gt_source = None if self.gt_csv is None else str(self.gt_csv)
        #: "datasets.yaml", "calibration_results.zip:<member> (...)", or nominal when neither was found
        self.calibration_source = calibration_source or ("given" if camera is not None else
                                                         f"nominal pinhole (no calibration in datasets.yaml, no {CALIBRATION_ZIP})")

    def ground_truth(self) -> Trajectory | None:
        """The GT CSV's poses, ``T_world_body @ T_body_cam`` when ``T_body_cam`` is set."""
        if self.gt_csv is None:
            return None
        if not self.gt_csv.is_file():
            raise HarnessError(f"{self.gt_csv}: ground-truth CSV not found")
        traj = read_pose_csv(self.gt_csv)
        if self.T_body_cam is None or len(traj) == 0:
            return traj
        return Trajectory.from_matrices(traj.t_ns, traj.matrices() @ self.T_body_cam)

    def frames(self, max_frames: int | None = None) -> Iterator[Frame]:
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
            check_gt_overlap(gt, t0, t1, self.gt_csv)
