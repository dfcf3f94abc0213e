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
variants:
  none: {denoiser: none, description: "noisy input, tone-mapped only"}
  # spin: false: onnxruntime threads sleep between ops, so the tracker (prefetch thread) keeps its core.
  # TIDY-lite v2 (tidy/weights/lite2.pt, issue 15; until 2026-12-15 these two were called tidy2 / tidy_video2).
  tidy: {denoiser: tidy, params: {model: lite2, backend: onnx, spin: false}, description: "TIDY-lite v2 (shipped weights)"}
  # Temporal TIDY: the fixed pattern estimated online from the moving frames, removed before TIDY-lite.
  tidy_video: {denoiser: tidy_video, params: {model: lite2, backend: onnx, spin: false}, description: "scene-based NUC + TIDY-lite v2"}
  fpn_video: {denoiser: fpn_video, description: "scene-based NUC alone (tidy_video's ablation)"}
  # TIDY-lite v1 (tidy/weights/lite.pt; the tidy / tidy_video variants until 2026-12-15).
  tidy_v1: {denoiser: tidy, params: {model: lite, backend: onnx, spin: false}, description: "TIDY-lite v1 (shipped weights)"}
  tidy_video_v1: {denoiser: tidy_video, params: {model: lite, backend: onnx, spin: false}, description: "scene-based NUC + TIDY-lite v1"}
  median: {denoiser: median, params: {ksize: 5}}
  bilateral: {denoiser: bilateral, params: {d: 9, sigma_color: 30.0, sigma_space: 5.0}}
  gaussian: {denoiser: gaussian, params: {sigma: 1.5}}
  nlm: {denoiser: nlm, params: {h: 10.0}}
  destripe: {denoiser: destripe, description: "moment-matching column/row destriper"}
  # The evidence rule's classical baselines (seconds a frame: about 3 s at 320x256, 15 s at 640x512).
  bm3d: {denoiser: bm3d, description: "BM3D (noise level estimated per frame)"}
  destripe_bm3d: {denoiser: destripe_bm3d, description: "destripe, then BM3D"}
  clean: {denoiser: oracle_clean, description: "noise-free frames of the same instant (synthetic only)"}
  worse: {denoiser: add_noise, params: {sigma: 6.0, stripe_sigma: 6.0}, description: "deliberately worse input (regression check)"}
default_variants: [none, tidy]
# Five perturbation trials, each with its own seeds and input dither (klt.dither_fraction) through the
# KLT and the odometry; the table's band is their min-max, which holds another run's median with a
# probability of 0.83 (0.97 with --trials 9). A trial costs a KLT and an odometry pass per variant:
# on the default corridor (640x512, 300 frames, none + tidy, no recordings, 2 cores) 28 s with one
# trial and 69 s with five (bench/README.md, "Perturbation trials").
trials: 5
seed: 0
