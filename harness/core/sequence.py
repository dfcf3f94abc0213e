"""The contract every dataset reader yields: plain dataclasses, no file formats.

Conventions (all readers and the synthetic world follow them):

* Time is integer nanoseconds (``t_ns``) on the camera clock. IMU samples are converted to the
  camera clock by the reader (``t_cam = t_imu - imu_time_offset_ns``) so stages never shift time.
* Poses are ``T_world_cam``: they map a point from the camera frame into the world frame. The
  camera frame is OpenCV's (x right, y down, z forward). Quaternions are **wxyz** (as evo).
  Positions are metres.
* Depth is z-depth along the optical axis in metres, ``float32``, ``0`` where invalid.
* Images are ``[H, W]`` ``uint8`` (8-bit) or ``uint16`` (14/16-bit raw counts), never tone-mapped
  by the reader; ``bit_depth`` says how many bits carry signal.
* IMU ``gyro`` is rad/s and ``accel`` m/s^2 (specific force, gravity included), in the IMU frame;
  ``T_imu_cam`` maps camera-frame points into the IMU frame.
"""

from __future__ import annotations

import abc
import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

import numpy as np



# cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS (3), 50 steps, to 1e-10 in normalised coordinates
_UNDISTORT_CRITERIA = (3, 50, 1e-10)

@dataclass(frozen=True)
class CameraModel:
    """Pinhole camera with OpenCV radial-tangential distortion ``(k1, k2, p1, p2, k3)``."""

    width: int
    height: int
    K: np.ndarray  # [3, 3] float64
    dist: np.ndarray = field(default_factory=lambda: np.zeros(5))  # [5] k1 k2 p1 p2 k3

    def __post_init__(self) -> None:
        K = np.asarray(self.K, dtype=np.float64)
        d = np.asarray(self.dist, dtype=np.float64).reshape(-1)
        if K.shape != (3, 3):
            raise ValueError(f"K must be 3x3, got shape {K.shape}")
        if d.size not in (4, 5, 8, 12, 14):
            raise ValueError(f"distortion must have 4, 5, 8, 12 or 14 coefficients, got {d.size}")
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "dist", d)

    @property
    def fx(self) -> float:
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        return float(self.K[1, 1])

    @property
    def cx(self) -> float:
        return float(self.K[0, 2])

    @property
    def cy(self) -> float:
        return float(self.K[1, 2])

    @property
    def is_distorted(self) -> bool:
        return bool(np.any(self.dist != 0))

    def undistort_points(self, pts: np.ndarray) -> np.ndarray:
        """Pixel points ``[N, 2]`` -> undistorted pixel points ``[N, 2]`` (same K, no distortion).

        The inversion iterates until it is exact (OpenCV's default five fixed-point steps leave a
        radial error of a fraction of a pixel in the corners of a strongly barrel-distorted image: a bias
        every estimator downstream reads as geometry)."""
        pts = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
        if not self.is_distorted or len(pts) == 0:
            return pts.copy()
        import cv2

        out = cv2.undistortPoints(pts.reshape(-1, 1, 2), self.K, self.dist, R=None, P=self.K,
                                  criteria=_UNDISTORT_CRITERIA)
        return out.reshape(-1, 2)


@dataclass(frozen=True)
class StereoExtrinsics:
    """Right camera relative to the left: ``X_right = R @ X_left + t`` (metres)."""

    R: np.ndarray  # [3, 3]
    t: np.ndarray  # [3]
    right_camera: CameraModel | None = None

    @property
    def baseline(self) -> float:
        return float(np.linalg.norm(self.t))


@dataclass(frozen=True)
class ImuBatch:
    """IMU samples on the camera clock: ``t_ns [N]``, ``gyro [N, 3]`` rad/s, ``accel [N, 3]`` m/s^2."""

    t_ns: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray

    def __len__(self) -> int:
        return int(len(self.t_ns))

    @staticmethod
    def empty() -> "ImuBatch":
        return ImuBatch(np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3)))


@dataclass(frozen=True)
class ImuNoise:
    """Continuous-time IMU noise, as Kalibr's ``imu.yaml`` gives it: white-noise densities and bias
    random walks, per sqrt(Hz) (``rad/s/sqrt(Hz)``, ``m/s^2/sqrt(Hz)``; random walks one time unit
    higher). A visual-inertial estimator weighs its IMU factors with them."""

    gyro_noise_density: float = 0.001
    accel_noise_density: float = 0.01
    gyro_random_walk: float = 1e-4
    accel_random_walk: float = 1e-3
    source: str = "default"
    """Where the values come from (a dataset's calibration, the simulator), for messages."""


@dataclass(frozen=True)
class Pose:
    """``T_world_cam`` at ``t_ns``: position ``[3]`` metres, orientation quaternion ``[4]`` wxyz."""

    t_ns: int
    position: np.ndarray
    quat_wxyz: np.ndarray

    def matrix(self) -> np.ndarray:
        """The 4x4 homogeneous ``T_world_cam``."""
        from scipy.spatial.transform import Rotation

        w, x, y, z = np.asarray(self.quat_wxyz, dtype=np.float64)
        T = np.eye(4)
        T[:3, :3] = Rotation.from_quat([x, y, z, w]).as_matrix()
        T[:3, 3] = self.position
        return T


@dataclass
class Frame:
    """One camera instant as a reader yields it."""

    index: int
    t_ns: int
    image: np.ndarray  # [H, W] uint8 or uint16, raw (not tone-mapped)
    bit_depth: int = 16
    right: np.ndarray | None = None  # right stereo image, same kind as ``image``
    imu: ImuBatch | None = None  # samples with t in (previous frame t, this frame t]
    gt_pose: Pose | None = None  # T_world_cam at this frame's time, when known
    gt_depth: np.ndarray | None = None  # [H, W] float32 metres, 0 = invalid
    clean: np.ndarray | None = None  # synthetic only: the noise-free frame of the same instant
    clean_right: np.ndarray | None = None


@dataclass
class Trajectory:
    """A stamped trajectory of ``T_world_cam``: ``t_ns [N]``, ``positions [N, 3]``, ``quats_wxyz [N, 4]``."""

    t_ns: np.ndarray
    positions: np.ndarray
    quats_wxyz: np.ndarray

    def __post_init__(self) -> None:
        self.t_ns = np.asarray(self.t_ns, dtype=np.int64).reshape(-1)
        self.positions = np.asarray(self.positions, dtype=np.float64).reshape(-1, 3)
        self.quats_wxyz = np.asarray(self.quats_wxyz, dtype=np.float64).reshape(-1, 4)
        n = len(self.t_ns)
        if len(self.positions) != n or len(self.quats_wxyz) != n:
            raise ValueError(
                f"trajectory arrays disagree: {n} stamps, {len(self.positions)} positions, "
                f"{len(self.quats_wxyz)} quaternions"
            )

    def __len__(self) -> int:
        return int(len(self.t_ns))

    @property
    def length_m(self) -> float:
        """Path length in metres."""
        if len(self) < 2:
            return 0.0
        return float(np.linalg.norm(np.diff(self.positions, axis=0), axis=1).sum())

    @staticmethod
    def from_poses(poses: list[Pose]) -> "Trajectory":
        return Trajectory(
            np.array([p.t_ns for p in poses], dtype=np.int64),
            np.array([p.position for p in poses], dtype=np.float64).reshape(-1, 3),
            np.array([p.quat_wxyz for p in poses], dtype=np.float64).reshape(-1, 4),
        )

    @staticmethod
    def from_matrices(t_ns: np.ndarray, T: np.ndarray) -> "Trajectory":
        """From ``[N, 4, 4]`` (or ``[N, 3, 4]``) ``T_world_cam`` matrices."""
        from scipy.spatial.transform import Rotation

        T = np.asarray(T, dtype=np.float64)
        xyzw = Rotation.from_matrix(T[:, :3, :3]).as_quat()
        return Trajectory(t_ns, T[:, :3, 3], xyzw[:, [3, 0, 1, 2]])

    def matrices(self) -> np.ndarray:
        """``[N, 4, 4]`` ``T_world_cam``."""
        from scipy.spatial.transform import Rotation

        T = np.tile(np.eye(4), (len(self), 1, 1))
        if len(self):
            T[:, :3, :3] = Rotation.from_quat(self.quats_wxyz[:, [1, 2, 3, 0]]).as_matrix()
            T[:, :3, 3] = self.positions
        return T

    def between(self, t0_ns: int, t1_ns: int) -> "Trajectory":
        """The poses with ``t0_ns <= t <= t1_ns`` (e.g. the part of a sequence a run processed)."""
        keep = (self.t_ns >= int(t0_ns)) & (self.t_ns <= int(t1_ns))
        return Trajectory(self.t_ns[keep], self.positions[keep], self.quats_wxyz[keep])

    def pose_at(self, i: int) -> Pose:
        return Pose(int(self.t_ns[i]), self.positions[i].copy(), self.quats_wxyz[i].copy())

    def to_evo(self):
        """An ``evo.core.trajectory.PoseTrajectory3D`` (timestamps in seconds)."""
        from evo.core.trajectory import PoseTrajectory3D

        return PoseTrajectory3D(
            positions_xyz=self.positions.copy(),
            orientations_quat_wxyz=self.quats_wxyz.copy(),
            timestamps=self.t_ns.astype(np.float64) * 1e-9,
        )

    def write_tum(self, path: str | Path) -> None:
        """TUM format: ``t x y z qx qy qz qw`` with t in seconds."""
        path = Path(path)
        rows = np.column_stack(
            [self.t_ns.astype(np.float64) * 1e-9, self.positions, self.quats_wxyz[:, [1, 2, 3, 0]]]
        )
        from tidy.fileio import atomic_write

        atomic_write(path, lambda tmp: np.savetxt(tmp, rows, fmt="%.9f", header="t x y z qx qy qz qw", comments="# "))

    @staticmethod
    def read_tum(path: str | Path) -> "Trajectory":
        data = np.loadtxt(path, comments="#", ndmin=2)
        if data.shape[1] != 8:
            raise ValueError(f"{path}: a TUM file has 8 columns, found {data.shape[1]}")
        t_ns = np.round(data[:, 0] * 1e9).astype(np.int64)
        return Trajectory(t_ns, data[:, 1:4], data[:, [7, 4, 5, 6]])


@dataclass
class SequenceInfo:
    """Summary of a sequence, as ``harness info`` prints it."""

    name: str
    dataset: str
    frames: int | None
    width: int
    height: int
    bit_depth: int
    duration_s: float | None
    gt_poses: int
    gt_length_m: float | None
    imu_rate_hz: float | None
    has_depth: bool
    has_stereo: bool
    source: str
    gt_missing: str | None = None
    """Why there is no ground truth (``Sequence.gt_missing_reason``), when there is none."""

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


#: Why a sequence has no ground truth when its reader gives no reason of its own.
NO_GT_REASON = "the reader has no ground truth"


class Sequence(abc.ABC):
    """A thermal sequence: calibration plus a re-iterable, streaming iterator of :class:`Frame`.

    ``frames()`` may be called several times; each call streams from the start and holds at most a
    few frames in memory.
    """

    name: str
    dataset: str
    camera: CameraModel
    stereo: StereoExtrinsics | None = None
    T_imu_cam: np.ndarray | None = None  # [4, 4]
    imu_noise: ImuNoise | None = None
    """The IMU's noise densities when the dataset states them (``None``: the estimator's defaults)."""
    bit_depth: int = 16
    has_imu: bool = False
    has_depth: bool = False
    source: str = ""  # the file or folder it reads, for messages
    n_frames: int | None = None
    """How many frames :meth:`frames` yields, when the reader knows it without reading them;
    ``None`` for a stream whose length is unknown. Readers set it; ``len()`` gives it."""
    gt_missing_reason: str | None = None
    """Why :meth:`ground_truth` is ``None`` (e.g. "no /aft_mapped_to_init topic in X.bag and no
    gt/gt_44.bag beside it"), so that ``harness list``/``info`` and a run that needs GT can say
    so; readers set it. ``None`` while GT exists, or when the reader cannot tell: callers then say
    :data:`NO_GT_REASON`."""

    @abc.abstractmethod
    def frames(self, max_frames: int | None = None) -> Iterator[Frame]:
        """Stream frames in time order."""

    @abc.abstractmethod
    def ground_truth(self) -> Trajectory | None:
        """The whole ground-truth trajectory (``T_world_cam``), or ``None`` when unknown."""

    def __len__(self) -> int:
        """:attr:`n_frames`; a TypeError for a stream whose length is unknown."""
        if self.n_frames is None:
            raise TypeError(f"{type(self).__name__} does not know its length without reading")
        return self.n_frames

    def info(self) -> SequenceInfo:
        """Summary for ``harness info``; readers may override with a cheaper version."""
        n = 0
        t0 = t1 = None
        imu_n = 0
        imu_t0 = imu_t1 = None
        depth = False
        for fr in self.frames():
            n += 1
            t0 = fr.t_ns if t0 is None else t0
            t1 = fr.t_ns
            depth = depth or fr.gt_depth is not None
            if fr.imu is not None and len(fr.imu):
                imu_n += len(fr.imu)
                imu_t0 = int(fr.imu.t_ns[0]) if imu_t0 is None else imu_t0
                imu_t1 = int(fr.imu.t_ns[-1])
        gt = self.ground_truth()
        imu_rate = None
        if imu_n > 1 and imu_t1 != imu_t0:
            imu_rate = (imu_n - 1) / ((imu_t1 - imu_t0) * 1e-9)
        return SequenceInfo(
            name=self.name,
            dataset=self.dataset,
            frames=n,
            width=self.camera.width,
            height=self.camera.height,
            bit_depth=self.bit_depth,
            duration_s=None if t0 is None else (t1 - t0) * 1e-9,
            gt_poses=0 if gt is None else len(gt),
            gt_length_m=None if gt is None else gt.length_m,
            imu_rate_hz=imu_rate,
            has_depth=depth,
            has_stereo=self.stereo is not None,
            source=str(self.source),
            gt_missing=None if gt is not None else (self.gt_missing_reason or NO_GT_REASON),
        )
