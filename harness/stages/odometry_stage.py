"""The ``odometry`` stage (:class:`OdometryStage`): the monocular odometry (:mod:`harness.vo.odometry`) in a pipeline.

It feeds the track frames of the ``klt`` stage to :class:`~harness.vo.odometry.MonoOdometry` (never
ground truth), leaves each frame's :class:`PoseFrame` in ``fd.outputs["odometry"]``, and at the end
evaluates the estimate against the sequence's ground truth with
:func:`harness.eval.trajectory.evaluate_trajectory`; trials combine with
:func:`~harness.eval.trajectory.median_of_trials` (a variant that fails in most trials is ``Fail``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from harness.eval.gravity import GravityEstimate, concat_imu, estimate_gravity
from harness.eval.trajectory import TrajectoryMetrics, ate_spread, evaluate_trajectory, median_of_trials
from harness.stages.base import Stage, StageContext
from harness.core.run_types import FrameData
from harness.core.tracks import TrackFrame
from harness.vo.odometry import MonoOdometry, OdometryConfig


@dataclass
class PoseFrame:
    """What the ``odometry`` stage (and the ``vio`` stage, under the same name) leaves in
    ``fd.outputs["odometry"]`` for every frame it processed."""

    T_world_cam: np.ndarray | None
    """The camera's pose in the estimate's own world, ``[4, 4]`` float64; None while the estimator
    is not initialised or is lost."""


@dataclass
class EvaluationConfig:
    """How a stage that estimates a trajectory is evaluated (the ``odometry`` and ``vio`` stages)."""

    max_diff_s: float = 0.01
    """Largest time difference when associating estimate and ground-truth poses (s)."""
    align: str = "sim3"
    """Alignment before ATE: sim3 (monocular scale), se3, 4dof (position + yaw, a VIO's gauge) or none."""
    gt_gravity_level_above_deg: float = 1.0
    """4dof: a ground truth whose up (from the IMU's specific force and the ground-truth orientation)
    is tilted from +z by more than this (deg) is rotated so that gravity is -z before the alignment."""
    gt_gravity_tolerance: float = 0.1
    """4dof: the largest relative difference of that estimate's ``|g|`` from 9.81 m/s^2; a larger
    one (an inconsistent extrinsic, time base or unit) refuses the 4-DoF ATE."""
    reference_width: int = 640
    """The pixel thresholds (``init_parallax_px``, ``init_static_px``, ``kf_parallax_px``) are for
    an image this wide and scale with the sequence's camera width (0: use them as given)."""
    success_max_lost_frames: int = 30
    """A trial succeeds when it initialised and was never lost for more frames in a row than this
    (``success``; the variant's ``success_rate`` is the share of its trials)."""


@dataclass
class OdometryStageConfig(OdometryConfig, EvaluationConfig):
    """:class:`OdometryConfig` plus how the estimate is evaluated (:class:`EvaluationConfig`)."""


def front_end_config(config, ctx: StageContext) -> OdometryConfig:
    """The :class:`OdometryConfig` part of ``config`` with the trial's seed and the parallax
    thresholds scaled to the camera's width (``config.reference_width``)."""
    ocfg_fields = {f.name for f in dataclasses.fields(OdometryConfig)}
    ocfg = OdometryConfig(**{k: v for k, v in dataclasses.asdict(config).items() if k in ocfg_fields})
    ocfg.seed = int(config.seed) + ctx.seed
    s = ctx.width_scale(config.reference_width)
    ocfg.init_parallax_px, ocfg.init_static_px, ocfg.kf_parallax_px = (
        config.init_parallax_px * s, config.init_static_px * s, config.kf_parallax_px * s)
    return ocfg


def longest_run(frames: list[int]) -> int:
    """The longest run of consecutive frame indices in ``frames`` (sorted or not)."""
    best = run = 0
    prev = None
    for f in sorted(frames):
        run = run + 1 if prev is not None and f == prev + 1 else 1
        best, prev = max(best, run), f
    return best


_TM_FIELDS = {f.name for f in dataclasses.fields(TrajectoryMetrics)}


class OdometryStage(Stage):
    name = "odometry"
    needs_ground_truth = True
    Config = OdometryStageConfig

    def __init__(self, config: OdometryStageConfig, ctx: StageContext) -> None:
        super().__init__(config, ctx)
        self.odo = self._make_estimator(config, ctx)
        self._result = None
        self._t_span: tuple[int, int] | None = None  # first and last frame stamps seen
        # the frames' IMU batches, kept for the gravity check of a 4-DoF evaluation (the same
        # objects every variant and trial sees, so one copy of the IMU however many branches)
        self._imu: list = []
        self._tm: TrajectoryMetrics | None = None

    def _make_estimator(self, config, ctx: StageContext):
        return MonoOdometry(front_end_config(config, ctx), ctx.sequence.camera, T_imu_cam=ctx.sequence.T_imu_cam)

    def process(self, fd: FrameData) -> None:
        tf = fd.output("klt", TrackFrame)
        if tf is None:
            from harness.errors import HarnessError

            raise HarnessError(f"stage {self.name!r} needs the 'klt' stage before it in the pipeline")
        # under the name the sinks read, whichever estimator made it
        fd.outputs["odometry"] = PoseFrame(T_world_cam=self.odo.step(tf, fd.frame.imu))
        if self.config.align == "4dof" and fd.frame.imu is not None and len(fd.frame.imu):
            self._imu.append(fd.frame.imu)
        t = int(fd.frame.t_ns)
        self._t_span = (t, t) if self._t_span is None else (self._t_span[0], t)

    def _final(self):
        if self._result is None:
            self._result = self.odo.result()
        return self._result

    def summary(self) -> dict[str, Any]:
        res = self._final()
        out = res.summary()
        out["longest_lost_run"] = longest_run(res.lost_frames)
        out["success"] = bool(res.init_frame is not None and out["longest_lost_run"] <= self.config.success_max_lost_frames)
        gt = self.ctx.ground_truth
        if gt is not None and self._t_span is not None:
            # Only the frames this run processed (``--max-frames``): coverage and path length are
            # of that part, not of the whole sequence.
            pad = int(self.config.max_diff_s * 1e9)
            gt = gt.between(self._t_span[0] - pad, self._t_span[1] + pad)
        if gt is None or len(gt) < 2:
            why = self.ctx.sequence.gt_missing_reason
            tm = TrajectoryMetrics(failed=False, reason=f"no ground truth ({why})" if why else "no ground truth")
            out.update(tm.as_dict())
            out["evaluated"] = False
            return out
        out.update(self._evaluate(gt, res.trajectory).as_dict())
        out["evaluated"] = True
        return out

    def _evaluate(self, gt, est) -> TrajectoryMetrics:
        if self._tm is None:
            c = self.config
            gravity = self._gravity(gt) if c.align == "4dof" else None
            self._tm = evaluate_trajectory(gt, est, max_diff_s=c.max_diff_s, align=c.align, gravity=gravity,
                                           level_above_deg=c.gt_gravity_level_above_deg)  # fmt: skip
        return self._tm

    def _gravity(self, gt) -> GravityEstimate:
        """The ground truth's gravity from the IMU seen while streaming (``gt``: the processed part)."""
        seq = self.ctx.sequence
        gt_frame = getattr(seq, "gt_frame", "camera")
        if gt_frame != "camera":
            return GravityEstimate.failed(f"the ground truth gives poses of the {gt_frame}, not of the camera, "
                                          "so no extrinsic carries its orientation to the IMU")
        if not getattr(seq, "has_imu", False) and not self._imu:
            return GravityEstimate.failed("the sequence has no IMU")
        return estimate_gravity(gt, seq.T_imu_cam, concat_imu(self._imu), g_tolerance=self.config.gt_gravity_tolerance)

    def artifacts(self) -> dict[str, Any]:
        out = {"trajectory": self._final().trajectory}
        if self._tm is not None and self._tm.T_align is not None:
            out["alignment"] = self._tm.T_align  # what the sinks draw the estimate with
        return out

    def warnings(self) -> dict[str, int]:
        return dict(self._final().warnings)

    @classmethod
    def representative_trial(cls, summaries: list[dict[str, Any]]) -> int:
        """The trial whose files stand for the variant: the non-failed trial whose ATE is nearest
        the reported median (trial 0 when every trial failed or nothing was evaluated)."""
        ok = [(i, float(s["ate_rmse"])) for i, s in enumerate(summaries)
              if s.get("evaluated") and not s.get("failed") and math.isfinite(float(s.get("ate_rmse", math.nan)))]
        if not ok:
            return 0
        med = float(np.median([a for _, a in ok]))
        return min(ok, key=lambda ia: (abs(ia[1] - med), ia[0]))[0]

    @classmethod
    def combine(cls, summaries: list[dict[str, Any]]) -> dict[str, Any]:
        """ATE/RPE: median over non-failed trials, ``Fail`` when most trials failed; ``success_rate``:
        the share of trials that succeeded (with or without ground truth)."""
        if not summaries:
            return {}
        ok = [bool(s.get("success", False)) for s in summaries]
        out: dict[str, Any] = {"success_trials": ok, "success_rate": sum(ok) / len(ok)}
        if not summaries[0].get("evaluated", False):
            return out
        trials = [TrajectoryMetrics(**{k: v for k, v in s.items() if k in _TM_FIELDS}) for s in summaries]
        out.update(median_of_trials(trials).as_dict())
        out["evaluated"] = True
        out.update(ate_spread(trials))
        return out
