"""Training TIDY: the config (:mod:`tidy.train.config`), the checkpoint and weights formats
(:mod:`tidy.train.checkpoint`) and the loop (:mod:`tidy.train.loop`).

The recipe follows the paper (Sec. IV-A "Implementation Detail": AdamW, lr 1e-3, cosine annealing
over the first half of the iterations, batch 8, 80k iterations; loss L_net =
L_PSNR + lambda_WE * WE + lambda_WDSI * WDSI, Sec. III-B) and NAFNet's SIDD recipe where the paper
is silent; :mod:`tidy.train.loop` documents the schedule, resume and DDP.
"""

from tidy.train.checkpoint import (CHECKPOINT_FORMAT, WEIGHTS_FORMAT, atomic_save, export_weights, load_checkpoint,
                                   load_model)
from tidy.train.config import (DataConfig, LossConfig, ModelConfig, OptimConfig, TrainConfig, config_from_dict,
                               load_config, resolve_path)
from tidy.train.loop import TrainResult, evaluate, learning_rate, train

__all__ = [
    "CHECKPOINT_FORMAT", "WEIGHTS_FORMAT", "DataConfig", "LossConfig", "ModelConfig", "OptimConfig", "TrainConfig",
    "TrainResult", "atomic_save", "config_from_dict", "evaluate", "export_weights", "learning_rate", "load_checkpoint",
    "load_config", "load_model", "resolve_path", "train",
]
