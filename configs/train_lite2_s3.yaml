# TIDY-lite v2, training stage 3 (the shipped lite2.pt): a fine-tune of stage 1 aimed at the
# real stripe-noisy images (real_noisy/dls_nuc), whose column patterns reach a few times the
# scene's spread and whose stripes are a few columns wide. So, from stage 1: the wide8 pattern
# strength up to 4x the scene (stage 1's default range stops at 2x), 192-px crops of batch 6 (a
# stripe a few columns wide is seen over more rows), more weight on wide8, a lower peak lr for a
# fine-tune. The held-out families (tidy/noise/heldout.py) stay unseen.
# init_from is where stage 1's command writes its checkpoint (the model card says how to restore
# it from the git history); resume this stage from train_state/lite2_s3/last.pt.
#   OMP_WAIT_POLICY=PASSIVE tidy train --config configs/train_lite2_s3.yaml --out runs/train/lite2_s3
name: lite2_s3
seed: 2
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
  init_from: runs/train/lite2/last.pt
data:
  clean_dirs: [../shared/data/thermal/clean/roadscene, ../shared/data/thermal/clean/infrared100]
  crop: 192
  batch_size: 6
  noise_mix: {wide8: 0.55, raw16: 0.15, stripe8: 0.05, gaussian: 0.18, clean: 0.07}
  wide8: {strength: [0.01, 4.0]}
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
