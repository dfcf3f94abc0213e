"""The ``vio`` stage (:class:`VioStage`): the sliding-window visual-inertial odometry
(:mod:`harness.vo.vio`) in a pipeline.

It feeds the ``klt`` stage's track frames and each frame's IMU batch to :class:`~harness.vo.vio.Vio`
(never ground truth) and evaluates like the ``odometry`` stage (:mod:`harness.stages.odometry_stage`),
after the 4-DoF position + yaw alignment by default. The front-end that initialises it takes the
``odometry`` stage's parameters under ``front_end:``. The IMU's noise densities are the sequence's
(``Sequence.imu_noise``, from the dataset's calibration) unless ``imu_noise:`` overrides them.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from harness.config import from_dict
from harness.core.sequence import ImuNoise
from harness.errors import HarnessError
from harness.stages.base import StageContext
from harness.stages.odometry_stage import EvaluationConfig, OdometryStage, OdometryStageConfig, front_end_config
from harness.vo.vio import Vio, VioConfig


@dataclass
class VioStageConfig(VioConfig, EvaluationConfig):
    """:class:`VioConfig` plus the front-end's parameters and how the estimate is evaluated
    (:class:`~harness.stages.odometry_stage.EvaluationConfig`)."""

    seed: int = 0
    """Seed of the front-end's RANSAC (plus the trial's seed)."""
    front_end: dict = field(default_factory=dict)
    """:class:`~harness.stages.odometry_stage.OdometryStageConfig` parameters of the initialising front-end."""
    imu_noise: dict = field(default_factory=dict)
    """:class:`~harness.core.sequence.ImuNoise` fields that override the sequence's."""
    align: str = "4dof"
    """Alignment before ATE: 4dof (position + yaw, a VIO's gauge) by default."""


class VioStage(OdometryStage):
    name = "vio"
    needs_ground_truth = True
    Config = VioStageConfig

    def _make_estimator(self, config: VioStageConfig, ctx: StageContext):
        seq = ctx.sequence
        if seq.T_imu_cam is None or not getattr(seq, "has_imu", False):
            raise HarnessError(f"stage 'vio': sequence {seq.name!r} has no IMU (or no camera-IMU extrinsic); "
                               "run the vision-only pipeline 'vo' on it")
        fe = from_dict(OdometryStageConfig, {"seed": config.seed, **config.front_end}, "vio.front_end")
        vcfg = VioConfig(**{f.name: getattr(config, f.name) for f in dataclasses.fields(VioConfig)})
        vcfg.kf_parallax_px = config.kf_parallax_px * ctx.width_scale(config.reference_width)
        noise = seq.imu_noise or ImuNoise()
        if config.imu_noise:
            noise = from_dict(ImuNoise, {**dataclasses.asdict(noise), **config.imu_noise, "source": "pipeline"},
                              "vio.imu_noise")
        return Vio(vcfg, seq.camera, seq.T_imu_cam, noise, front_end_config(fe, ctx))

    def summary(self):
        out = super().summary()
        st = self.odo.stats
        if st.update_ms:
            out["backend_ms_per_keyframe"] = float(np.median(st.update_ms))
        out["init_attempts"] = st.init_attempts
        if st.pixel_sigma:
            out["pixel_sigma_px"] = float(st.pixel_sigma[-1])
        return out
