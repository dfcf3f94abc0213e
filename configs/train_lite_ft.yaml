# Stage 2 of the shipped CPU model: fine-tune the stage-1 `lite` run (configs/train_lite.yaml)
# with a fresh, lower cosine schedule and more weight on Gaussian noise (the family where BM3D is
# the strongest classical alternative). Only the network weights are taken from stage 1; a new seed draws new samples.
#   OMP_WAIT_POLICY=PASSIVE tidy train --config configs/train_lite.yaml --out runs/train/lite
#   OMP_WAIT_POLICY=PASSIVE tidy train --config configs/train_lite_ft.yaml --out runs/train/lite_ft
# (init_from below names stage 1's checkpoint; edit it if stage 1 wrote elsewhere.)
name: lite_ft
seed: 1
max_steps: 60000
max_minutes: 72
threads: 1
device: cpu
log_every: 50
val_every: 1000
ckpt_every: 0
ckpt_every_minutes: 10
export_dtype: float16
model:
  preset: lite
  init_from: runs/train/lite/last.pt
data:
  clean_dirs: [../shared/data/thermal/clean/roadscene, ../shared/data/thermal/clean/infrared100]
  crop: 128
  batch_size: 8
  noise_mix: {raw16: 0.4, stripe8: 0.3, gaussian: 0.3}
  flips: true
  tone_source: noisy
  num_workers: 0
  val_presets: [gaussian15, stripes, indoor_severe]
  val_crop: 256
  val_max_files: 12
  final_val_full: true
optim:
  lr: 4.0e-4
  betas: [0.9, 0.9]
  weight_decay: 0.0
  eta_min: 1.0e-7
  schedule: cosine
  schedule_clock: time
  grad_clip: 0.01
loss:
  lambda_we: 0.2
  lambda_wdsi: 0.4
  levels: 3
  gamma: 1.0
  mode: prediction
