# The default `harness regress` suite: small synthetic sequences at fixed seeds, sized so the whole
# suite runs in about a minute on 2 CPU cores (it runs inside `make test` / .ci/run).
# Baseline: default.json beside this file (rewrite it with `harness regress --update` after a
# deliberate change of the front-end, and commit it with that change).
#
# Keys (harness/regress/suite.py): name, description, baseline, band_widen, tolerances, runs[]; a run:
# pipeline, sequences[] (name: <registry name> or synthetic: {SyntheticSequence keywords}, label,
# max_frames), variants, trials, baseline_trials, seed, params {stage: {param: value}},
# variant_overrides {variant: {denoiser, params}}, optional (skip when the pipeline is not in this checkout).
#
# The gate (harness/regress/compare.py, README "Regression suite"). A vo trial perturbs the whole
# front-end (its own seeds and a sub-grey-level dither of the frames the KLT sees), so the trials
# sample what another CPU or run gives. The baseline keeps every trial's value of every metric.
# * A metric measured in several trials regresses when the new trials' median lies beyond the
#   baseline trials' min-max band, widened on each side by band_widen x its width plus the metric's
#   tolerance max(abs, rel x baseline median), on its worse side; beyond the better side it is an
#   improvement. A single median +-15 % is not the rule: the trials of one chaotic row spread over
#   several times their median.
# * Fail: the share of working trials is judged the same way, so a row that worked in every baseline
#   trial must work in most trials now; a row that failed in some baseline trials may fail now. The
#   noise-free oracle must never fail.
# * A metric without trials (depth: deterministic) keeps the tolerance rule: a move beyond
#   max(abs, rel x baseline) in its worse direction.
# With 21 baseline trials and 7 check trials, a check's median leaves the widened band of the same
# instrument by chance in about 1 of 3,000-6,000 metric-rows (simulated over log-normal spreads);
# bench/README.md, "Perturbation trials", has what the gate catches.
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
