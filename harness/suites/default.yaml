# The default `harness regress` suite: small synthetic sequences at fixed seeds, sized so the whole
# suite runs in about a minute on 2 CPU cores (it runs inside `make test` / .ci/run).
# Baseline: tests/baselines/default.json (rewrite it with `harness regress --update` after a
# deliberate change of the front-end, and commit it with that change).
#
# Keys (harness/regress/suite.py): name, description, baseline, tolerances, runs[]; a run: pipeline,
# sequences[] (name: <registry name> or synthetic: {SyntheticSequence keywords}, label, max_frames),
# variants, trials, seed, params {stage: {param: value}}, variant_overrides {variant: {denoiser,
# params}}, optional (skip when the pipeline is not in this checkout).
name: default
description: >
  tio (KLT + monocular odometry, ATE/RPE, track statistics) on three 320x256 synthetic sequences with
  indoor_severe noise, and stereo depth (SGBM, AbsRel/delta) on a 320x256 stereo corridor.
  The tidy and tidy_video variants run only when the shipped weights tidy/weights/lite2.pt are present;
  fpn_video and tidy_video are the temporal (scene-based NUC) variants.
runs:
  - pipeline: tio
    variants: [none, median, destripe, clean, tidy, fpn_video, tidy_video]
    # Three RANSAC-seed trials, so the baseline records how far they spread (ate_trials, ate_lo..ate_hi);
    # the KLT runs once per variant and is shared by the trials. The stages' pixel thresholds scale
    # with the image width (reference_width 640), so the 320x256 frames need no overrides.
    trials: 3
    sequences:
      - synthetic: {scene: corridor, trajectory: circle, noise: indoor_severe, frames: 120, width: 320, height: 256, seed: 0}
      - synthetic: {scene: atrium, trajectory: circle, noise: indoor_severe, frames: 120, width: 320, height: 256, seed: 1}
      - synthetic: {scene: room, trajectory: eight, noise: indoor_severe, frames: 120, width: 320, height: 256, seed: 2}
  - pipeline: depth
    optional: true
    variants: [none, destripe, clean, tidy, fpn_video, tidy_video]
    sequences:
      - synthetic: {scene: corridor, trajectory: circle, noise: indoor_severe, frames: 30, width: 320, height: 256, seed: 0, stereo: true}
