# TIDY-lite v2, training stage 4 (not shipped): a fine-tune of stage 3 (the shipped lite2.pt) aimed
# at Gaussian noise and the real stripe-noisy images: from stage 3's mix, twice the Gaussian share
# (0.18 -> 0.35, sigma U(2, 30)), 256-px crops of batch 4 (a stripe a few columns wide is seen over
# more rows), a lower peak lr for a fine-tune. The held-out families (tidy/noise/heldout.py) stay
# unseen; selection is on val_presets.
# Its final checkpoint, train_state/lite2_s4/last.pt, lives in the git history only (the model card
# says how to restore it); stage 5 continues from it.
#   OMP_WAIT_POLICY=PASSIVE tidy train --config configs/train_lite2_s4.yaml --out runs/train/lite2_s4
name: lite2_s4
seed: 3
max_steps: 200000
max_minutes: 105
threads: 1
device: cpu
log_every: 100
val_every: 2000
ckpt_every: 0
ckpt_every_minutes: 10
export_dtype: float16
model:
  preset: lite2
  init_from: train_state/lite2_s3/last.pt
data:
  clean_dirs: [../shared/data/thermal/clean/roadscene, ../shared/data/thermal/clean/infrared100]
  crop: 256
  batch_size: 4
  noise_mix: {wide8: 0.45, raw16: 0.10, stripe8: 0.05, gaussian: 0.35, clean: 0.05}
  wide8: {strength: [0.01, 4.0]}
  flips: true
  tone_source: noisy
  num_workers: 0
  val_presets: [gaussian15, stripes, indoor_severe, gaussian2, wide8]
  val_crop: 256
  val_max_files: 12
  final_val_full: false
optim:
  lr: 2.0e-4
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
