# The shipped CPU model: the `lite` preset trained on a shared 2-core CPU with a wall-clock
# budget. The cosine schedule runs on the time clock, so it anneals fully by the end of
# max_minutes whatever speed the machine gives (steps are capped by max_steps).
# threads: 1 on purpose: on 2 cores shared with other jobs, OpenMP threads spin-wait on
# descheduled partners and 2 threads run a step far slower than 1; set 2 on a quiet machine.
#   OMP_WAIT_POLICY=PASSIVE tidy train --config configs/train_lite.yaml --out /work/train_runs/lite
# Resume after an interruption (continues the schedule's clock from the checkpoint):
#   tidy train --config configs/train_lite.yaml --out /work/train_runs/lite --resume /work/train_runs/lite/last.pt
name: lite
seed: 0
max_steps: 60000
max_minutes: 105
threads: 1
device: cpu
log_every: 50
val_every: 1000
ckpt_every: 0
ckpt_every_minutes: 10
export_dtype: float16
model:
  preset: lite
data:
  clean_dirs: [../shared/data/thermal/clean/roadscene, ../shared/data/thermal/clean/infrared100]
  crop: 128
  batch_size: 8
  noise_mix: {raw16: 0.5, stripe8: 0.3, gaussian: 0.15, clean: 0.05}
  flips: true
  tone_source: noisy
  num_workers: 0
  val_presets: [gaussian15, stripes, indoor_severe]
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
