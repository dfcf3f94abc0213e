# Stereo depth on each variant's denoised frames, scored as in the MS2/ViViD protocols (Table III-like).
# `harness run depth --seq synthetic/corridor_circle_stereo --variants none,destripe,clean`
# With the shipped TIDY-lite v2 weights: `--variants none,tidy,destripe,clean`.
name: depth
description: >
  Semi-global stereo matching (OpenCV SGBM, disparity range from baseline, focal length and the
  nearest expected depth) on the left and right frames, both denoised by the variant's denoiser;
  AbsRel, SqRel, RMSE, RMSE log and delta < 1.25^n against ground-truth depth (cap 10 m indoor,
  80 m outdoor; stereo holes masked and reported as density).
tonemap:
  # One 8-bit range for the whole sequence from the first left frame; the right stream shares it,
  # so both cameras land on the same 8-bit scale for matching.
  method: fixed_sequence
  lo_percentile: 0.5
  hi_percentile: 99.5
  calib_frames: 1
  margin: 0.05
stages:
  - name: depth
    params:
      estimator: stereo-sgbm
      params:
        min_depth: 0.8      # nearest expected depth (m): synthetic corridor >= 0.94 m -> 112 disparities at f 420 px, B 0.2 m
        block_size: 7
        uniqueness_ratio: 10
      every_n: 5            # score every 5th frame (SGBM is the slow part)
      max_depth: null       # per dataset: 10 m indoor (synthetic, obv, vivid), 80 m outdoor (ms2)
      median_scaling: auto  # only for non-metric (monocular) estimators
      holes: mask           # or fill (row-wise background fill, scores every pixel)
sinks:
  # recording.rrd and recording.mcap: each variant's frame and its depth map per scored frame
  - name: rerun
  - name: mcap
# The shared variant set (variants.yaml beside this file) without non-local means.
variants_file: variants.yaml
drop_variants: [nlm]
default_variants: [none, destripe, clean]
trials: 1
seed: 0
