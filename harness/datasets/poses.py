"""Ground truth at the frames' stamps, for readers whose GT is sampled apart from the images.

:func:`interpolate_pose` gives a trajectory's pose at a frame's stamp; :func:`check_gt_overlap`
tells a GT that misses every frame (another clock, another recording) from one that is just sparse.
"""

from __future__ import annotations

import numpy as np

from harness.core.sequence import Pose, Trajectory
from harness.errors import HarnessError


def interpolate_pose(gt: Trajectory, t_ns: int) -> Pose | None:
    """Pose at ``t_ns`` by linear position and spherical orientation interpolation; None outside."""
    if len(gt) == 0 or t_ns < gt.t_ns[0] or t_ns > gt.t_ns[-1]:
        return None
    j = int(np.searchsorted(gt.t_ns, t_ns, side="left"))
    if gt.t_ns[j] == t_ns or j == 0:
        return gt.pose_at(j)
    i = j - 1
    a = (t_ns - gt.t_ns[i]) / float(gt.t_ns[j] - gt.t_ns[i])
    p = (1 - a) * gt.positions[i] + a * gt.positions[j]
    q0, q1 = gt.quats_wxyz[i], gt.quats_wxyz[j]
    if np.dot(q0, q1) < 0:
        q1 = -q1
    dot = float(np.clip(np.dot(q0, q1), -1.0, 1.0))
    if dot > 0.9995:
        q = (1 - a) * q0 + a * q1
    else:
        th = np.arccos(dot)
        q = (np.sin((1 - a) * th) * q0 + np.sin(a * th) * q1) / np.sin(th)
    return Pose(int(t_ns), p, q / np.linalg.norm(q))


def check_gt_overlap(gt: Trajectory, t_first: int, t_last: int, source) -> None:
    """A :class:`HarnessError` naming ``source`` when ``gt`` and the images ``[t_first, t_last]`` (ns)
    do not overlap in time, so that a GT on another clock is an error, not a run without GT."""
    if len(gt) and (t_last < gt.t_ns[0] or t_first > gt.t_ns[-1]):
        raise HarnessError(
            f"{source}: ground truth [{gt.t_ns[0] * 1e-9:.3f}, {gt.t_ns[-1] * 1e-9:.3f}] s does not overlap "
            f"the images [{t_first * 1e-9:.3f}, {t_last * 1e-9:.3f}] s"
        )
