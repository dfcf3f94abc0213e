"""Export a TIDY model to ONNX with dynamic height and width (opset 18).

The legacy TorchScript exporter (``torch.onnx.export(..., dynamo=False)`` with ``dynamic_axes``)
is used: it needs only ``onnx``, handles the data-dependent padding of :class:`tidy.model.TIDY`
as shape arithmetic in the graph, and gives one graph valid for any ``[B, C, H, W]``.

What is exported is :func:`export_form` of the model, a copy rewritten into an equal but faster
graph: every :class:`tidy.model.LayerNorm2d` in its channels-last ``F.layer_norm`` form (one
``LayerNormalization`` node instead of about ten small ops), SimpleGate's channel split folded
into split convolutions (no ``Slice`` nodes and layout reorders), and ``1x1 conv + PixelShuffle``
as one ``ConvTranspose``, and FiLM's full-resolution conv + global pool in closed form (the
pooled conv output is linear in the image). The model passed in is not changed.

The file is written under a temporary name beside ``path`` and renamed, so a failed export never
leaves a half-written model behind.

Example:
    >>> from tidy.model import build_model
    >>> export_onnx(build_model("tiny"), "/tmp/tiny.onnx")  # doctest: +SKIP
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

from tidy.errors import TidyError
from tidy.fileio import atomic_path

__all__ = ["export_onnx", "export_form"]


def _split_conv(conv, parts: int = 2):
    """Split a conv along its output channels into ``parts`` convs (same weights, same numbers)."""
    from torch import nn

    out = conv.out_channels // parts
    groups = conv.groups // parts if conv.groups > 1 else 1
    in_ch = conv.in_channels // parts if conv.groups > 1 else conv.in_channels
    convs = []
    for k in range(parts):
        c = nn.Conv2d(in_ch, out, conv.kernel_size, stride=conv.stride, padding=conv.padding,
                      groups=groups, bias=conv.bias is not None)
        c.weight.data.copy_(conv.weight.data[k * out : (k + 1) * out])
        if conv.bias is not None:
            c.bias.data.copy_(conv.bias.data[k * out : (k + 1) * out])
        convs.append(c)
    return convs


def _split_block(block):
    """A :class:`tidy.model.NAFBlock` with SimpleGate's channel split moved into the weights.

    ``SimpleGate(dw(conv1(x)))`` becomes ``dw_a(conv1_a(x)) * dw_b(conv1_b(x))`` and
    ``SimpleGate(conv4(x))`` becomes ``conv4_a(x) * conv4_b(x)``: the same function, but no
    channel ``Slice`` (and no layout reorder around it) in the ONNX graph.
    """
    from torch import nn

    class _SplitNAFBlock(nn.Module):
        def __init__(self, b) -> None:
            super().__init__()
            self.norm1, self.norm2, self.sca, self.conv3, self.conv5 = b.norm1, b.norm2, b.sca, b.conv3, b.conv5
            self.beta, self.gamma = b.beta, b.gamma
            a1, b1 = _split_conv(b.conv1)
            # The depthwise conv's first half of channels reads conv1's first half, and so on.
            a2, b2 = _split_conv(b.conv2)
            self.branch_a = nn.Sequential(a1, a2)
            self.branch_b = nn.Sequential(b1, b2)
            self.ffn_a, self.ffn_b = _split_conv(b.conv4)

        def forward(self, inp):
            x = self.norm1(inp)
            x = self.branch_a(x) * self.branch_b(x)
            x = self.conv3(x * self.sca(x))
            y = inp + x * self.beta
            x = self.norm2(y)
            x = self.conv5(self.ffn_a(x) * self.ffn_b(x))
            return y + x * self.gamma

    return _SplitNAFBlock(block)


def _shuffle_as_convtranspose(up):
    """``Conv1x1(c -> 2c, no bias) + PixelShuffle(2)`` as the equal ``ConvTranspose2d(c, c/2, 2, stride 2)``.

    PixelShuffle maps input channel ``4 o + 2 i + j`` to output channel ``o`` at offset ``(i, j)``,
    so the transposed-conv weight is ``W[4 o + 2 i + j, c] -> Wt[c, o, i, j]``.
    """
    from torch import nn

    conv = up[0]
    c, c2 = conv.in_channels, conv.out_channels // 4
    ct = nn.ConvTranspose2d(c, c2, 2, stride=2, bias=False)
    ct.weight.data.copy_(conv.weight.data.reshape(c2, 2, 2, c).permute(3, 0, 1, 2))
    return ct


def _fast_film(film):
    """FiLM with ``mean(conv3x3(x))`` computed in closed form instead of a full-resolution conv.

    The conditioner has no nonlinearity between its conv and the global average pool, so the
    pooled feature is linear in the image: ``b + (1/HW) sum_k w_k S_k`` where ``S_k`` is the sum of
    the zero-padded image shifted by tap ``k`` over the H x W window, i.e. the image sum minus the
    first/last row and column that the shift pushes out, plus the corner counted twice. That costs
    a row-sum and a column-sum pass of the 1-channel image instead of writing a ``width``-channel
    full-resolution tensor. Same numbers to float rounding.
    """
    import torch
    from torch import nn

    class _FastFiLM(nn.Module):
        def __init__(self, f) -> None:
            super().__init__()
            if tuple(f.conv.kernel_size) != (3, 3) or tuple(f.conv.padding) != (1, 1) or f.conv.stride != (1, 1):
                raise TidyError("tidy/export.py: FiLM fast form needs a 3x3, stride-1, padding-1 conv")
            self.weight = f.conv.weight  # [width, C, 3, 3]
            self.bias = f.conv.bias
            self.linear = f.linear

        def forward(self, img):
            h, w = img.shape[-2], img.shape[-1]
            rs = img.sum(-1)  # [B, C, H]
            cs = img.sum(-2)  # [B, C, W]
            t = rs.sum(-1)
            rf, rl, cf, cl = rs[..., 0], rs[..., -1], cs[..., 0], cs[..., -1]
            # Tap (ki, kj) reads rows 0..H-2 (ki=0), all (ki=1) or 1..H-1 (ki=2); columns likewise.
            s = torch.stack([
                t - rl - cl + img[..., -1, -1], t - rl, t - rl - cf + img[..., -1, 0],
                t - cl, t, t - cf,
                t - rf - cl + img[..., 0, -1], t - rf, t - rf - cf + img[..., 0, 0],
            ], dim=-1)  # [B, C, 9]
            pooled = torch.einsum("bck,ock->bo", s, self.weight.flatten(2)) / (h * w)
            if self.bias is not None:
                pooled = pooled + self.bias
            g, beta = self.linear(pooled).chunk(2, dim=1)
            return (1.0 + g)[:, :, None, None], beta[:, :, None, None]

    return _FastFiLM(film)


def export_form(model, *, nhwc_layernorm: bool = True, rewrite: bool = True):
    """A copy of a :class:`tidy.model.TIDY` rewritten into the form that runs fastest in onnxruntime.

    Numerically the same function (to float rounding): LayerNorm2d in its ``nhwc`` form
    (one ``LayerNormalization`` node), SimpleGate splits folded into split convolutions,
    ``1x1 conv + PixelShuffle`` up-sampling as one ``ConvTranspose``, and FiLM's conv + pool in
    closed form (:func:`_fast_film`). ``rewrite=False`` keeps the
    modules as they are and only sets the LayerNorm form. The original model is untouched.
    """
    import copy

    from torch import nn

    from tidy.model import NAFBlock, set_layernorm_mode

    m = copy.deepcopy(model).eval()
    set_layernorm_mode(m, "nhwc" if nhwc_layernorm else "nchw")
    if not rewrite:
        return m
    for mod in list(m.modules()):
        if isinstance(mod, nn.Sequential):
            for j, b in enumerate(mod):
                if isinstance(b, NAFBlock):
                    mod[j] = _split_block(b)
    if getattr(m, "film", None) is not None and type(m.film).__name__ == "FiLM":
        m.film = _fast_film(m.film)  # DeepFiLM is nonlinear and already strided: kept as it is
    if hasattr(m, "ups"):
        for i, up in enumerate(m.ups):
            if isinstance(up, nn.Sequential) and isinstance(up[-1], nn.PixelShuffle):
                m.ups[i] = _shuffle_as_convtranspose(up)
    return m


def export_onnx(
    model,
    path: str | os.PathLike,
    opset: int = 18,
    *,
    nhwc_layernorm: bool = True,
    fast_form: bool = True,
    sample_hw: tuple[int, int] = (61, 83),
) -> Path:
    """Export ``model`` (``[B, C, H, W] -> [B, C, H, W]``) to ``path``; returns the path.

    Input name ``"image"``, output name ``"denoised"``; batch, height and width are dynamic.
    ``fast_form`` exports :func:`export_form` of the model (same numbers, faster graph);
    ``nhwc_layernorm`` exports the norms as ``LayerNormalization`` nodes. ``sample_hw`` is the
    size of the tracing input; the graph works for any size (the model always emits its Pad node
    while exporting).
    """
    import torch

    path = Path(path)
    if not path.parent.is_dir():
        raise TidyError(f"tidy/export.py: output folder {path.parent} does not exist")
    in_ch = int(getattr(model, "in_channels", 1))
    net = export_form(model, nhwc_layernorm=nhwc_layernorm, rewrite=fast_form)
    try:
        with atomic_path(path) as tmp:
            dummy = torch.rand(1, in_ch, int(sample_hw[0]), int(sample_hw[1]))
            with torch.no_grad(), warnings.catch_warnings():
                warnings.simplefilter("ignore")  # tracer / deprecation warnings about the legacy exporter
                torch.onnx.export(
                    net,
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
    except Exception as exc:
        if isinstance(exc, TidyError):
            raise
        raise TidyError(f"tidy/export.py: ONNX export to {path} failed: {exc}") from exc
    return path
