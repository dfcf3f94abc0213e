# TIDY-lite v2, training stage 5 (not shipped): a fine-tune of stage 4 that balances its Gaussian
# weight against the column patterns: from stage 4's mix, the Gaussian share down to 0.28, the wide
# pattern family up to 0.50 and the stripe family to 0.07; 256-px crops of batch 4 as stage 4, a
# gentler peak lr (1.2e-4). The held-out families (tidy/noise/heldout.py) stay unseen; selection
# is on val_presets.
# init_from is stage 4's checkpoint, which lives in the git history only; the model card says how
# to restore it (`git log --all -- train_state/lite2_s4/last.pt` finds its commit).
# Resume this stage from train_state/lite2_s5/last.pt (see train_state/README.md).
#   OMP_WAIT_POLICY=PASSIVE tidy train --config configs/train_lite2_s5.yaml --out runs/train/lite2_s5
name: lite2_s5
seed: 4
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
  init_from: train_state/lite2_s4/last.pt
data:
  clean_dirs: [../shared/data/thermal/clean/roadscene, ../shared/data/thermal/clean/infrared100]
  crop: 256
  batch_size: 4
  noise_mix: {wide8: 0.50, raw16: 0.10, stripe8: 0.07, gaussian: 0.28, clean: 0.05}
  wide8: {strength: [0.01, 4.0]}
  flips: true
  tone_source: noisy
  num_workers: 0
  val_presets: [gaussian15, stripes, indoor_severe, gaussian2, wide8]
  val_crop: 256
  val_max_files: 12
  final_val_full: false
optim:
  lr: 1.2e-4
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
