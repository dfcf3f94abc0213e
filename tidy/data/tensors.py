"""An 8- or 16-bit image as the network's input tensor: float32 ``[1, H, W]`` in [0, 1]."""

from __future__ import annotations

import numpy as np
import torch


def to_tensor(img_u8: np.ndarray) -> torch.Tensor:
    """uint8 (/255) or uint16 (/65535) ``[H, W]`` -> float32 ``[1, H, W]``."""
    if img_u8.dtype == np.uint8:
        x = img_u8.astype(np.float32) / 255.0
    else:
        x = img_u8.astype(np.float32) / 65535.0
    return torch.from_numpy(x)[None]
