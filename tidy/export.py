"""Export a TIDY model to ONNX with dynamic height and width (opset 18).

The legacy TorchScript exporter (``torch.onnx.export(..., dynamo=False)`` with ``dynamic_axes``)
is used: it needs only ``onnx``, handles the data-dependent padding of :class:`tidy.model.TIDY`
as shape arithmetic in the graph, and gives one graph valid for any ``[B, C, H, W]``. During
export every :class:`tidy.model.LayerNorm2d` is switched to its channels-last ``F.layer_norm`` form,
which becomes a single ``LayerNormalization`` node instead of about ten small ops (same numbers;
faster in onnxruntime, see bench/README.md). The model's modes are restored afterwards.

The file is written under a temporary name beside ``path`` and renamed, so a failed export never
leaves a half-written model behind.

Example:
    >>> from tidy.model import build_model
    >>> export_onnx(build_model("tiny"), "/tmp/tiny.onnx")  # doctest: +SKIP
"""

from __future__ import annotations

import os
import tempfile
import warnings
from pathlib import Path

from tidy.errors import TidyError

__all__ = ["export_onnx"]


def export_onnx(
    model,
    path: str | os.PathLike,
    opset: int = 18,
    *,
    nhwc_layernorm: bool = True,
    sample_hw: tuple[int, int] = (61, 83),
) -> Path:
    """Export ``model`` (``[B, C, H, W] -> [B, C, H, W]``) to ``path``; returns the path.

    Input name ``"image"``, output name ``"denoised"``; batch, height and width are dynamic.
    ``nhwc_layernorm`` exports the norms as ``LayerNormalization`` nodes. ``sample_hw`` is the
    size of the tracing input; the graph works for any size (the model always emits its Pad node
    while exporting).
    """
    import torch

    from tidy.model import LayerNorm2d

    path = Path(path)
    if not path.parent.is_dir():
        raise TidyError(f"tidy/export.py: output folder {path.parent} does not exist")
    in_ch = int(getattr(model, "in_channels", 1))
    norms = [m for m in model.modules() if isinstance(m, LayerNorm2d)]
    old_modes = [m.mode for m in norms]
    was_training = model.training
    model.eval()
    if nhwc_layernorm:
        for m in norms:
            m.mode = "nhwc"
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        dummy = torch.rand(1, in_ch, int(sample_hw[0]), int(sample_hw[1]))
        with torch.no_grad(), warnings.catch_warnings():
            warnings.simplefilter("ignore")  # tracer / deprecation warnings about the legacy exporter
            torch.onnx.export(
                model,
                (dummy,),
                tmp,
                opset_version=opset,
                input_names=["image"],
                output_names=["denoised"],
                dynamic_axes={"image": {0: "batch", 2: "height", 3: "width"},
                              "denoised": {0: "batch", 2: "height", 3: "width"}},
                do_constant_folding=True,
                dynamo=False,
            )
        os.replace(tmp, path)
    except Exception as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, TidyError):
            raise
        raise TidyError(f"tidy/export.py: ONNX export to {path} failed: {exc}") from exc
    finally:
        for m, mode in zip(norms, old_modes):
            m.mode = mode
        model.train(was_training)
    return path
