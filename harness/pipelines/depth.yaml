# Stereo depth on each variant's denoised frames, scored as in the MS2/ViViD protocols (Table III-like).
# `harness run depth --seq synthetic/corridor_circle_stereo --variants none,destripe,clean`
# Once TIDY weights are shipped: `--variants none,tidy,destripe,clean`.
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
variants:
  none: {denoiser: none, description: "noisy input, tone-mapped only"}
  # TIDY-lite v2 (tidy/weights/lite2.pt, issue 15; until 2026-12-15 these two were called tidy2 / tidy_video2).
  tidy: {denoiser: tidy, params: {model: lite2, backend: onnx, spin: false}, description: "TIDY-lite v2 (shipped weights)"}
  # Temporal TIDY (each stereo camera keeps its own pattern estimate) and its ablation without the network.
  tidy_video: {denoiser: tidy_video, params: {model: lite2, backend: onnx, spin: false}, description: "scene-based NUC + TIDY-lite v2"}
  fpn_video: {denoiser: fpn_video, description: "scene-based NUC alone (tidy_video's ablation)"}
  # TIDY-lite v1 (tidy/weights/lite.pt; the tidy / tidy_video variants until 2026-12-15).
  tidy_v1: {denoiser: tidy, params: {model: lite, backend: onnx, spin: false}, description: "TIDY-lite v1 (shipped weights)"}
  tidy_video_v1: {denoiser: tidy_video, params: {model: lite, backend: onnx, spin: false}, description: "scene-based NUC + TIDY-lite v1"}
  median: {denoiser: median, params: {ksize: 5}}
  bilateral: {denoiser: bilateral, params: {d: 9, sigma_color: 30.0, sigma_space: 5.0}}
  gaussian: {denoiser: gaussian, params: {sigma: 1.5}}
  destripe: {denoiser: destripe, description: "moment-matching column/row destriper"}
  # The evidence rule's classical baselines (seconds a frame: about 3 s at 320x256, 15 s at 640x512).
  bm3d: {denoiser: bm3d, description: "BM3D (noise level estimated per frame)"}
  destripe_bm3d: {denoiser: destripe_bm3d, description: "destripe, then BM3D"}
  clean: {denoiser: oracle_clean, description: "noise-free frames of the same instant (synthetic only)"}
  worse: {denoiser: add_noise, params: {sigma: 6.0, stripe_sigma: 6.0}, description: "deliberately worse input (regression check)"}
default_variants: [none, destripe, clean]
trials: 1
seed: 0
