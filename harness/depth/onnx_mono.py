"""``onnx-mono``: a user's monocular depth network from an ONNX file, run with onnxruntime.

Input and output conventions (size, normalisation, channels, depth vs inverse depth) are the
:class:`~harness.depth.mono_io.MonoIOConfig` fields. The model's first input takes the frame and its
first output is the map; other inputs are not supported (one-line error).

Pipeline use::

    - name: depth
      params: {estimator: onnx-mono, params: {path: models/thermal_depth.onnx, channels: 3,
               mean: [0.45], std: [0.225], output: disparity, input_width: 640, input_height: 256}}
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from harness.depth.base import DepthEstimator
from harness.depth.mono_io import MonoIOConfig, postprocess, preprocess
from harness.errors import HarnessError


@dataclass
class OnnxMonoConfig(MonoIOConfig):
    """:class:`MonoIOConfig` plus the model file and onnxruntime providers."""

    path: str = ""
    """The .onnx file."""
    providers: list[str] = field(default_factory=lambda: ["CPUExecutionProvider"])
    """onnxruntime execution providers, in order of preference."""
    threads: int = 0
    """Intra-op threads (0: onnxruntime's default)."""


class OnnxMonoDepth(DepthEstimator):
    """Monocular depth from an ONNX model (see the module docstring)."""

    name = "onnx-mono"
    Config = OnnxMonoConfig

    def __init__(self, config: OnnxMonoConfig) -> None:
        super().__init__(config)
        path = Path(config.path).expanduser()
        if not config.path:
            raise HarnessError("onnx-mono: give the model file (params: path)")
        if not path.is_file():
            raise HarnessError(f"{path}: no such ONNX model file (onnx-mono)")
        import onnxruntime as ort

        opts = ort.SessionOptions()
        if config.threads:
            opts.intra_op_num_threads = int(config.threads)
        try:
            self.session = ort.InferenceSession(str(path), sess_options=opts, providers=list(config.providers))
        except Exception as exc:  # noqa: BLE001 - onnxruntime raises its own untyped errors
            raise HarnessError(f"{path}: onnxruntime cannot load the model ({str(exc).splitlines()[0]})") from None
        inputs = self.session.get_inputs()
        if len(inputs) != 1:
            raise HarnessError(f"{path}: onnx-mono needs a model with one input, this one has {len(inputs)}")
        self.input_name = inputs[0].name
        self.path = path

    def estimate(self, left, right, camera, stereo):
        x = preprocess(left, self.config, "onnx-mono")
        try:
            y = self.session.run(None, {self.input_name: x})[0]
        except Exception as exc:  # noqa: BLE001
            raise HarnessError(
                f"{self.path}: inference failed on input {list(x.shape)} ({str(exc).splitlines()[0]}); "
                f"check input_width/input_height/channels/layout"
            ) from None
        return postprocess(y, self.config, *np.shape(left), what=f"{self.path}")
