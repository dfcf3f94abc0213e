"""Fake stage output for the recording-sink tests: known tracks, a known Sim(3)-distorted estimate.

``fake_frames(n, variants)`` returns what the runner would hand a sink, without rendering or
tracking: per frame a :class:`Frame` on an analytic circle (ground truth) and per variant a
:class:`FrameData` whose ``klt`` output follows a fixed pattern and whose ``odometry`` output is
the ground truth mapped by the inverse of :data:`SIM3` (so aligning it back recovers the ground
truth exactly). Pattern per frame ``i``:

* ids 0, 1 stay put (static), ids 2, 3, 4 move 1 px right per frame: PERSISTENT from frame 1;
* one NEW feature (id ``100 + i``, track length 1) and one OUTLIER (id ``200 + i``).

So frame 0 has 6 new + 1 outlier, later frames 5 persistent + 1 new + 1 outlier: 6 live features
a frame; the static ratio is nan while no track is 5 frames long (frames 0-3), then 2/5.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Iterator

import numpy as np
from scipy.spatial.transform import Rotation

from harness.core.sequence import CameraModel, Frame, Sequence, Trajectory
from harness.core.run_types import FrameData, RunContext
from harness.core.tracks import NEW, OUTLIER, PERSISTENT, TrackFrame
from harness.eval.depth import DepthMetrics
from harness.stages.depth_stage import DepthFrame
from harness.stages.odometry_stage import PoseFrame

W, H = 96, 64
K = np.array([[80.0, 0.0, W / 2], [0.0, 80.0, H / 2], [0.0, 0.0, 1.0]])
T0_NS = 1_000_000_000
DT_NS = 33_333_333
# The estimate's arbitrary frame: est = SIM3^-1(gt) with gt = s R est + t.
SIM3 = (2.5, Rotation.from_euler("zyx", [30.0, -10.0, 5.0], degrees=True).as_matrix(), np.array([1.0, -2.0, 0.5]))
INIT_FRAME = 2  # odometry output is None before this frame


class FakeSequence(Sequence):
    name = "fake"
    dataset = "fake"
    source = "fake:circle"

    def __init__(self, n: int = 10) -> None:
        self.n = self.n_frames = n
        self.camera = CameraModel(W, H, K)

    def ground_truth(self) -> Trajectory:
        i = np.arange(self.n)
        a = 0.2 * i
        pos = np.column_stack([np.cos(a), np.sin(a), 0.05 * i])
        quat_xyzw = Rotation.from_euler("z", a[:, None] + np.pi / 2).as_quat()
        return Trajectory(T0_NS + i * DT_NS, pos, quat_xyzw[:, [3, 0, 1, 2]])

    def frames(self, max_frames: int | None = None) -> Iterator[Frame]:
        gt = self.ground_truth()
        for i in range(self.n if max_frames is None else min(self.n, max_frames)):
            yield Frame(index=i, t_ns=int(gt.t_ns[i]), image=np.zeros((H, W), np.uint16), gt_pose=gt.pose_at(i))


@lru_cache(maxsize=1)
def corridor(frames: int = 8):
    """The small synthetic sequence of the run-level sink tests, built once per test session
    (building the scene takes seconds; ``frames()`` streams afresh on every call)."""
    from harness.datasets.synthetic.sequence import SyntheticSequence

    return SyntheticSequence(scene="corridor", trajectory="circle", frames=frames, width=160, height=128,
                             noise="indoor_severe")  # fmt: skip


def fake_image(i: int, variant_index: int) -> np.ndarray:
    """A seeded ``[H, W]`` uint8 frame: a gradient plus noise (different per frame and variant)."""
    rng = np.random.default_rng([i, variant_index])
    base = np.add.outer(np.arange(H) * 1.5, np.arange(W) * 1.0)
    return np.clip(base + rng.normal(0, 8 + 4 * variant_index, (H, W)), 0, 255).astype(np.uint8)


def fake_track(i: int, t_ns: int) -> TrackFrame:
    ids = np.array([0, 1, 2, 3, 4, 100 + i, 200 + i], dtype=np.int64)
    pts = np.array([[10, 10], [20, 40], [30 + i, 20], [40 + i, 30], [50 + i, 50], [70, 10 + i], [80, 55]], dtype=np.float64)
    status = np.array([PERSISTENT] * 5 + [NEW, OUTLIER], dtype=np.int8)
    track_len = np.array([i + 1] * 5 + [1, i + 1], dtype=np.int32)
    if i == 0:
        status[:5] = NEW
    return TrackFrame(t_ns=t_ns, ids=ids, pts=pts, pts_undist=pts.copy(), status=status, track_len=track_len,
                      image_size=(W, H))  # fmt: skip


def fake_estimate(gt_T: np.ndarray) -> np.ndarray:
    """``T_world_cam`` of the ground truth expressed in the estimate's frame (inverse of SIM3)."""
    s, R, t = SIM3
    T = np.eye(4)
    T[:3, :3] = R.T @ gt_T[:3, :3]
    T[:3, 3] = R.T @ (gt_T[:3, 3] - t) / s
    return T


def fake_frames(n: int, variants: list[str]) -> list[tuple[Frame, dict[str, FrameData]]]:
    seq = FakeSequence(n)
    out = []
    for fr in seq.frames():
        per = {}
        for k, v in enumerate(variants):
            img = fake_image(fr.index, k)
            odo = fake_estimate(fr.gt_pose.matrix()) if fr.index >= INIT_FRAME else None
            per[v] = FrameData(frame=fr, input8=fake_image(fr.index, 0), image8=img, denoise_ms=1.5 + k,
                               outputs={"klt": fake_track(fr.index, fr.t_ns), "odometry": PoseFrame(odo)})  # fmt: skip
        out.append((fr, per))
    return out


def fake_depth(depth: np.ndarray, abs_rel: float, max_depth: float = 10.0) -> DepthFrame:
    """A ``depth`` stage's output for ``depth`` (``[H, W]`` float32 metres) scored ``abs_rel``."""
    return DepthFrame(depth=depth, is_metric=True, max_depth=max_depth, metrics=DepthMetrics(abs_rel=abs_rel), ms=0.0)


def fake_context(tmp_path, n: int = 10, variants: list[str] | None = None) -> RunContext:
    seq = FakeSequence(n)
    return RunContext(sequence=seq, pipeline="fake", variants=list(variants or ["none", "tidy"]), out_dir=tmp_path,
                      ground_truth=seq.ground_truth())  # fmt: skip


EXPECTED_FEATURES = 6
EXPECTED_STATIC = [np.nan] * 4 + [0.4] * 100  # per frame index
