name: lite2_s5
seed: 4
max_steps: 200000
max_minutes: 100.0
threads: 1
device: cpu
amp: false
log_every: 100
val_every: 2000
ckpt_every: 0
ckpt_every_minutes: 10.0
export_dtype: float16
model:
  preset: lite2
  overrides: {}
  init_from: train_state/lite2_s4/last.pt
data:
  clean_dirs:
  - ../shared/data/thermal/clean/roadscene
  - ../shared/data/thermal/clean/infrared100
  paired_dirs: []
  synthetic_frames: 0
  crop: 256
  batch_size: 4
  noise_mix:
    wide8: 0.5
    raw16: 0.1
    stripe8: 0.07
    gaussian: 0.28
    clean: 0.05
  wide8:
    strength:
    - 0.01
    - 4.0
  flips: true
  tone_source: noisy
  holdout_modulo: 10
  num_workers: 0
  val_presets:
  - gaussian15
  - stripes
  - indoor_severe
  - gaussian2
  - wide8
  val_crop: 256
  val_max_files: 12
  final_val_full: false
optim:
  lr: 0.00012
  betas:
  - 0.9
  - 0.9
  weight_decay: 0.0
  eta_min: 1.0e-07
  schedule: cosine
  cosine_steps: null
  schedule_clock: time
  warmup_steps: 0
  grad_clip: 0.01
loss:
  lambda_we: 0.2
  lambda_wdsi: 0.4
  levels: 3
  gamma: 1.0
  mode: prediction
