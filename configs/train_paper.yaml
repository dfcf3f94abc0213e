# The paper's recipe (Sec. IV-A "Implementation Detail") for a GPU: the `paper` preset
# (width 64, enc [2,2,4,8], middle 12, dec [2,2,2,2], ~116M parameters), 80k iterations,
# batch 8, AdamW lr 1e-3, cosine annealing over the first 40k iterations (then held at
# eta_min), loss = PSNR + 0.2 WE + 0.4 WDSI (J = 3). Unstated in the paper, taken from NAFNet:
# betas (0.9, 0.9), weight decay 0, eta_min 1e-7, gradient-norm clip 0.01; crop 256 (NAFNet SIDD).
#   tidy train --config configs/train_paper.yaml --out runs/train/paper
#   torchrun --nproc_per_node 4 -m tidy.cli train --config configs/train_paper.yaml   (batch is per GPU)
name: paper
seed: 0
max_steps: 80000
max_minutes: null
threads: 8
device: auto
amp: false
log_every: 100
val_every: 5000
ckpt_every: 5000
ckpt_every_minutes: 30
export_dtype: float16
model:
  preset: paper
data:
  clean_dirs: [../shared/data/thermal/clean/roadscene, ../shared/data/thermal/clean/infrared100]
  paired_dirs: []          # add SCaN-TIR-layout folders here (and a `paired` weight in noise_mix)
  synthetic_frames: 0
  crop: 256
  batch_size: 8
  noise_mix: {raw16: 0.5, stripe8: 0.3, gaussian: 0.15, clean: 0.05}
  flips: true
  tone_source: noisy
  num_workers: 6
  val_crop: null
  val_max_files: null
optim:
  lr: 1.0e-3
  betas: [0.9, 0.9]
  weight_decay: 0.0
  eta_min: 1.0e-7
  schedule: cosine
  cosine_steps: 40000
  schedule_clock: steps
  grad_clip: 0.01
loss:
  lambda_we: 0.2
  lambda_wdsi: 0.4
  levels: 3
  gamma: 1.0
  mode: prediction
