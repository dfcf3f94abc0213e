# TIDY-lite v2, training stage 2 (not shipped): a fine-tune of stage 1 with a fresh, lower cosine
# schedule, another seed, and twice the weight on Gaussian noise (0.25), for 25 minutes on 2 threads.
# init_from is where stage 1's command writes its checkpoint (the model card in tidy/weights/ says
# how to restore it from the git history).
#   OMP_WAIT_POLICY=PASSIVE tidy train --config configs/train_lite2_ft.yaml --out runs/train/lite2_ft
name: lite2_ft
seed: 1
max_steps: 200000
max_minutes: 25
threads: 2
device: cpu
log_every: 100
val_every: 2000
ckpt_every: 0
ckpt_every_minutes: 10
export_dtype: float16
model:
  preset: lite2
  init_from: runs/train/lite2/last.pt
data:
  clean_dirs: [../shared/data/thermal/clean/roadscene, ../shared/data/thermal/clean/infrared100]
  crop: 128
  batch_size: 8
  noise_mix: {wide8: 0.45, raw16: 0.15, stripe8: 0.08, gaussian: 0.25, clean: 0.07}
  flips: true
  tone_source: noisy
  num_workers: 0
  val_presets: [gaussian15, stripes, indoor_severe, gaussian2, wide8]
  val_crop: 256
  val_max_files: 12
  final_val_full: false
optim:
  lr: 3.0e-4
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
