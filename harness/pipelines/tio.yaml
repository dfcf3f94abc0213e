# Thermal-inertial odometry: denoise -> KLT tracking -> a sliding-window VIO on gtsam (IMU
# preintegration + projection factors in a fixed-lag smoother) -> ATE after the 4-DoF alignment (evo).
# `harness run tio --seq H_atrium --variants none,tidy,median`. Data without an IMU: the vision-only `vo`.
name: tio
description: >
  KLT feature tracking (VINS-Mono style) and a sliding-window visual-inertial odometry on gtsam
  (initialised by the monocular front-end and a visual-inertial alignment) on each variant's
  denoised frames; ATE after the 4-DoF position + yaw alignment, the unaligned ATE, the relative
  error per distance and the success rate, median and min-max over perturbation trials.
tonemap:
  method: fixed_sequence
  lo_percentile: 0.5
  hi_percentile: 99.5
  calib_frames: 1
  margin: 0.05
stages:
  - name: klt
    params:
      max_features: 150
      dither_fraction: 0.01
  - name: vio
    params: {}
sinks:
  # recording.rrd (Rerun viewer; --no-rerun, --spawn, --lossless) and recording.mcap (Foxglove; --no-mcap)
  - name: rerun
    params: {jpeg_quality: 75, track_history: 10, metrics_every: 1}
  - name: mcap
    params: {jpeg_quality: 75}
variants_file: variants.yaml
default_variants: [none, tidy]
# Seven perturbation trials, each with its own seeds and input dither (klt.dither_fraction) through
# the KLT, the front-end that initialises the VIO and the VIO; the table's band is their min-max. The table's verdicts
# compare each variant with the references below by an exact rank test (harness.eval.compare):
# at 7 trials a side the smallest two-sided p is 0.0006, so a verdict survives Holm's correction
# over several pairs (at 5 it is 0.008: Holm allows six comparisons at most).
trials: 7
compare:
  references: [none, tidy]
  alpha: 0.05
  margin: 1.11
seed: 0
