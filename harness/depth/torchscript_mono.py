"""``torchscript-mono``: a user's monocular depth network from a TorchScript file (``torch.jit.save``).

Same input and output conventions as ``onnx-mono`` (:class:`~harness.depth.mono_io.MonoIOConfig`).
The module is called with one tensor; when it returns a tuple, list or dict, the first element
(or the value of ``output_key``) is the map.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.depth.base import DepthEstimator
from harness.depth.mono_io import MonoIOConfig, postprocess, preprocess
from harness.errors import HarnessError


@dataclass
class TorchScriptMonoConfig(MonoIOConfig):
    """:class:`MonoIOConfig` plus the model file and device."""

    path: str = ""
    """The TorchScript file (.pt / .ts)."""
    device: str = "cpu"
    """torch device (cpu, cuda, cuda:1, ...)."""
    output_key: str = ""
    """When the module returns a dict: the key of the depth map (default: its first value)."""


class TorchScriptMonoDepth(DepthEstimator):
    """Monocular depth from a TorchScript module (see the module docstring)."""

    name = "torchscript-mono"
    Config = TorchScriptMonoConfig

    def __init__(self, config: TorchScriptMonoConfig) -> None:
        super().__init__(config)
        if not config.path:
            raise HarnessError("torchscript-mono: give the model file (params: path)")
        path = Path(config.path).expanduser()
        if not path.is_file():
            raise HarnessError(f"{path}: no such TorchScript file (torchscript-mono)")
        import torch

        try:
            self.device = torch.device(config.device)
            with warnings.catch_warnings():  # torch.jit.load is deprecated in torch >= 2.9, still what users ship
                warnings.simplefilter("ignore", DeprecationWarning)
                self.module = torch.jit.load(str(path), map_location=self.device).eval()
        except (RuntimeError, ValueError) as exc:
            raise HarnessError(f"{path}: cannot load as TorchScript on {config.device} ({str(exc).splitlines()[0]})") from None
        self.path = path

    def _first(self, y):
        if isinstance(y, dict):
            if self.config.output_key:
                if self.config.output_key not in y:
                    raise HarnessError(f"{self.path}: output has no key {self.config.output_key!r}; keys: {', '.join(map(str, y))}")
                return y[self.config.output_key]
            return next(iter(y.values()))
        if isinstance(y, (tuple, list)):
            return y[0]
        return y

    def estimate(self, left, right, camera, stereo):
        import torch

        x = torch.from_numpy(preprocess(left, self.config, "torchscript-mono")).to(self.device)
        try:
            with torch.inference_mode():
                y = self._first(self.module(x))
        except RuntimeError as exc:
            raise HarnessError(
                f"{self.path}: inference failed on input {list(x.shape)} ({str(exc).splitlines()[0]}); "
                f"check input_width/input_height/channels/layout"
            ) from None
        return postprocess(y.detach().float().cpu().numpy(), self.config, *np.shape(left), what=f"{self.path}")
