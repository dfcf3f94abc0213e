# Paper ablation (Tab. ablation): no Wavelet Entropy loss (lambda_we 0).
# All five ablation configs (train_ablation_*.yaml) share one small, equal budget: the `lite`
# preset, seed 0, 2000 steps of batch 8 on 96x96 crops, cosine on the step clock, the same data
# stream (sample i is a function of (seed, i) only) and the same held-out validation. Only the
# named component differs (nodwt runs the network at full resolution, so it takes longest).
#   tidy train --config configs/train_ablation_nowe.yaml --out runs/train/ablation_nowe
name: ablation_nowe
seed: 0
max_steps: 2000
max_minutes: null
threads: 1
device: auto
log_every: 50
val_every: 500
ckpt_every_minutes: 10
export_dtype: float32
model:
  preset: lite
  overrides: {}
data:
  clean_dirs: [../shared/data/thermal/clean/roadscene, ../shared/data/thermal/clean/infrared100]
  crop: 96
  batch_size: 8
  noise_mix: {raw16: 0.5, stripe8: 0.3, gaussian: 0.15, clean: 0.05}
  val_crop: 256
  val_max_files: 12
  final_val_full: true
optim:
  lr: 1.0e-3
  schedule: cosine
  schedule_clock: steps
  grad_clip: 0.01
loss:
  lambda_we: 0.0
  lambda_wdsi: 0.4
  levels: 3
  mode: prediction
