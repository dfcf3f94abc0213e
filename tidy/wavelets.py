"""Orthonormal Haar DWT / IDWT as fixed-kernel convolutions (paper Sec. III-A-1, Eq. 1).

Conventions follow PyWavelets (``pywt.dwt2`` / ``pywt.wavedec2`` with ``'haar'``):

* ``dwt2(x) -> (cA, (cH, cV, cD))``. ``cH`` is the *horizontal-detail* band: low-pass along the
  width, high-pass along the height, so **row stripes** (a constant offset per row) show in ``cH``;
  ``cV`` is the vertical-detail band where **column stripes** show; ``cD`` the diagonal band.
* ``wavedec2(x, level) -> (cA, [(cH, cV, cD) per level, coarsest first])``.

For a 2x2 block ``[[a, b], [c, d]]``::

    cA = (a + b + c + d) / 2      cH = (a + b - c - d) / 2
    cV = (a - b + c - d) / 2      cD = (a - b - c + d) / 2

The transform is orthonormal, so the IDWT is the transposed convolution with the same kernel.
Odd heights/widths are padded by repeating the last row/column, which is exactly PyWavelets'
default ``'symmetric'`` extension for the 2-tap Haar filter; the reconstruction is cropped back
(pass ``size=``), so ``waverec2(wavedec2(x), size=x.shape[-2:])`` returns ``x`` exactly.

Everything is differentiable, batched (``[B, C, H, W]`` or ``[H, W]`` / ``[C, H, W]``), works on
CPU and CUDA in float32/float64, and exports to ONNX (plain Conv / ConvTranspose / Pad nodes, no
custom autograd functions).

Example:
    >>> import torch
    >>> x = torch.rand(2, 1, 37, 50)
    >>> cA, details = wavedec2(x, level=3)
    >>> torch.allclose(waverec2((cA, details), size=x.shape[-2:]), x, atol=1e-6)
    True
"""

from __future__ import annotations

from typing import Sequence

import torch
import torch.nn.functional as F
from torch import nn

Bands = tuple[torch.Tensor, torch.Tensor, torch.Tensor]

# Rows: cA, cH, cV, cD; each a 2x2 kernel over [[a, b], [c, d]].
_HAAR = (
    ((0.5, 0.5), (0.5, 0.5)),
    ((0.5, 0.5), (-0.5, -0.5)),
    ((0.5, -0.5), (0.5, -0.5)),
    ((0.5, -0.5), (-0.5, 0.5)),
)


def haar_kernel(dtype: torch.dtype = torch.float32, device: torch.device | str | None = None) -> torch.Tensor:
    """The analysis kernel, shape ``[4, 1, 2, 2]`` (bands cA, cH, cV, cD)."""
    return torch.tensor(_HAAR, dtype=dtype, device=device).unsqueeze(1)


def _as_4d(x: torch.Tensor) -> tuple[torch.Tensor, int]:
    if not isinstance(x, torch.Tensor):
        raise TypeError(f"expected a torch.Tensor, got {type(x).__name__}")
    if x.dim() not in (2, 3, 4):
        raise ValueError(f"expected [H, W], [C, H, W] or [B, C, H, W], got shape {tuple(x.shape)}")
    if not x.is_floating_point():
        raise TypeError(f"expected a floating-point tensor, got {x.dtype}")
    nd = x.dim()
    while x.dim() < 4:
        x = x.unsqueeze(0)
    return x, nd


def _restore(t: torch.Tensor, nd: int) -> torch.Tensor:
    while t.dim() > nd:
        t = t.squeeze(0)
    return t


def dwt_stack(x: torch.Tensor) -> torch.Tensor:
    """Level-1 Haar DWT stacked on channels: ``[B, C, H, W] -> [B, 4C, ceil(H/2), ceil(W/2)]``.

    The channel layout is band-major: ``[cA (C channels), cH (C), cV (C), cD (C)]``; for the usual
    single-channel image that is ``[cA, cH, cV, cD]``.
    """
    if x.dim() != 4:
        raise ValueError(f"dwt_stack expects [B, C, H, W], got shape {tuple(x.shape)}")
    b, c, h, w = x.shape
    ph, pw = h % 2, w % 2
    if ph or pw:
        x = F.pad(x, (0, pw, 0, ph), mode="replicate")
    y = F.conv2d(x.reshape(b * c, 1, h + ph, w + pw), haar_kernel(x.dtype, x.device), stride=2)
    # [B*C, 4, h2, w2] -> [B, C, 4, h2, w2] -> [B, 4, C, h2, w2] -> [B, 4C, h2, w2]
    h2, w2 = y.shape[-2:]
    return y.reshape(b, c, 4, h2, w2).transpose(1, 2).reshape(b, 4 * c, h2, w2)


def idwt_stack(y: torch.Tensor, size: Sequence[int] | None = None) -> torch.Tensor:
    """Inverse of :func:`dwt_stack`: ``[B, 4C, h, w] -> [B, C, 2h, 2w]`` (cropped to ``size``)."""
    if y.dim() != 4 or y.shape[1] % 4:
        raise ValueError(f"idwt_stack expects [B, 4C, h, w], got shape {tuple(y.shape)}")
    b, c4, h2, w2 = y.shape
    c = c4 // 4
    y = y.reshape(b, 4, c, h2, w2).transpose(1, 2).reshape(b * c, 4, h2, w2)
    x = F.conv_transpose2d(y, haar_kernel(y.dtype, y.device), stride=2).reshape(b, c, 2 * h2, 2 * w2)
    if size is not None:
        x = x[..., : int(size[0]), : int(size[1])]
    return x


def dwt2(x: torch.Tensor) -> tuple[torch.Tensor, Bands]:
    """Single-level 2D Haar DWT, ``(cA, (cH, cV, cD))``, each ``[..., ceil(H/2), ceil(W/2)]``."""
    x4, nd = _as_4d(x)
    c = x4.shape[1]
    y = dwt_stack(x4)
    parts = [_restore(y[:, i * c : (i + 1) * c], nd) for i in range(4)]
    return parts[0], (parts[1], parts[2], parts[3])


def idwt2(cA: torch.Tensor, details: Bands, size: Sequence[int] | None = None) -> torch.Tensor:
    """Single-level inverse; ``size=(H, W)`` crops the padded reconstruction back."""
    cH, cV, cD = details
    a4, nd = _as_4d(cA)
    bands = [a4] + [_as_4d(t)[0] for t in (cH, cV, cD)]
    shapes = {tuple(t.shape) for t in bands}
    if len(shapes) != 1:
        raise ValueError(f"idwt2 bands must share one shape, got {sorted(shapes)}")
    return _restore(idwt_stack(torch.cat(bands, dim=1), size), nd)


def wavedec2(x: torch.Tensor, level: int = 1) -> tuple[torch.Tensor, list[Bands]]:
    """Multi-level Haar DWT in PyWavelets' layout: ``(cA_J, [(cH_J, cV_J, cD_J), ..., (cH_1, cV_1, cD_1)])``.

    Odd sizes at any level are extended as PyWavelets' ``'symmetric'`` mode does.
    """
    if level < 1:
        raise ValueError(f"level must be >= 1, got {level}")
    details: list[Bands] = []
    a = x
    for _ in range(level):
        a, d = dwt2(a)
        details.append(d)
    return a, details[::-1]


def waverec2(coeffs: tuple[torch.Tensor, list[Bands]], size: Sequence[int] | None = None) -> torch.Tensor:
    """Inverse of :func:`wavedec2`. Intermediate levels are cropped to the next level's detail
    shape (as PyWavelets does); ``size=(H, W)`` crops the final image to the original size."""
    a, details = coeffs
    for i, d in enumerate(details):
        if a.shape[-2:] != d[0].shape[-2:]:
            a = a[..., : d[0].shape[-2], : d[0].shape[-1]]
        nxt = size if i == len(details) - 1 else None
        a = idwt2(a, d, nxt)
    return a


class HaarDWT(nn.Module):
    """``nn.Module`` around :func:`dwt_stack`: ``[B, C, H, W] -> [B, 4C, ceil(H/2), ceil(W/2)]``."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return dwt_stack(x)


class HaarIDWT(nn.Module):
    """``nn.Module`` around :func:`idwt_stack`: ``[B, 4C, h, w] -> [B, C, 2h, 2w]``."""

    def forward(self, y: torch.Tensor) -> torch.Tensor:
        return idwt_stack(y)
