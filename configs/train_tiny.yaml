# Tiny run for tests and smoke checks: seconds on a CPU.
name: tiny
seed: 0
max_steps: 20
threads: 2
device: cpu
log_every: 5
val_every: 10
ckpt_every_minutes: null
export_dtype: float32
model:
  preset: tiny
data:
  crop: 32
  batch_size: 2
  val_crop: 64
  val_max_files: 2
  final_val_full: false
optim:
  lr: 1.0e-3
  grad_clip: 0.01
