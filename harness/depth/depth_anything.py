"""``depth-anything``: a Depth Anything (V1/V2) checkpoint from a local folder, through ``transformers``.

Works only when the ``transformers`` package is installed and ``checkpoint`` is a local folder in
the Hugging Face layout (``config.json``, weights, ``preprocessor_config.json``). It never downloads:
loading uses ``local_files_only=True`` with ``HF_HUB_OFFLINE=1``, and anything missing is a one-line
:class:`HarnessError` instead.

The grey thermal frame is repeated to three channels and prepared by the checkpoint's own image
processor. Output convention from the checkpoint's ``config.depth_estimation_type``:
``relative`` checkpoints return relative *inverse* depth (larger = nearer), inverted here and
median-scaled by the evaluation; ``metric`` ones return metres. ``output`` overrides it.
"""

from __future__ import annotations

import importlib.util
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.depth.base import DepthEstimator, check_image
from harness.errors import HarnessError


@dataclass
class DepthAnythingConfig:
    """Where the checkpoint is and how to read its output."""

    checkpoint: str = ""
    """Local folder of a Hugging Face Depth Anything checkpoint (never downloaded)."""
    device: str = "cpu"
    """torch device."""
    output: str = "auto"
    """auto (from the checkpoint's depth_estimation_type), inverse_depth or depth."""


def _require_transformers() -> None:
    if importlib.util.find_spec("transformers") is None:
        raise HarnessError(
            "depth-anything needs the 'transformers' package (pip install 'tidy-harness[depth-anything]'); it is not installed"
        )


class DepthAnything(DepthEstimator):
    """Depth Anything by local checkpoint path (see the module docstring)."""

    name = "depth-anything"
    Config = DepthAnythingConfig

    def __init__(self, config: DepthAnythingConfig) -> None:
        super().__init__(config)
        if config.output not in ("auto", "inverse_depth", "depth"):
            raise HarnessError(f"depth-anything: output must be auto, inverse_depth or depth, got {config.output!r}")
        _require_transformers()
        if not config.checkpoint:
            raise HarnessError("depth-anything: give a local checkpoint folder (params: checkpoint); nothing is downloaded")
        path = Path(config.checkpoint).expanduser()
        if not (path / "config.json").is_file():
            raise HarnessError(f"{path}: not a local Hugging Face checkpoint folder (no config.json); nothing is downloaded")
        os.environ.setdefault("HF_HUB_OFFLINE", "1")
        import torch
        from transformers import AutoImageProcessor, AutoModelForDepthEstimation

        try:
            self.processor = AutoImageProcessor.from_pretrained(str(path), local_files_only=True)
            self.model = AutoModelForDepthEstimation.from_pretrained(str(path), local_files_only=True).eval()
        except (OSError, ValueError) as exc:
            raise HarnessError(f"{path}: cannot load the Depth Anything checkpoint ({str(exc).splitlines()[0]})") from None
        self.device = torch.device(config.device)
        self.model.to(self.device)
        kind = getattr(self.model.config, "depth_estimation_type", "relative")
        self.output = config.output if config.output != "auto" else ("depth" if kind == "metric" else "inverse_depth")
        self.path = path

    @property
    def is_metric(self) -> bool:
        return self.output == "depth"

    def estimate(self, left, right, camera, stereo):
        import torch

        img = check_image(left, "depth-anything")
        rgb = np.repeat(img[..., None], 3, axis=2)
        inputs = self.processor(images=rgb, return_tensors="pt").to(self.device)
        with torch.inference_mode():
            pred = self.model(**inputs).predicted_depth  # [1, h, w]
            pred = torch.nn.functional.interpolate(pred[:, None], size=img.shape, mode="bicubic", align_corners=False)
        y = pred[0, 0].float().cpu().numpy()
        if self.output == "depth":
            d = y
        else:
            d = np.zeros_like(y)
            ok = y > 0
            d[ok] = 1.0 / y[ok]
        return np.where(np.isfinite(d) & (d > 0), d, 0.0).astype(np.float32)
