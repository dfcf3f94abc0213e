# TIDY-lite v2, training stage 1 (the model card in tidy/weights/ has every stage's command).
# The lite2 preset (the design study: configs/study_v2/), trained from scratch on the wide v2
# noise mix; model selection by the held-out *files* of the training families
# (val_presets); the held-out *families* (tidy/noise/heldout.py) are never seen here.
#   OMP_WAIT_POLICY=PASSIVE tidy train --config configs/train_lite2.yaml --out runs/train/lite2
# A run cut short (a session ends) resumes from its last checkpoint:
#   OMP_WAIT_POLICY=PASSIVE tidy train --config configs/train_lite2.yaml --out runs/train/lite2 \
#       --resume runs/train/lite2/last.pt
name: lite2
seed: 0
max_steps: 200000
max_minutes: 100
threads: 1
device: cpu
log_every: 100
val_every: 2000
ckpt_every: 0
ckpt_every_minutes: 10
export_dtype: float16
model:
  preset: lite2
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
  final_val_full: true
optim:
  lr: 1.0e-3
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
