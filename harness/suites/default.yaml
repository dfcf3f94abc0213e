# The default `harness regress` suite: small synthetic sequences at fixed seeds (it runs inside
# `make test` / .ci/run); the baseline (--update) runs three times a check's trials.
# Baseline: default.json beside this file (rewrite it with `harness regress --update` after a
# deliberate change of the front-end, and commit it with that change).
#
# Keys (harness/regress/suite.py): name, description, baseline, level, success_level, success_margin,
# tolerances, runs[]; a run: pipeline, sequences[] (name: <registry name> or synthetic:
# {SyntheticSequence keywords}, label, max_frames), variants, trials, baseline_trials, seed,
# params {stage: {param: value}}, variant_overrides {variant: {denoiser, params}}, optional (skip
# when the pipeline is not in this checkout). A band_widen key is refused with a note.
#
# The gate (harness/regress/compare.py). A vo trial perturbs the whole
# front-end (its own seeds and a sub-grey-level dither of the frames the KLT sees), so the trials
# sample what another CPU or run gives. The baseline keeps every trial's value of every metric and
# the seeds it ran; a check runs its trials at the run's seed + 1,000,000, so they are fresh draws.
# * A metric with several trials regresses only when (a) the Hodges-Lehmann effect of the
#   check's trials against the baseline's (a ratio for ATE and RPE, a shift otherwise) lies beyond
#   its tolerance max(abs, rel x baseline median) on the worse side, and (b) Mann-Whitney's exact
#   test, one-sided towards worse, failed trials ranked worst, is significant at the per-metric
#   level 0.0002. The same on the better side is an improvement, never a failure.
# * The share of working trials, in every row: a drop by more than 0.25 that Fisher's exact test,
#   one-sided, finds significant at 0.01. The noise-free oracle must never be Fail.
# * A metric without trials (depth: deterministic) keeps the tolerance rule: a move beyond
#   max(abs, rel x baseline) in its worse direction.
# The gate's error rates are estimated, not assumed: `harness regress --calibrate N` replays it on
# split draws of this baseline's trials (harness/regress/calibration.py) and prints the false-alarm
# rate of a whole suite run and the power for a 1.5x ATE on one vo row; the per-metric level is set
# for a false alarm in about 1 % of runs. The tio rows' 5 against 10 split cannot reach the level,
# so only their share of working trials enters those estimates.
name: default
description: >
  vo (KLT + monocular odometry, ATE/RPE, track statistics) and tio (KLT + the visual-inertial
  odometry, ATE after the 4-DoF alignment) on three 320x256 synthetic sequences with
  indoor_severe noise, and stereo depth (SGBM, AbsRel/delta) on a 320x256 stereo corridor.
  The tidy and tidy_video variants run only when the shipped weights tidy/weights/lite2.pt are present;
  fpn_video and tidy_video are the temporal (scene-based NUC) variants.
runs:
  - pipeline: vo
    variants: [none, median, destripe, clean, tidy, fpn_video, tidy_video]
    # Seven perturbation trials a check, 21 when the baseline is written (--update). The stages'
    # pixel thresholds scale with the image width (reference_width 640), so the 320x256 frames need
    # no overrides.
    trials: 7
    baseline_trials: 21
    sequences:
      - synthetic: {scene: corridor, trajectory: circle, noise: indoor_severe, frames: 120, width: 320, height: 256, seed: 0}
      - synthetic: {scene: atrium, trajectory: circle, noise: indoor_severe, frames: 120, width: 320, height: 256, seed: 1}
      - synthetic: {scene: room, trajectory: eight, noise: indoor_severe, frames: 120, width: 320, height: 256, seed: 2}
  # The thermal-inertial pipeline (KLT + the VIO on gtsam) on the same sequences: the noisy input,
  # TIDY and the noise-free oracle, five trials a check, 15 in the baseline.
  - pipeline: tio
    variants: [none, tidy, clean]
    trials: 5
    baseline_trials: 15
    sequences:
      - synthetic: {scene: corridor, trajectory: circle, noise: indoor_severe, frames: 120, width: 320, height: 256, seed: 0}
      - synthetic: {scene: atrium, trajectory: circle, noise: indoor_severe, frames: 120, width: 320, height: 256, seed: 1}
      - synthetic: {scene: room, trajectory: eight, noise: indoor_severe, frames: 120, width: 320, height: 256, seed: 2}
  - pipeline: depth
    optional: true
    variants: [none, destripe, clean, tidy, fpn_video, tidy_video]
    sequences:
      - synthetic: {scene: corridor, trajectory: circle, noise: indoor_severe, frames: 30, width: 320, height: 256, seed: 0, stereo: true}
