"""The ground truth's gravity from the IMU, and the 4-DoF ATE that levels a tilted ground truth first.

The motion is closed form, written here independently of the simulator: the IMU moves on a
circle (radius 3 m, one lap in 20 s, a vertical bob) yawing with the path and rolling a little,
so its specific force ``R_wi^T (a - g)`` is exact; a seeded white noise (0.14 m/s^2 per sample at
200 Hz) and a constant bias (about 0.03 m/s^2 per axis) sit on top. The camera hangs off it by the
simulated rig's extrinsic (an axis permutation and a 12 cm lever arm). The estimate is the
ground truth in its own z-up world (another yaw and origin) with a smooth error, so its 4-DoF ATE
in the z-up world is known: the same ATE is what a y-down, a 20-degree-tilted or an NED copy of
the ground truth must give once levelled, and none of them gives it unlevelled.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from harness.core.sequence import ImuBatch, Trajectory
from harness.eval.alignment import align_position_yaw, apply_to_poses, rot_z
from harness.eval.gravity import GravityEstimate, concat_imu, estimate_gravity
from harness.eval.trajectory import evaluate_trajectory

T0_NS = 1_000_000_000
RADIUS, LAP_S, DURATION_S = 3.0, 20.0, 20.0
G_W = np.array([0.0, 0.0, -9.81])
# camera -> IMU of the simulated OdomBeyondVision-like rig (harness.datasets.synthetic.imu_sim.T_IMU_CAM)
T_IMU_CAM = np.array([[-1.0, 0.0, 0.0, 0.02803435], [0.0, 0.0, -1.0, -0.06177305],
                      [0.0, -1.0, 0.0, -0.09881003], [0.0, 0.0, 0.0, 1.0]])  # fmt: skip
# worlds the same ground truth may be given in: x' = M x + c (z-up -> ...)
Y_DOWN = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # +z -> -y: a camera-style world
TILT_20 = Rotation.from_rotvec(np.radians(20.0) * np.array([1.0, 2.0, 0.0]) / math.sqrt(5.0)).as_matrix()
NED_LIKE = np.diag([1.0, -1.0, -1.0])  # z down
OFFSET = np.array([0.4, -1.2, 2.0])


def _imu_motion(t: np.ndarray):
    """The IMU's closed-form motion at ``t`` [N] s: position [N, 3], acceleration [N, 3],
    ``R_world_imu`` [N, 3, 3], angular velocity in the IMU frame [N, 3]."""
    w = 2 * np.pi / LAP_S
    th = w * t
    p = np.column_stack([RADIUS * np.cos(th), RADIUS * np.sin(th), 1.4 + 0.05 * np.sin(2 * th)])
    a = np.column_stack([-RADIUS * w**2 * np.cos(th), -RADIUS * w**2 * np.sin(th), -0.2 * w**2 * np.sin(2 * th)])
    roll, droll = 0.1 * np.sin(3 * th), 0.3 * w * np.cos(3 * th)
    yaw = th + np.pi / 2
    R = Rotation.from_euler("ZX", np.column_stack([yaw, roll])).as_matrix()  # Rz(yaw) Rx(roll)
    # omega_body = Rx(roll)^T (0, 0, yaw') + (roll', 0, 0)
    omega = np.column_stack([droll, w * np.sin(roll), w * np.cos(roll)])
    return p, a, R, omega


def make_rig() -> tuple[Trajectory, ImuBatch, Trajectory]:
    """Ground truth (camera, z-up, 30 Hz), the IMU (200 Hz, noisy) and the estimate."""
    t_gt = np.arange(0.0, DURATION_S, 1 / 30)
    p, _, R, _ = _imu_motion(t_gt)
    T_wi = np.tile(np.eye(4), (len(t_gt), 1, 1))
    T_wi[:, :3, :3], T_wi[:, :3, 3] = R, p
    T_wc = T_wi @ T_IMU_CAM
    t_ns = T0_NS + np.round(t_gt * 1e9).astype(np.int64)
    gt = Trajectory.from_matrices(t_ns, T_wc)

    t_imu = np.arange(0.0, DURATION_S, 1 / 200)
    _, a, R_i, omega = _imu_motion(t_imu)
    rng = np.random.default_rng(7)
    accel = np.einsum("nji,nj->ni", R_i, a - G_W) + 0.03 * np.array([1.0, -0.6, 0.8])
    accel += 0.01 * math.sqrt(200.0) * rng.standard_normal(accel.shape)
    gyro = omega + 0.001 * math.sqrt(200.0) * rng.standard_normal(omega.shape)
    imu = ImuBatch(T0_NS + np.round(t_imu * 1e9).astype(np.int64), gyro, accel)

    drift = np.column_stack([0.04 * np.sin(0.7 * t_gt), 0.03 * t_gt / DURATION_S, 0.02 * np.cos(0.5 * t_gt)])
    E = T_wc.copy()
    E[:, :3, 3] += drift
    est = Trajectory.from_matrices(t_ns, apply_to_poses(E, rot_z(0.7), np.array([3.0, -1.0, 0.5])))
    return gt, imu, est


@pytest.fixture(scope="module")
def rig():
    return make_rig()


def _in_world(gt: Trajectory, M: np.ndarray, c: np.ndarray = OFFSET) -> Trajectory:
    """``gt`` given in the world ``x' = M x + c`` (positions and orientations)."""
    return Trajectory.from_matrices(gt.t_ns, apply_to_poses(gt.matrices(), M, c))


def _ate_by_hand(gt: Trajectory, est: Trajectory) -> float:
    R, t = align_position_yaw(est.positions, gt.positions)
    return float(np.sqrt(np.mean(np.sum((est.positions @ R.T + t - gt.positions) ** 2, axis=1))))


def test_z_up_ground_truth_reads_z_up_and_its_4dof_ate_is_unchanged(rig):
    gt, imu, est = rig
    g = estimate_gravity(gt, T_IMU_CAM, imu)
    assert g.ok and g.reason == "" and g.n_samples > 3800, g
    assert g.tilt_deg < 0.1, g  # z-up; an accelerometer bias b could tilt it by up to |b| / 9.81 rad
    assert abs(g.magnitude - 9.81) < 0.05, g  # |g| of the simulated world, to the IMU's noise and bias
    m = evaluate_trajectory(gt, est, align="4dof", gravity=g)
    stated = evaluate_trajectory(gt, est, align="4dof", gravity=GravityEstimate.stated())
    assert not m.failed and m.gt_gravity_tilt_deg == pytest.approx(g.tilt_deg), m
    assert m.ate_rmse == stated.ate_rmse  # below the threshold: not rotated, to the last digit
    assert m.ate_rmse == pytest.approx(_ate_by_hand(gt, est), rel=1e-9)
    assert m.ate_rmse == pytest.approx(0.0326, abs=0.0005), m  # pinned on the seeded rig


@pytest.mark.parametrize("M, tilt", [(Y_DOWN, 90.0), (TILT_20, 20.0), (NED_LIKE, 180.0)],
                         ids=["y_down", "tilted_20deg", "ned_like"])
def test_tilted_ground_truth_is_levelled_before_the_4dof_ate(rig, M, tilt):
    gt, imu, est = rig
    base = evaluate_trajectory(gt, est, align="4dof", gravity=GravityEstimate.stated())
    gt_w = _in_world(gt, M)
    g = estimate_gravity(gt_w, T_IMU_CAM, imu)
    assert g.ok and abs(g.tilt_deg - tilt) < 0.1, g  # the rotation put in
    m = evaluate_trajectory(gt_w, est, align="4dof", gravity=g)
    assert not m.failed and m.gt_gravity_tilt_deg == pytest.approx(g.tilt_deg), m
    assert m.ate_rmse == pytest.approx(base.ate_rmse, rel=0.01), (m, base)  # levelled: the z-up world's ATE again
    assert m.ate_unaligned_rmse == pytest.approx(base.ate_unaligned_rmse, rel=0.05, abs=0.01), (m, base)
    # without the levelling the same ground truth gives a meaningless 4-DoF ATE
    raw = evaluate_trajectory(gt_w, est, align="4dof", gravity=g, level_above_deg=360.0)
    assert raw.ate_rmse > 10 * base.ate_rmse, raw  # metres against centimetres
    # the transform the table used, back in the ground truth's own world, reproduces its ATE
    p = est.positions @ m.T_align[:3, :3].T + m.T_align[:3, 3]
    assert np.sqrt(np.mean(np.sum((p - gt_w.positions) ** 2, axis=1))) == pytest.approx(m.ate_rmse, rel=1e-9)


def test_se3_ate_is_evos(rig):
    from evo.core import metrics, sync

    gt, imu, est = rig
    for M in (np.eye(3), TILT_20):
        gt_w = _in_world(gt, M)
        m = evaluate_trajectory(gt_w, est, align="4dof", gravity=estimate_gravity(gt_w, T_IMU_CAM, imu))
        ref, e = sync.associate_trajectories(gt_w.to_evo(), est.to_evo(), max_diff=0.01)
        e.align(ref, correct_scale=False)
        ape = metrics.APE(metrics.PoseRelation.translation_part)
        ape.process_data((ref, e))
        assert m.ate_se3_rmse == pytest.approx(ape.get_statistic(metrics.StatisticsType.rmse), rel=1e-12)
        assert m.ate_se3_rmse == pytest.approx(0.0321, abs=0.0005), m  # pinned; SE(3) fits more than 4-DoF
    assert math.isnan(evaluate_trajectory(gt, est, align="sim3").ate_se3_rmse)  # only beside a 4-DoF ATE


def _refused(gt, est, g) -> str:
    m = evaluate_trajectory(gt, est, align="4dof", gravity=g)
    assert m.failed and m.label() == "Fail" and math.isnan(m.ate_rmse) and "\n" not in m.reason, m
    assert m.reason.startswith("4-DoF ATE refused"), m.reason
    return m.reason


def test_gravity_that_cannot_be_told_refuses_the_4dof_ate(rig):
    gt, imu, est = rig
    assert "no IMU given" in _refused(gt, est, None)
    assert "no IMU samples" in _refused(gt, est, estimate_gravity(gt, T_IMU_CAM, ImuBatch.empty()))
    few = ImuBatch(imu.t_ns[1000:1005], imu.gyro[1000:1005], imu.accel[1000:1005])
    assert "5 IMU samples" in _refused(gt, est, estimate_gravity(gt, T_IMU_CAM, few))
    assert "no camera-IMU extrinsic" in _refused(gt, est, estimate_gravity(gt, None, imu))
    # an extrinsic 90 degrees off: the mean specific force of a yawing rig shrinks
    wrong = T_IMU_CAM.copy()
    wrong[:3, :3] = wrong[:3, :3] @ Rotation.from_euler("x", 90, degrees=True).as_matrix()
    g = estimate_gravity(gt, wrong, imu)
    assert not g.ok and g.magnitude < 1.0, g
    assert "|g| = 0.39 m/s^2" in _refused(gt, est, g)
    # an accelerometer in units of g
    g = estimate_gravity(gt, T_IMU_CAM, ImuBatch(imu.t_ns, imu.gyro, imu.accel / 9.81))
    assert "|g| = 1.00 m/s^2" in _refused(gt, est, g) and "more than 10 %" in g.reason
    # a ground truth without orientation (every pose the same rotation) while the gyro turns
    flat = Trajectory(gt.t_ns, gt.positions, np.tile([1.0, 0.0, 0.0, 0.0], (len(gt), 1)))
    assert "no orientation" in _refused(flat, est, estimate_gravity(flat, T_IMU_CAM, imu))
    # the other alignments need no gravity
    assert not evaluate_trajectory(gt, est, align="se3").failed


def test_concat_imu_orders_and_drops_repeated_stamps(rig):
    _, imu, _ = rig
    a = ImuBatch(imu.t_ns[:10], imu.gyro[:10], imu.accel[:10])
    b = ImuBatch(imu.t_ns[9:20], imu.gyro[9:20], imu.accel[9:20])
    c = concat_imu([a, None, ImuBatch.empty(), b])
    assert len(c) == 20 and np.array_equal(c.t_ns, imu.t_ns[:20]) and np.array_equal(c.accel, imu.accel[:20])
    assert len(concat_imu([])) == 0


def test_levelling_takes_up_onto_z():
    for g in ([0.0, 9.81, 0.0], [0.0, 0.0, 9.81], [1.0, -2.0, -9.0], [0.0, 0.0, -9.81]):
        est = GravityEstimate(g_world=np.array(g))
        R = est.levelling()
        assert np.allclose(R @ R.T, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
        assert np.allclose(R @ est.up, [0.0, 0.0, 1.0])
    assert GravityEstimate.stated().tilt_deg == 0.0 and np.allclose(GravityEstimate.stated().levelling(), np.eye(3))


def test_sinks_draw_the_estimate_with_the_tables_transform(rig):
    from harness.sinks.report import aligned, aligned_paths

    gt, imu, est = rig
    gt_w = _in_world(gt, Y_DOWN)
    m = evaluate_trajectory(gt_w, est, align="4dof", gravity=estimate_gravity(gt_w, T_IMU_CAM, imu))
    result = SimpleNamespace(ground_truth=gt_w, variants={
        "vio": SimpleNamespace(artifacts={"trajectory": est, "alignment": m.T_align}, metrics=m.as_dict()),
        "old": SimpleNamespace(artifacts={"trajectory": est}, metrics={})})  # fmt: skip
    paths = aligned_paths(result)
    rms = lambda p: float(np.sqrt(np.mean(np.sum((p - gt_w.positions) ** 2, axis=1))))  # noqa: E731
    assert rms(paths["vio"]) == pytest.approx(m.ate_rmse, rel=1e-9)  # what the table says
    np.testing.assert_allclose(paths["old"], aligned(gt_w, est))  # no transform recorded: Sim(3) as before
    assert "T_align" not in m.as_dict()
    for how in ("sim3", "se3"):  # evo's Umeyama, recorded as [s R | t]
        u = evaluate_trajectory(gt_w, est, align=how)
        assert rms(aligned(gt_w, est, T_align=u.T_align)) == pytest.approx(u.ate_rmse, rel=1e-9), how


class _Replay:
    """An estimator that replays a known trajectory (the stage's evaluation is what is tested)."""

    def __init__(self, est: Trajectory) -> None:
        self.est, self.seen = est, 0

    def step(self, tf, imu):
        self.seen += 1
        return None

    def result(self):
        return SimpleNamespace(trajectory=self.est, lost_frames=[], init_frame=0, warnings={}, summary=lambda: {})


def _stage_summary(gt: Trajectory, imu: ImuBatch | None, est: Trajectory, **seq_attrs):
    """What the ``odometry`` stage (align 4dof) reports after streaming ``gt``'s frames with ``imu``."""
    from harness.core.run_types import FrameData
    from harness.core.sequence import Frame
    from harness.core.tracks import TrackFrame
    from harness.stages.base import StageContext
    from harness.stages.odometry_stage import OdometryStage, OdometryStageConfig

    class ReplayStage(OdometryStage):
        def _make_estimator(self, config, ctx):
            return _Replay(est)

    seq = SimpleNamespace(name="circle", T_imu_cam=T_IMU_CAM, has_imu=imu is not None, **seq_attrs)
    st = ReplayStage(OdometryStageConfig(align="4dof"), StageContext(seq, "v", 0, 0, ground_truth=gt))
    img = np.zeros((4, 4), np.uint8)
    prev = gt.t_ns[0] - 33_333_333
    for i, t in enumerate(gt.t_ns):
        batch = None
        if imu is not None:
            k = (imu.t_ns > prev) & (imu.t_ns <= t)
            batch = ImuBatch(imu.t_ns[k], imu.gyro[k], imu.accel[k])
        no_tracks = TrackFrame(t_ns=int(t), ids=np.zeros(0, np.int64), pts=np.zeros((0, 2)), pts_undist=np.zeros((0, 2)),
                               status=np.zeros(0, np.int8), track_len=np.zeros(0, np.int32))  # the replay reads none
        st.process(FrameData(frame=Frame(index=i, t_ns=int(t), image=img, imu=batch), input8=img, image8=img,
                             outputs={"klt": no_tracks}))  # fmt: skip
        prev = t
    return st.summary(), st.artifacts()


def test_the_stage_checks_gravity_from_the_streamed_imu(rig):
    gt, imu, est = rig
    base = evaluate_trajectory(gt, est, align="4dof", gravity=GravityEstimate.stated())
    gt_w = _in_world(gt, Y_DOWN)
    s, arts = _stage_summary(gt_w, imu, est, gt_frame="camera")
    assert s["evaluated"] and not s["failed"], s
    assert abs(s["gt_gravity_tilt_deg"] - 90.0) < 0.1 and s["ate_rmse"] == pytest.approx(base.ate_rmse, rel=0.01), s
    assert s["ate_se3_rmse"] == pytest.approx(base.ate_se3_rmse, rel=1e-9), s
    p = est.positions @ arts["alignment"][:3, :3].T + arts["alignment"][:3, 3]  # the sinks' transform
    assert np.sqrt(np.mean(np.sum((p - gt_w.positions) ** 2, axis=1))) == pytest.approx(s["ate_rmse"], rel=1e-9)
    # body poses (a LiDAR odometry's) carry no orientation of the camera, so none of the IMU
    s, arts = _stage_summary(gt_w, imu, est, gt_frame="lidar_odometry_body")
    assert s["failed"] and "poses of the lidar_odometry_body" in s["reason"] and "alignment" not in arts, s
    s, _ = _stage_summary(gt_w, None, est)
    assert s["failed"] and s["reason"].endswith("the sequence has no IMU"), s
