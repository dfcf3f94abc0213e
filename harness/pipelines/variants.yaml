# The denoiser variants the pipeline presets compare: tio.yaml and depth.yaml take them with
# `variants_file: variants.yaml`, drop those they do not offer (`drop_variants`) and may add or
# override their own under `variants:`. A variant names a denoiser from the registry
# (harness/stages/denoiser_registry.py: tidy.classical's filters, the harness's own, plug-ins of the
# harness.denoisers entry-point group) and its params.
variants:
  none: {denoiser: none, description: "noisy input, tone-mapped only"}
  # spin: false: onnxruntime threads sleep between ops, so the threads beside the network (tio's
  # tracker on the prefetch thread) keep their cores.
  # TIDY-lite v2 (tidy/weights/lite2.pt).
  tidy: {denoiser: tidy, params: {model: lite2, backend: onnx, spin: false}, description: "TIDY-lite v2 (shipped weights)"}
  # The network's output as it is, without the shipped path's dead/hot pixel fill (tidy.defects): its ablation.
  tidy_raw: {denoiser: tidy, params: {model: lite2, backend: onnx, spin: false, blob_filter: false}, description: "TIDY-lite v2 without the dead/hot pixel fill"}
  # The column and row offsets up to 32 lines wide removed before the network (tidy.line_offsets):
  # what single-image line removal buys the VIO and costs the image.
  tidy_lines32: {denoiser: tidy, params: {model: lite2, backend: onnx, spin: false, line_filter: {before: true, scale: 32.0}}, description: "line offsets up to 32 lines removed, then TIDY-lite v2"}
  # Temporal TIDY: the fixed pattern estimated online from the moving frames (per camera: a stereo
  # pair keeps two estimates), removed before TIDY-lite; fpn_video is that estimate alone.
  tidy_video: {denoiser: tidy_video, params: {model: lite2, backend: onnx, spin: false}, description: "scene-based NUC + TIDY-lite v2"}
  fpn_video: {denoiser: fpn_video, description: "scene-based NUC alone (tidy_video's ablation)"}
  # The same without the registration (the high-pass update and the block gate alone): the
  # registered update's ablation.
  tidy_video_hp: {denoiser: tidy_video, params: {model: lite2, backend: onnx, spin: false, register: false, block_gate: true}, description: "high-pass scene-based NUC + TIDY-lite v2 (the registration's ablation)"}
  fpn_video_hp: {denoiser: fpn_video, params: {register: false, block_gate: true}, description: "high-pass scene-based NUC alone"}
  # TIDY-lite v1 (tidy/weights/lite.pt).
  tidy_v1: {denoiser: tidy, params: {model: lite, backend: onnx, spin: false}, description: "TIDY-lite v1 (shipped weights)"}
  tidy_video_v1: {denoiser: tidy_video, params: {model: lite, backend: onnx, spin: false}, description: "scene-based NUC + TIDY-lite v1"}
  # The destriper before TIDY-lite v2: for tracking on a strong static pattern (it costs image quality).
  destripe_tidy: {denoiser: destripe_tidy, params: {model: lite2, backend: onnx, spin: false}, description: "moment-matching destriper, then TIDY-lite v2"}
  median: {denoiser: median, params: {ksize: 5}}
  bilateral: {denoiser: bilateral, params: {d: 9, sigma_color: 30.0, sigma_space: 5.0}}
  gaussian: {denoiser: gaussian, params: {sigma: 1.5}}
  nlm: {denoiser: nlm, params: {h: 10.0}}
  destripe: {denoiser: destripe, description: "moment-matching column/row destriper"}
  # The classical baselines of the evidence rule; slow, seconds a frame (bench/denoise_speed.py
  # times them).
  bm3d: {denoiser: bm3d, description: "BM3D (noise level estimated per frame)"}
  destripe_bm3d: {denoiser: destripe_bm3d, description: "destripe, then BM3D"}
  clean: {denoiser: oracle_clean, description: "noise-free frames of the same instant (synthetic only)"}
  worse: {denoiser: add_noise, params: {sigma: 6.0, stripe_sigma: 6.0}, description: "deliberately worse input (regression check)"}
