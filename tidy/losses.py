"""Differentiable training losses of TIDY (paper Sec. III-B): PSNR loss, WE loss, WDSI loss.

Inputs are batched images ``[B, C, H, W]`` (normally ``C = 1``) in ``[0, 1]``, float32 or float64,
on any device. :func:`wavelet_entropy_loss` and :func:`wdsi_loss` return one value per sample
(``[B]``; with ``C > 1`` the per-channel values are averaged) and equal :func:`tidy.metrics.wavelet_entropy`
and :func:`tidy.metrics.wdsi` to 1e-6 in float64 on non-degenerate images; small epsilons keep them
and their gradients finite on flat crops, where they return ~0 (within 1e-5) instead of the
metric's exact 0.

The paper's figure applies WE/WDSI to the predicted wavelet coefficients; since the Haar transform
is orthonormal and exact, re-transforming the reconstructed prediction (what these functions do)
gives the same coefficients.

Net loss (paper Eq. L_net): ``L = L_PSNR + lambda_WE * WE + lambda_WDSI * WDSI`` with ``J = 3``,
``lambda_WE = 0.2``, ``lambda_WDSI = 0.4`` -- see :class:`TidyLoss` for the two readings.

Example:
    >>> import torch
    >>> pred, target = torch.rand(2, 1, 64, 64), torch.rand(2, 1, 64, 64)
    >>> total, parts = TidyLoss()(pred, target)
    >>> sorted(parts)
    ['psnr_loss', 'total', 'wdsi', 'we']
"""

from __future__ import annotations

import math

import torch
from torch import nn

from tidy.errors import TidyError
from tidy.metrics import check_levels
from tidy.wavelets import wavedec2

#: Added to denominators, inside the log of the entropy and inside the WDSI square root. Small
#: enough that the losses match the numpy metrics to 1e-6 on real [0, 1] images, large enough
#: that a flat crop yields finite (zero) gradients instead of NaN.
EPS = 1e-12

MODES = ("prediction", "target_distance")


def _check(x: torch.Tensor, name: str = "input") -> None:
    if not isinstance(x, torch.Tensor):
        raise TypeError(f"{name}: expected a torch.Tensor, got {type(x).__name__}")
    if x.dim() != 4:
        raise TidyError(f"{name}: expected a batch [B, C, H, W], got shape {tuple(x.shape)}")
    if not x.is_floating_point():
        raise TidyError(f"{name}: expected a floating-point tensor, got {x.dtype}")


def psnr_loss(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """NAFNet's PSNR loss: ``mean_b (10 / ln 10) * ln(MSE_b + 1e-8)``, a scalar.

    For data in ``[0, 1]`` this is ``-PSNR`` in dB (averaged over the batch), so it is negative by
    design and minimising it maximises PSNR; the ``1e-8`` caps it at -80 dB for a perfect match.
    """
    _check(pred, "pred")
    _check(target, "target")
    if pred.shape != target.shape:
        raise TidyError(f"pred shape {tuple(pred.shape)} does not match target shape {tuple(target.shape)}")
    mse = (pred - target).pow(2).mean(dim=(1, 2, 3))
    return (10.0 / math.log(10.0)) * torch.log(mse + 1e-8).mean()


def _detail_bands(x: torch.Tensor, levels: int, name: str):
    _check(x, name)
    check_levels(x.shape[-2], x.shape[-1], levels, name)
    return wavedec2(x, int(levels))[1]


def wavelet_entropy_loss(x: torch.Tensor, levels: int = 3, gamma: float = 1.0) -> torch.Tensor:
    """Wavelet Entropy (paper Eq. WE) per sample, ``[B, C, H, W] -> [B]``, differentiable.

    Same definition as :func:`tidy.metrics.wavelet_entropy`: per level the L1 masses of cH, cV, cD
    normalised to a 3-bin distribution, its entropy, the mean over levels divided by ``log 3``,
    then the power ``gamma`` (not given in the paper; default 1). A flat sample gives 0.
    """
    details = _detail_bands(x, levels, "x")
    ent = []
    for bands in details:
        m = torch.stack([b.abs().sum(dim=(-2, -1)) for b in bands], dim=-1)  # [B, C, 3]
        p = m / (m.sum(dim=-1, keepdim=True) + EPS)
        ent.append(-(p * torch.log(p + EPS)).sum(dim=-1))  # [B, C]
    we = torch.stack(ent, dim=0).mean(dim=0) / math.log(3.0)
    if gamma != 1.0:
        we = we.clamp_min(EPS) ** gamma  # clamp: d/dx x^gamma is infinite at 0 for gamma < 1
    return we.mean(dim=1)


def _stripe_ratio(band: torch.Tensor, dim: int) -> torch.Tensor:
    """``std(mean of band along dim) / std(band)`` over the last two axes, ``[B, C, h, w] -> [B, C]``.

    Computed as ``sqrt(var_means / (var + EPS) + EPS)`` so the square root never sees 0.
    """
    var = band.var(dim=(-2, -1), unbiased=False)
    var_means = band.mean(dim=dim).var(dim=-1, unbiased=False)
    return torch.sqrt(var_means / (var + EPS) + EPS)


def wdsi_loss(x: torch.Tensor, levels: int = 3) -> torch.Tensor:
    """Wavelet Directional Stripe Index (paper Eqs. WDSI_h, WDSI_v, WDSI) per sample, ``[B]``.

    Same definition as :func:`tidy.metrics.wdsi`: per level ``sigma(mu_row(cH)) / sigma(cH)``
    (mean along each row of cH, std across rows: row stripes) and ``sigma(mu_col(cV)) / sigma(cV)``
    (mean down each column of cV, std across columns: column stripes), half their sum, mean over
    levels; population standard deviations. A flat sample gives ~1e-6.
    """
    details = _detail_bands(x, levels, "x")
    per_level = [0.5 * (_stripe_ratio(cH, dim=-1) + _stripe_ratio(cV, dim=-2)) for cH, cV, _ in details]
    return torch.stack(per_level, dim=0).mean(dim=0).mean(dim=1)


class TidyLoss(nn.Module):
    """TIDY's net loss (paper Eq. L_net): ``L_PSNR + lambda_we * WE + lambda_wdsi * WDSI``.

    Two readings of the WE/WDSI terms (the paper does not say which it trained with):

    * ``mode="prediction"`` (default, the paper's literal form): the batch means of
      ``WE(pred)`` and ``WDSI(pred)``. This pushes every prediction towards lower entropy and
      stripe index, also where the clean target itself has texture with high WE.
    * ``mode="target_distance"``: the batch means of ``|WE(pred) - WE(target)|`` and
      ``|WDSI(pred) - WDSI(target)|`` (target values without gradient), which asks the prediction
      to look as noise-free as the clean image and so does not over-smooth clean texture.

    ``forward(pred, target)`` takes ``[B, C, H, W]`` in ``[0, 1]`` and returns ``(total, parts)``:
    the scalar loss to back-propagate and a dict of floats ``psnr_loss``, ``we``, ``wdsi``
    (the terms before weighting) and ``total``.

    Args:
        lambda_we: weight of the WE term (paper: 0.2).
        lambda_wdsi: weight of the WDSI term (paper: 0.4).
        levels: Haar levels ``J`` (paper: 3).
        gamma: WE power transform (not given in the paper; default 1).
        mode: ``"prediction"`` or ``"target_distance"``.
    """

    def __init__(self, lambda_we: float = 0.2, lambda_wdsi: float = 0.4, levels: int = 3,
                 gamma: float = 1.0, mode: str = "prediction") -> None:
        super().__init__()
        if mode not in MODES:
            raise TidyError(f"unknown TidyLoss mode {mode!r}; choose one of {', '.join(MODES)}")
        if int(levels) != levels or levels < 1:
            raise TidyError(f"levels must be an integer >= 1, got {levels}")
        self.lambda_we = float(lambda_we)
        self.lambda_wdsi = float(lambda_wdsi)
        self.levels = int(levels)
        self.gamma = float(gamma)
        self.mode = mode

    def forward(self, pred: torch.Tensor, target: torch.Tensor) -> tuple[torch.Tensor, dict[str, float]]:
        l_psnr = psnr_loss(pred, target)
        zero = pred.new_zeros(())
        we, wd = zero, zero
        if self.lambda_we:
            we_b = wavelet_entropy_loss(pred, self.levels, self.gamma)
            if self.mode == "target_distance":
                with torch.no_grad():
                    we_t = wavelet_entropy_loss(target, self.levels, self.gamma)
                we_b = (we_b - we_t).abs()
            we = we_b.mean()
        if self.lambda_wdsi:
            wd_b = wdsi_loss(pred, self.levels)
            if self.mode == "target_distance":
                with torch.no_grad():
                    wd_t = wdsi_loss(target, self.levels)
                wd_b = (wd_b - wd_t).abs()
            wd = wd_b.mean()
        total = l_psnr + self.lambda_we * we + self.lambda_wdsi * wd
        parts = {
            "psnr_loss": float(l_psnr.detach()),
            "we": float(we.detach()),
            "wdsi": float(wd.detach()),
            "total": float(total.detach()),
        }
        return total, parts

    def extra_repr(self) -> str:
        return (f"lambda_we={self.lambda_we}, lambda_wdsi={self.lambda_wdsi}, levels={self.levels}, "
                f"gamma={self.gamma}, mode={self.mode!r}")
