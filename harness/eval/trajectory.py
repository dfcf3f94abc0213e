"""Trajectory accuracy through ``evo`` as a library: associate by time, align, ATE and RPE.

Definitions (what the numbers in ``metrics.json`` and the Table II-like summary mean):

* **Association**: ``evo.core.sync.associate_trajectories`` with ``max_diff_s`` (seconds).
* **Alignment** (named in ``ate_alignment``): Umeyama on the matched positions, ``sim3`` (rotation,
  translation and scale, the right choice for a monocular estimate), ``se3`` (no scale), ``4dof``
  (position + yaw, :func:`harness.eval.alignment.align_position_yaw`: what a visual-inertial
  estimate leaves unobserved; both worlds z-up) or ``none``. One transform for the whole
  trajectory: an estimate that re-initialised with a new, arbitrary scale is not forgiven.
* **Gravity before 4-DoF**: the 4-DoF alignment needs the ground truth's gravity direction
  (``gravity``, a :class:`harness.eval.gravity.GravityEstimate` from the IMU). When its up is
  tilted from +z by more than ``level_above_deg`` (a y-down camera-style world, NED, a tilted
  LiDAR-odometry start), the ground truth is first rotated about the origin (positions and
  orientations) so that gravity is -z; ``gt_gravity_tilt_deg`` records the tilt. Without a
  gravity that can be told (no IMU, too few samples, an ``|g|`` far from 9.81) the 4-DoF ATE is
  refused: a failed result whose reason says why. ``ate_se3_rmse`` is evo's SE(3) ATE beside it
  (it needs no gravity). ``T_align`` is the transform used, carried back into the ground truth's
  world as given, so a drawing of the aligned estimate shows what the ATE measured.
* **Unaligned ATE** (``ate_unaligned_rmse``): nothing fitted; the estimate's first matched pose is
  put on the ground truth's first position and heading (the 4 DoF no estimator can know at its
  start), as OdomBeyondVision evaluates its baselines. Small only for an estimator that observes
  scale and gravity, on a z-up ground truth (for ``4dof``: the levelled one).
* **Relative error per distance** (``rpe_t_rel_pct``, ``rpe_r_rel_deg_per_m``):
  :func:`harness.eval.relative_error.relative_errors` over 10-50 % of the path, on the aligned
  estimate (so a Sim(3)-aligned one is scaled first).
* **ATE**: ``evo.core.metrics.APE`` on the translation part after alignment, metres
  (``rmse``/``mean``/``median``).
* **RPE**: ``evo.core.metrics.RPE`` after alignment, between matched poses about **1 s** apart:
  ``delta = round(1 s / median matched frame interval)`` frames (at least 1), consecutive pairs.
  ``rpe_trans_rmse`` in metres per that delta, ``rpe_rot_deg`` the RMSE of the rotation angle in
  degrees. ``rpe_delta_frames`` records the delta used.
* **Coverage**: matched estimate poses / ground-truth poses over the whole ground-truth time span
  (so an estimate that starts late or is lost for a while is penalised here, not in ATE).
* **Failure**: no estimate, fewer than ``min_poses`` matched poses, coverage below
  ``min_coverage`` (default 0.3: a front-end that located only a sliver of the sequence, e.g. one
  that initialised in the last frames, must not score a small ATE over those few poses), or a
  degenerate geometry for the alignment (all matched positions identical). A failed result carries ``nan`` numbers and a
  one-line ``reason``; reports show it as ``Fail`` (the paper's Table II).
"""

from __future__ import annotations

import copy
import math
from dataclasses import asdict, dataclass, field
from typing import Any, Sequence

import numpy as np

from harness.core.sequence import Trajectory
from harness.errors import HarnessError
from harness.eval.alignment import align_position_yaw, apply_to_poses, rot_z
from harness.eval.gravity import GravityEstimate
from harness.eval.relative_error import relative_errors

ALIGNMENTS = ("sim3", "se3", "4dof", "none")


@dataclass
class TrajectoryMetrics:
    """Accuracy of one estimated trajectory against ground truth (see the module docstring)."""

    ate_rmse: float = math.nan  # metres
    ate_mean: float = math.nan
    ate_median: float = math.nan
    rpe_trans_rmse: float = math.nan  # metres per ``rpe_delta_frames`` (about 1 s)
    rpe_rot_deg: float = math.nan  # degrees per ``rpe_delta_frames``
    rpe_delta_frames: int = 0
    rpe_t_rel_pct: float = math.nan  # % of the sub-trajectory length, over 10-50 % of the path
    rpe_r_rel_deg_per_m: float = math.nan
    ate_unaligned_rmse: float = math.nan  # metres; first pose on the ground truth's position and heading
    ate_alignment: str = ""  # the alignment before ate_rmse: sim3, se3, 4dof or none
    ate_se3_rmse: float = math.nan  # metres; evo's SE(3) ATE, beside a 4dof ate_rmse
    gt_gravity_tilt_deg: float = math.nan  # 4dof: the ground truth's up from +z (deg), from the IMU
    n_matched: int = 0
    coverage: float = 0.0  # matched / ground-truth poses
    scale: float = math.nan  # Sim(3) scale applied to the estimate (1 for se3/none)
    gt_length_m: float = math.nan  # ground-truth path length over the matched poses
    failed: bool = True
    reason: str = ""
    n_trials: int = 1  # > 1 for a median over trials
    n_failed: int = 0
    T_align: np.ndarray | None = field(default=None, repr=False, compare=False)
    """``[4, 4]`` ``[s R | t]`` mapping the estimate's poses into the ground truth's world as given (the
    levelling of a tilted ground truth undone), i.e. the alignment behind ``ate_rmse``; ``None`` when
    nothing was aligned. Not part of :meth:`as_dict` (the sinks take it from the stage's artifacts)."""

    @property
    def rpe_rmse(self) -> float:
        """Alias of ``rpe_trans_rmse``: the translational RPE RMSE under its short name."""
        return self.rpe_trans_rmse

    @property
    def ate_percent(self) -> float:
        """ATE RMSE as a percentage of the matched ground-truth path length."""
        if self.failed or not self.gt_length_m > 0:
            return math.nan
        return 100.0 * self.ate_rmse / self.gt_length_m

    def as_dict(self) -> dict[str, Any]:
        """Plain data for JSON (``nan`` stays ``nan``; writers turn it into ``null``)."""
        d = asdict(self)
        del d["T_align"]
        d["ate_percent"] = self.ate_percent
        return d

    def label(self, digits: int = 3) -> str:
        """``"Fail"`` or the ATE RMSE in metres, for tables."""
        return "Fail" if self.failed else f"{self.ate_rmse:.{digits}f}"


def _failed(reason: str, **kw: Any) -> TrajectoryMetrics:
    return TrajectoryMetrics(failed=True, reason=reason, **kw)


def evaluate_trajectory(
    gt: Trajectory,
    est: Trajectory | None,
    max_diff_s: float = 0.01,
    align: str = "sim3",
    min_poses: int = 3,
    min_coverage: float = 0.3,
    gravity: GravityEstimate | None = None,
    level_above_deg: float = 1.0,
) -> TrajectoryMetrics:
    """ATE/RPE of ``est`` against ``gt`` (both ``T_world_cam``), aligned by ``align``.

    ``gravity`` (needed by ``4dof``): the ground truth's gravity
    (:func:`harness.eval.gravity.estimate_gravity`); a ground truth whose up is more than
    ``level_above_deg`` from +z is levelled before the 4-DoF alignment (see the module docstring).
    Neither input is modified. Bad arguments (unknown ``align``, empty ground truth) raise
    :class:`HarnessError`; an estimate that cannot be evaluated returns ``failed=True``.
    """
    from evo.core import metrics, sync
    from evo.core.metrics import PoseRelation, StatisticsType

    if align not in ALIGNMENTS:
        raise HarnessError(f"evaluate_trajectory: unknown align {align!r}; valid: {', '.join(ALIGNMENTS)}")
    def fail(reason: str, **kw: Any) -> TrajectoryMetrics:
        return _failed(reason, ate_alignment=align, **kw)

    if gt is None or len(gt) < 2:
        raise HarnessError("evaluate_trajectory: ground truth needs at least 2 poses")
    if est is None or len(est) == 0:
        return fail("no estimate (never initialised)")
    if len(est) < min_poses:
        return fail(f"only {len(est)} estimated poses (< {min_poses})", n_matched=len(est))

    ref_evo, est_evo = gt.to_evo(), est.to_evo()
    try:
        ref_m, est_m = sync.associate_trajectories(ref_evo, est_evo, max_diff=max_diff_s)
    except Exception as exc:  # evo raises SyncException when nothing matches
        return fail(f"association failed: {str(exc).splitlines()[0]}")
    n = int(ref_m.num_poses)
    coverage = n / len(gt)
    if n < min_poses:
        return fail(f"only {n} poses matched in time (< {min_poses})", n_matched=n, coverage=coverage)
    if coverage < min_coverage:
        return fail(f"coverage {coverage:.2f} < {min_coverage:.2f} ({n} of {len(gt)} poses)",
                       n_matched=n, coverage=coverage)
    if np.allclose(est_m.positions_xyz, est_m.positions_xyz[0], atol=1e-12) or np.allclose(
        ref_m.positions_xyz, ref_m.positions_xyz[0], atol=1e-12
    ):
        return fail("degenerate: matched positions do not move", n_matched=n, coverage=coverage)

    est_a = copy.deepcopy(est_m)  # evo aligns in place
    scale = 1.0
    T_align = np.eye(4)
    tilt = se3_rmse = math.nan
    if align == "4dof":
        if gravity is None:
            return fail("4-DoF ATE refused: the ground truth's gravity direction is unknown (no IMU given)",
                        n_matched=n, coverage=coverage)
        if not gravity.ok:
            return fail(f"4-DoF ATE refused: the ground truth's gravity cannot be told: {gravity.reason}",
                        n_matched=n, coverage=coverage)
        tilt = gravity.tilt_deg
        R_lvl = gravity.levelling() if tilt > level_above_deg else np.eye(3)
        if tilt > level_above_deg:  # rotate the ground truth about the origin so that gravity is -z
            ref_m = _evo_from_matrices(apply_to_poses(np.array(ref_m.poses_se3), R_lvl, np.zeros(3)), ref_m.timestamps)
        try:
            R4, t4 = align_position_yaw(est_m.positions_xyz, ref_m.positions_xyz)
        except HarnessError as exc:
            return fail(f"alignment failed: {exc}", n_matched=n, coverage=coverage)
        est_a = _evo_from_matrices(apply_to_poses(np.array(est_m.poses_se3), R4, t4), est_m.timestamps)
        T_align[:3, :3], T_align[:3, 3] = R_lvl.T @ R4, R_lvl.T @ t4
        se3_rmse = _se3_ate(ref_m, est_m)
    elif align != "none":
        try:
            r, t, s = est_a.align(ref_m, correct_scale=(align == "sim3"))
        except Exception as exc:  # Umeyama fails on degenerate geometry
            return fail(f"alignment failed: {str(exc).splitlines()[0]}", n_matched=n, coverage=coverage)
        scale = float(s)
        T_align[:3, :3], T_align[:3, 3] = scale * np.asarray(r), np.asarray(t)
    if not np.all(np.isfinite(est_a.positions_xyz)):
        return fail("alignment produced non-finite positions", n_matched=n, coverage=coverage)

    ape = metrics.APE(PoseRelation.translation_part)
    ape.process_data((ref_m, est_a))
    dt = np.diff(ref_m.timestamps)
    delta = max(1, int(round(1.0 / float(np.median(dt))))) if len(dt) and np.median(dt) > 0 else 1
    delta = min(delta, n - 1)
    rpe_t = metrics.RPE(PoseRelation.translation_part, delta=delta, delta_unit=metrics.Unit.frames)
    rpe_t.process_data((ref_m, est_a))
    rpe_r = metrics.RPE(PoseRelation.rotation_angle_deg, delta=delta, delta_unit=metrics.Unit.frames)
    rpe_r.process_data((ref_m, est_a))
    gt_len = float(np.linalg.norm(np.diff(ref_m.positions_xyz, axis=0), axis=1).sum())
    rel = {"rpe_t_rel_pct": math.nan, "rpe_r_rel_deg_per_m": math.nan}
    try:
        rel = relative_errors(np.array(ref_m.poses_se3), np.array(est_a.poses_se3))
    except HarnessError:  # a path too short for any sub-trajectory: the numbers stay nan
        pass
    return TrajectoryMetrics(
        rpe_t_rel_pct=float(rel["rpe_t_rel_pct"]),
        rpe_r_rel_deg_per_m=float(rel["rpe_r_rel_deg_per_m"]),
        ate_unaligned_rmse=unaligned_ate(np.array(ref_m.poses_se3), np.array(est_m.poses_se3)),
        ate_alignment=align,
        ate_se3_rmse=se3_rmse,
        gt_gravity_tilt_deg=tilt,
        ate_rmse=float(ape.get_statistic(StatisticsType.rmse)),
        ate_mean=float(ape.get_statistic(StatisticsType.mean)),
        ate_median=float(ape.get_statistic(StatisticsType.median)),
        rpe_trans_rmse=float(rpe_t.get_statistic(StatisticsType.rmse)),
        rpe_rot_deg=float(rpe_r.get_statistic(StatisticsType.rmse)),
        rpe_delta_frames=int(delta),
        n_matched=n,
        coverage=float(coverage),
        scale=scale,
        gt_length_m=gt_len,
        failed=False,
        reason="",
        T_align=T_align,
    )


def _se3_ate(ref_m, est_m) -> float:
    """evo's SE(3) ATE RMSE (m) of matched evo trajectories (Umeyama without scale); ``nan`` when
    Umeyama fails. An SE(3) alignment needs no gravity, so any rotation of ``ref_m`` gives the same."""
    from evo.core import metrics
    from evo.core.metrics import PoseRelation, StatisticsType

    est_a = copy.deepcopy(est_m)
    try:
        est_a.align(ref_m, correct_scale=False)
    except Exception:  # noqa: BLE001 - evo raises plain exceptions on degenerate input
        return math.nan
    ape = metrics.APE(PoseRelation.translation_part)
    ape.process_data((ref_m, est_a))
    return float(ape.get_statistic(StatisticsType.rmse))


def unaligned_ate(gt: np.ndarray, est: np.ndarray) -> float:
    """ATE RMSE (m) of associated poses ``[N, 4, 4]`` with nothing fitted: the estimate is moved so
    that its first pose has the ground truth's first position and heading (yaw about z)."""
    R_gt0, R_est0 = gt[0, :3, :3], est[0, :3, :3]
    dR = R_gt0 @ R_est0.T
    R = rot_z(math.atan2(dR[1, 0] - dR[0, 1], dR[0, 0] + dR[1, 1]))  # the yaw nearest dR
    t = gt[0, :3, 3] - R @ est[0, :3, 3]
    p = est[:, :3, 3] @ R.T + t
    return float(np.sqrt(np.mean(np.sum((p - gt[:, :3, 3]) ** 2, axis=1))))


def _evo_from_matrices(T: np.ndarray, timestamps: np.ndarray):
    from evo.core.trajectory import PoseTrajectory3D

    return PoseTrajectory3D(poses_se3=list(T), timestamps=np.asarray(timestamps, dtype=np.float64))


def median_of_trials(trials: Sequence[TrajectoryMetrics]) -> TrajectoryMetrics:
    """Combine trials (different seeds and input dithers through the front-end) into one result.

    The result is ``Fail`` when more than half of the trials failed (a tie, e.g. 1 of 2, is not a
    failure). Otherwise every number is the median over the **non-failed** trials only, so one
    unlucky seed neither turns a working variant into ``Fail`` nor drags its ATE; ``n_failed``
    says how many were dropped.
    """
    trials = list(trials)
    if not trials:
        raise HarnessError("median_of_trials: no trials given")
    ok = [t for t in trials if not t.failed]
    n_failed = len(trials) - len(ok)
    if n_failed * 2 > len(trials):
        reasons = sorted({t.reason for t in trials if t.failed})
        return _failed(
            f"{n_failed} of {len(trials)} trials failed: " + "; ".join(reasons),
            n_trials=len(trials),
            n_failed=n_failed,
        )

    def med(name: str) -> float:
        return float(np.median([getattr(t, name) for t in ok]))

    return TrajectoryMetrics(
        ate_rmse=med("ate_rmse"),
        ate_mean=med("ate_mean"),
        ate_median=med("ate_median"),
        rpe_trans_rmse=med("rpe_trans_rmse"),
        rpe_rot_deg=med("rpe_rot_deg"),
        rpe_delta_frames=int(np.median([t.rpe_delta_frames for t in ok])),
        rpe_t_rel_pct=med("rpe_t_rel_pct"),
        rpe_r_rel_deg_per_m=med("rpe_r_rel_deg_per_m"),
        ate_unaligned_rmse=med("ate_unaligned_rmse"),
        ate_alignment=ok[0].ate_alignment,
        ate_se3_rmse=med("ate_se3_rmse"),
        gt_gravity_tilt_deg=med("gt_gravity_tilt_deg"),
        n_matched=int(np.median([t.n_matched for t in ok])),
        coverage=med("coverage"),
        scale=med("scale"),
        gt_length_m=med("gt_length_m"),
        failed=False,
        reason="",
        n_trials=len(trials),
        n_failed=n_failed,
    )


def ate_spread(trials: list[TrajectoryMetrics]) -> dict[str, Any]:
    """How far the trials' ATE spread: every trial's ATE (``None`` where it failed), and the band the
    table shows, ``ate_lo``..``ate_hi``: the min-max of the working trials (``ate_band: "range"``).

    Trials perturb the whole front-end (seeds and an input dither), so the band is what another CPU
    or run may give; an interquartile range of a handful of trials is too narrow to hold another
    run's median, the min-max is not (with ``n`` trials of each, another run's median falls inside
    it with a probability of 0.83 at ``n = 5``, 0.93 at ``n = 7``, 0.97 at ``n = 9``, whatever the
    distribution).
    """
    ates = [None if t.failed or not math.isfinite(t.ate_rmse) else float(t.ate_rmse) for t in trials]
    ok = sorted(a for a in ates if a is not None)
    out: dict[str, Any] = {"ate_trials": ates}
    if not ok:
        return out
    out.update(ate_min=ok[0], ate_max=ok[-1], ate_lo=ok[0], ate_hi=ok[-1], ate_band="range")
    med = float(np.median(ok))
    out["ate_spread_rel"] = (out["ate_hi"] - out["ate_lo"]) / med if med > 0 else math.nan
    return out
