# Vision-only odometry: denoise -> KLT tracking -> the monocular front-end -> ATE after Sim(3) (evo).
# For data without an IMU; `tio` is the visual-inertial pipeline.
# `harness run vo --seq H_atrium --variants none,tidy,median`
name: vo
description: >
  KLT feature tracking (VINS-Mono style) and a monocular PnP odometry front-end on each variant's
  denoised frames (the gyro as a rotation prior when there is one); ATE/RPE after Sim(3) alignment,
  median and min-max over perturbation trials.
tonemap:
  # One 8-bit range for the whole sequence (from the first frame), so brightness constancy holds.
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
  - name: odometry
    params: {}
sinks:
  - name: rerun
    params: {jpeg_quality: 75, track_history: 10, metrics_every: 1}
  - name: mcap
    params: {jpeg_quality: 75}
variants_file: variants.yaml
default_variants: [none, tidy]
# Seven perturbation trials, each with its own seeds and input dither (klt.dither_fraction) through
# the KLT and the monocular front-end; the table's band is their min-max. The table's verdicts
# compare each variant with the references below by an exact rank test (harness.eval.compare):
# at 7 trials a side the smallest two-sided p is 0.0006, so a verdict survives Holm's correction
# over several pairs (at 5 it is 0.008: Holm allows six comparisons at most).
trials: 7
compare:
  references: [none, tidy]
  alpha: 0.05
  margin: 1.11
seed: 0
