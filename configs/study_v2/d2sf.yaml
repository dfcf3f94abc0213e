# TIDY-lite v2 design study: level-2 DWT front + StripContext + DeepFiLM.
# Every candidate gets the same short budget: 2500 steps of batch 8 on the v2 noise mix, 1 thread.
#   OMP_WAIT_POLICY=PASSIVE tidy train --config configs/study_v2/d2sf.yaml --out runs/study_v2/d2sf
name: study_v2_d2sf
seed: 0
max_steps: 2500
threads: 1
device: cpu
log_every: 100
val_every: 2500
ckpt_every: 0
ckpt_every_minutes: 10
export_dtype: float16
model:
  preset: lite
  overrides: {width: 32, dwt_levels: 2, enc_blocks: [2, 2], middle_blocks: 2, dec_blocks: [1, 1], plain_levels: 2, strip: true, film_mode: deep}
data:
  clean_dirs: [../shared/data/thermal/clean/roadscene, ../shared/data/thermal/clean/infrared100]
  crop: 128
  batch_size: 8
  noise_mix: {wide8: 0.5, raw16: 0.2, stripe8: 0.1, gaussian: 0.12, clean: 0.08}
  flips: true
  tone_source: noisy
  num_workers: 0
  val_presets: [gaussian15, stripes, indoor_severe, gaussian2, wide8]
  val_crop: 256
  val_max_files: 12
  final_val_full: false
optim:
  lr: 1.0e-3
  betas: [0.9, 0.9]
  weight_decay: 0.0
  eta_min: 1.0e-7
  schedule: cosine
  schedule_clock: steps
  grad_clip: 0.01
loss:
  lambda_we: 0.2
  lambda_wdsi: 0.4
  levels: 3
  gamma: 1.0
  mode: prediction
