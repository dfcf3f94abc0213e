# Thermal(-inertial) odometry front-end: denoise -> KLT tracking -> monocular odometry -> ATE (evo).
# `harness run tio --seq H_atrium --variants none,tidy,median`
name: tio
description: >
  KLT feature tracking (VINS-Mono style) and a monocular PnP odometry front-end on each variant's
  denoised frames; ATE/RPE after Sim(3) alignment, median and min-max over perturbation trials.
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
  # recording.rrd (Rerun viewer; --no-rerun, --spawn, --lossless) and recording.mcap (Foxglove; --no-mcap)
  - name: rerun
    params: {jpeg_quality: 75, track_history: 10, metrics_every: 1}
  - name: mcap
    params: {jpeg_quality: 75}
# The shared variant set (variants.yaml beside this file), all of it.
variants_file: variants.yaml
default_variants: [none, tidy]
# Five perturbation trials, each with its own seeds and input dither (klt.dither_fraction) through the
# KLT and the odometry; the table's band is their min-max, which holds another run's median with a
# probability of 0.83 (0.97 with --trials 9). A trial costs a KLT and an odometry pass per variant:
# `harness run tio --variants none,tidy --no-rerun --no-mcap` on the default corridor (640x512,
# 300 frames, 2 CPU cores) took 28 s with --trials 1 and 69 s with five (bench/README.md,
# "Perturbation trials").
trials: 5
seed: 0
