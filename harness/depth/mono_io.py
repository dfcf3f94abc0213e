"""Input and output conventions of a user's monocular depth network (shared by the ONNX and TorchScript adapters).

Input: the 8-bit frame ``[H, W]`` is resized to ``input_width x input_height`` (bilinear; ``None``
keeps the frame's size, rounded down to a multiple of ``size_multiple``), scaled by ``scale``
(``1/255`` maps to [0, 1]), repeated to ``channels`` (1 or 3), normalised ``(x - mean) / std`` per
channel, and laid out ``NCHW`` float32 with ``N = 1`` (``layout: nhwc`` for NHWC models).

Output: the first output, any of ``[1, 1, h, w]``, ``[1, h, w]``, ``[1, h, w, 1]`` or ``[h, w]``,
is resized back to ``[H, W]`` (bilinear) and read as ``output``:

* ``depth``: depth = ``output_scale * y`` (metres when the model is metric);
* ``inverse_depth`` or ``disparity`` (monocular networks call inverse depth "disparity"):
  depth = ``output_scale / y`` where ``y > 0``, else ``0`` (invalid).

``is_metric`` says whether that depth is in metres; relative outputs are median-scaled by the
evaluation (:mod:`harness.eval.depth`). Resizing happens in the network's own domain (before
inverting), as the reference evaluations do.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from harness.depth.base import check_image
from harness.errors import HarnessError

OUTPUTS = ("depth", "inverse_depth", "disparity")


@dataclass
class MonoIOConfig:
    """How frames go into the network and what comes out (see the module docstring)."""

    input_width: int | None = None
    """Network input width (pixels); None keeps the frame's width (rounded down to size_multiple)."""
    input_height: int | None = None
    """Network input height (pixels); None keeps the frame's height (rounded down to size_multiple)."""
    size_multiple: int = 1
    """With a native size, round it down to a multiple of this (e.g. 32 for U-Nets)."""
    channels: int = 1
    """1 for a thermal-trained network, 3 to repeat the grey frame for an RGB-trained one."""
    scale: float = 1.0 / 255.0
    """Multiplies the 8-bit values before normalisation."""
    mean: list[float] = field(default_factory=lambda: [0.0])
    """Per-channel mean subtracted after scaling (one value, or one per channel)."""
    std: list[float] = field(default_factory=lambda: [1.0])
    """Per-channel std divided by after the mean (one value, or one per channel)."""
    layout: str = "nchw"
    """nchw or nhwc."""
    output: str = "inverse_depth"
    """What the network returns: depth, inverse_depth or disparity (= inverse depth)."""
    output_scale: float = 1.0
    """depth = output_scale * y (depth) or output_scale / y (inverse depth)."""
    is_metric: bool = False
    """True when the resulting depth is in metres (no median scaling in evaluation)."""

    def __post_init__(self) -> None:
        if self.channels not in (1, 3):
            raise ValueError(f"channels must be 1 or 3, got {self.channels}")
        if self.output not in OUTPUTS:
            raise ValueError(f"output must be one of {', '.join(OUTPUTS)}, got {self.output!r}")
        if self.layout not in ("nchw", "nhwc"):
            raise ValueError(f"layout must be nchw or nhwc, got {self.layout!r}")
        for name in ("mean", "std"):
            v = getattr(self, name)
            v = [float(v)] if isinstance(v, (int, float)) else [float(x) for x in v]
            if len(v) not in (1, self.channels):
                raise ValueError(f"{name} needs 1 or {self.channels} values, got {len(v)}")
            setattr(self, name, v)
        if any(s == 0 for s in self.std):
            raise ValueError("std must not contain 0")
        for name in ("input_width", "input_height"):
            v = getattr(self, name)
            if v is not None and v < 1:
                raise ValueError(f"{name} must be >= 1, got {v}")
        if self.size_multiple < 1:
            raise ValueError(f"size_multiple must be >= 1, got {self.size_multiple}")


def input_size(cfg: MonoIOConfig, height: int, width: int) -> tuple[int, int]:
    """The network's ``(height, width)`` for a frame of ``height x width``."""
    m = cfg.size_multiple
    h = cfg.input_height or max(m, height // m * m)
    w = cfg.input_width or max(m, width // m * m)
    return int(h), int(w)


def preprocess(img_u8: np.ndarray, cfg: MonoIOConfig, what: str = "monocular depth") -> np.ndarray:
    """uint8 [H, W] -> float32 [1, C, h, w] (or [1, h, w, C] for ``nhwc``)."""
    import cv2

    img = check_image(img_u8, what)
    h, w = input_size(cfg, *img.shape)
    x = img.astype(np.float32)
    if (h, w) != img.shape:
        x = cv2.resize(x, (w, h), interpolation=cv2.INTER_LINEAR)
    x = x * np.float32(cfg.scale)
    x = np.repeat(x[None], cfg.channels, axis=0)  # [C, h, w]
    mean = np.asarray(cfg.mean, np.float32).reshape(-1, 1, 1)
    std = np.asarray(cfg.std, np.float32).reshape(-1, 1, 1)
    x = (x - mean) / std
    if cfg.layout == "nhwc":
        x = np.transpose(x, (1, 2, 0))
    return np.ascontiguousarray(x[None], dtype=np.float32)


def postprocess(y: np.ndarray, cfg: MonoIOConfig, height: int, width: int, what: str = "monocular depth") -> np.ndarray:
    """Network output -> depth float32 [height, width] (``0`` invalid); see the module docstring."""
    import cv2

    y = np.asarray(y, dtype=np.float32)
    y = np.squeeze(y)
    if y.ndim != 2:
        raise HarnessError(
            f"{what}: expected one depth map ([1,1,h,w], [1,h,w], [1,h,w,1] or [h,w]), got output shape {list(np.shape(y))}"
        )
    if y.shape != (height, width):
        y = cv2.resize(y, (width, height), interpolation=cv2.INTER_LINEAR)
    if cfg.output == "depth":
        d = cfg.output_scale * y
    else:
        d = np.zeros_like(y)
        ok = np.isfinite(y) & (y > 0)
        d[ok] = cfg.output_scale / y[ok]
    d = np.where(np.isfinite(d) & (d > 0), d, 0.0)
    return d.astype(np.float32)
