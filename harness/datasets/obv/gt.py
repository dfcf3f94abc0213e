"""An OdomBeyondVision sequence's ground truth: the poses of a GT topic, the separate GT bag of the
handheld sequences, and what frame the poses are of.

**Ground-truth frame.** OBV's ``/aft_mapped_to_init`` is the LiDAR-odometry (A-LOAM) pose of the
LiDAR-mapping body frame, *not* the thermal camera. Unless ``T_body_cam`` (camera in that body frame)
is configured, the readers return ``T_world_body`` as is. Sim(3)/SE(3) alignment in evo absorbs the
different world frame, but not the body-to-camera lever arm and rotation, so ATE values carry that
offset. Synthetic bags store the camera pose directly (``T_body_cam`` = identity).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.core.sequence import Trajectory
from harness.datasets import rosbag as rb
from harness.datasets.locate import bag_index


def gt_frame_name(topic: str | None, T_body_cam) -> str:
    """What the GT poses are poses of, as ``harness info`` says it. The UGV's ``/odom`` is wheel
    odometry (the dataset's README), not ground truth."""
    if topic == "/odom":
        return "wheel_odometry (UGV /odom: not ground truth)"
    return "camera" if T_body_cam is not None else "lidar_odometry_body"


def read_gt_bag(bag: Path, topic: str, use_header: bool = True) -> Trajectory | None:
    """The poses of ``topic`` (Odometry or PoseStamped) in ``bag``, time-sorted; None when it has none.

    Raises :class:`HarnessError` naming the bag and its topics when ``topic`` is not in it.
    """
    t, pos, quat = [], [], []
    with rb.open_bag(bag) as reader:
        conns = rb.connections_for(reader, bag, topic)
        for _c, bt, msg in rb.iter_messages(reader, bag, conns):
            p, q = rb.pose_of(msg)
            t.append(rb.message_time(msg, bt, use_header))
            pos.append(p)
            quat.append(q)
    if not t:
        return None
    order = np.argsort(np.asarray(t), kind="stable")
    return Trajectory(np.asarray(t)[order], np.asarray(pos)[order], np.asarray(quat)[order])


def apply_body_cam(traj: Trajectory, T_body_cam: np.ndarray | None) -> Trajectory:
    """``traj`` (``T_world_body``) as poses of the camera, ``T_world_body @ T_body_cam``; as is without ``T_body_cam``."""
    if T_body_cam is None or len(traj) == 0:
        return traj
    return Trajectory.from_matrices(traj.t_ns, traj.matrices() @ np.asarray(T_body_cam, dtype=np.float64))


def find_gt_bag(rel: str | None, loc: Path, root: Path) -> tuple[Path | None, list[str]]:
    """A sequence's separate GT bag (``gt/gt_<N>.bag``; OBV handheld), and the places looked.

    Looked for beside the sensor bag (or extracted folder), one folder up (``Rosbags/Handheld/gt/``
    next to ``Rosbags/Handheld/<platform>/``), under the dataset root, and by file name anywhere
    under the root.
    """
    if not rel:
        return None, []
    here = loc.parent
    cands = [here / rel, here.parent / rel, root / rel]
    looked = []
    for c in cands:
        if str(c) not in looked:
            looked.append(str(c))
        if c.is_file():
            return c, looked
    hits = bag_index(root).get(Path(rel).name, []) if root.is_dir() else []
    looked.append(f"{Path(rel).name} anywhere under {root}")
    return (hits[0] if hits else None), looked
