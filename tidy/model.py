"""The TIDY network: Haar DWT encoder -> FiLM-conditioned NAFNet -> Haar IDWT decoder (paper Sec. III-A).

Data flow for an input ``x`` of shape ``[B, C, H, W]`` (float, nominally in [0, 1])::

    x --pad to a multiple of 2**dwt_levels * 2**len(enc_blocks) (replicate)--> xp
    z  = DWT^j(xp)                          [B, 4^j C, H/2^j, W/2^j]   (Eq. 1, tidy.wavelets)
    f  = intro_conv3x3(z)                   [B, width, ...]
    f  = gamma * f + beta                   (Eq. 2, FiLM; gamma, beta [B, width, 1, 1] from x)
    f  = NAFNet U-Net(f)                    encoders / middle / decoders with additive skips
    zh = ending_conv3x3(f) (+ z if global_residual)
    y  = IDWT^j(zh) cropped to [H, W]

NAFNet parts follow Chen et al. (ECCV 2022): each :class:`NAFBlock` is LayerNorm2d (eps 1e-6) ->
1x1 conv c->2c -> 3x3 depthwise -> SimpleGate -> simplified channel attention -> 1x1 conv, added
with a zero-initialised scale ``beta``; then LayerNorm2d -> 1x1 c->2c -> SimpleGate -> 1x1, added
with a zero-initialised scale ``gamma``. All convolutions carry a bias. Down-sampling is a 2x2
stride-2 conv doubling the channels; up-sampling a 1x1 conv (no bias) to 2c followed by
PixelShuffle(2), halving the channels.

FiLM parametrisation (a deliberate difference from the authors' release, which applies
``scale * x + bias`` directly): the linear head predicts ``(g, beta)`` and the modulation is
``(1 + g) * x + beta`` with the head's weight and bias zero-initialised, so at initialisation FiLM
is exactly the identity (gamma = 1, beta = 0) and the network starts as a plain NAFNet. The paper's
Eq. 2 ``gamma * x + beta`` holds with ``gamma = 1 + g``; the two forms are the same function class.
The conditioner sees the *original* (unpadded) noisy image: conv3x3(C, width) -> global average
pool -> Linear(width, 2 * width).

The output is not clamped (training wants the unclamped value); pass ``clamp=True`` for inference
or let the caller clamp.

Example:
    >>> import torch
    >>> net = build_model("tiny")
    >>> net(torch.rand(1, 1, 37, 45)).shape
    torch.Size([1, 1, 37, 45])
"""

from __future__ import annotations

from typing import Any, Sequence

import torch
import torch.nn.functional as F
from torch import nn

from tidy.errors import TidyError
from tidy.wavelets import dwt_stack, idwt_stack

__all__ = [
    "LayerNorm2d",
    "SimpleGate",
    "NAFBlock",
    "FiLM",
    "DeepFiLM",
    "StripContext",
    "TIDY",
    "PRESETS",
    "build_model",
    "model_complexity",
    "set_layernorm_mode",
]


class LayerNorm2d(nn.Module):
    """Layer normalisation over the channel axis of ``[B, C, H, W]`` (NAFNet's LayerNorm2d, eps 1e-6).

    Two numerically equivalent forms: ``mode="nchw"`` (mean/variance over dim 1, NAFNet's formula;
    the default for training) and ``mode="nhwc"`` (permute to channels-last and call
    ``F.layer_norm``, which exports to a single ONNX ``LayerNormalization`` node). Switch all norms
    of a model with :func:`set_layernorm_mode`.
    """

    def __init__(self, channels: int, eps: float = 1e-6) -> None:
        super().__init__()
        self.weight = nn.Parameter(torch.ones(channels))
        self.bias = nn.Parameter(torch.zeros(channels))
        self.channels = int(channels)  # a Python int, so the ONNX tracer keeps the normalised shape static
        self.eps = eps
        self.mode = "nchw"

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.mode == "nhwc":
            y = F.layer_norm(x.permute(0, 2, 3, 1), (self.channels,), self.weight, self.bias, self.eps)
            return y.permute(0, 3, 1, 2)
        mu = x.mean(1, keepdim=True)
        var = (x - mu).pow(2).mean(1, keepdim=True)
        y = (x - mu) / torch.sqrt(var + self.eps)
        return self.weight.view(1, -1, 1, 1) * y + self.bias.view(1, -1, 1, 1)


def set_layernorm_mode(model: nn.Module, mode: str) -> nn.Module:
    """Set every :class:`LayerNorm2d` in ``model`` to ``"nchw"`` or ``"nhwc"``; returns ``model``."""
    if mode not in ("nchw", "nhwc"):
        raise TidyError(f"tidy/model.py: LayerNorm2d mode must be 'nchw' or 'nhwc', got {mode!r}")
    for m in model.modules():
        if isinstance(m, LayerNorm2d):
            m.mode = mode
    return model


class SimpleGate(nn.Module):
    """Split the channels in two halves and multiply them: ``[B, 2C, H, W] -> [B, C, H, W]``."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        a, b = x.chunk(2, dim=1)
        return a * b


class NAFBlock(nn.Module):
    """NAFNet's nonlinear-activation-free block; keeps ``[B, c, H, W]``.

    ``norm=False`` replaces both LayerNorms by identities (a cheaper block used at full resolution
    by the ``lite`` preset); ``dw_expand`` / ``ffn_expand`` are the channel expansions of the
    depthwise and feed-forward branches (2 in NAFNet).
    """

    def __init__(self, *, c: int, dw_expand: int = 2, ffn_expand: int = 2, norm: bool = True) -> None:
        super().__init__()
        dw = c * dw_expand
        self.conv1 = nn.Conv2d(c, dw, 1, bias=True)
        self.conv2 = nn.Conv2d(dw, dw, 3, padding=1, groups=dw, bias=True)
        self.conv3 = nn.Conv2d(dw // 2, c, 1, bias=True)
        # Simplified channel attention: global average pool + 1x1 conv, multiplied in.
        self.sca = nn.Sequential(nn.AdaptiveAvgPool2d(1), nn.Conv2d(dw // 2, dw // 2, 1, bias=True))
        self.sg = SimpleGate()
        ffn = c * ffn_expand
        self.conv4 = nn.Conv2d(c, ffn, 1, bias=True)
        self.conv5 = nn.Conv2d(ffn // 2, c, 1, bias=True)
        self.norm1 = LayerNorm2d(c) if norm else nn.Identity()
        self.norm2 = LayerNorm2d(c) if norm else nn.Identity()
        self.beta = nn.Parameter(torch.zeros(1, c, 1, 1))
        self.gamma = nn.Parameter(torch.zeros(1, c, 1, 1))

    def forward(self, inp: torch.Tensor) -> torch.Tensor:
        x = self.conv1(self.norm1(inp))
        x = self.sg(self.conv2(x))
        x = self.conv3(x * self.sca(x))
        y = inp + x * self.beta
        x = self.conv5(self.sg(self.conv4(self.norm2(y))))
        return y + x * self.gamma


class FiLM(nn.Module):
    """FiLM conditioner (paper Eq. 2): image ``[B, C, H, W]`` -> ``(gamma, beta)``, each ``[B, width, 1, 1]``.

    conv3x3(C, width) -> global average pool -> Linear(width, 2 * width) -> (g, beta);
    ``gamma = 1 + g``. The linear head is zero-initialised, so FiLM starts as the identity.

    Note (kept as the authors built it): with no nonlinearity between the conv and the pool, the
    pooled feature is linear in the image, ``b + sum_k w_k * mean(image shifted by tap k)``; that
    is the per-channel image mean up to border terms, so (gamma, beta) are in effect an affine
    function of the image's mean and border sums. ``tidy.export`` uses this closed form.
    """

    def __init__(self, *, in_channels: int, width: int) -> None:
        super().__init__()
        self.conv = nn.Conv2d(in_channels, width, 3, padding=1, bias=True)
        self.linear = nn.Linear(width, 2 * width)
        nn.init.zeros_(self.linear.weight)
        nn.init.zeros_(self.linear.bias)

    def forward(self, img: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        h = self.conv(img).mean(dim=(2, 3))
        g, beta = self.linear(h).chunk(2, dim=1)
        return (1.0 + g)[:, :, None, None], beta[:, :, None, None]


class DeepFiLM(nn.Module):
    """A nonlinear FiLM conditioner: image ``[B, C, H, W]`` -> ``(gamma, beta)``, each ``[B, width, 1, 1]``.

    ``conv3x3 stride 4 -> GELU -> conv3x3 stride 2 -> GELU`` then global average *and* standard
    deviation pooling -> ``Linear(2 * width, width) -> GELU -> Linear(width, 2 * width)``. Unlike
    :class:`FiLM` (linear in the image, in effect a function of its mean), it can respond to the
    image's noise level and pattern strength; the strides keep it at 1/16 of the pixels. The last
    layer is zero-initialised, so it also starts as the identity.
    """

    def __init__(self, *, in_channels: int, width: int) -> None:
        super().__init__()
        self.convs = nn.Sequential(
            nn.Conv2d(in_channels, width, 3, stride=4, padding=1, bias=True), nn.GELU(),
            nn.Conv2d(width, width, 3, stride=2, padding=1, bias=True), nn.GELU(),
        )
        self.hidden = nn.Linear(2 * width, width)
        self.linear = nn.Linear(width, 2 * width)
        nn.init.zeros_(self.linear.weight)
        nn.init.zeros_(self.linear.bias)

    def forward(self, img: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        f = self.convs(img)
        mu = f.mean(dim=(2, 3))
        sd = (f - mu[:, :, None, None]).pow(2).mean(dim=(2, 3)).add(1e-6).sqrt()
        h = F.gelu(self.hidden(torch.cat([mu, sd], dim=1)))
        g, beta = self.linear(h).chunk(2, dim=1)
        return (1.0 + g)[:, :, None, None], beta[:, :, None, None]


class StripContext(nn.Module):
    """Column and row context for stripe removal; keeps ``[B, c, H, W]``.

    The feature's column means (over H, ``[B, c, 1, W]``) and row means (over W, ``[B, c, H, 1]``)
    are each filtered by a depthwise 1-D convolution along their own axis (a column's mean against
    its neighbours' is what a column offset is) and a 1x1 mix, then added back broadcast along the
    axis they were pooled over: ``x + col(x) + row(x)``. A 3x3 convolution sees a column only
    locally; this sees the whole column at the cost of two pooling passes and two broadcast adds.
    The 1x1 mixes are zero-initialised, so the module starts as the identity (SkipInit).
    """

    def __init__(self, *, c: int, k: int = 7) -> None:
        super().__init__()
        self.col_dw = nn.Conv2d(c, c, (1, k), padding=(0, k // 2), groups=c, bias=True)
        self.row_dw = nn.Conv2d(c, c, (k, 1), padding=(k // 2, 0), groups=c, bias=True)
        self.col_mix = nn.Conv2d(c, c, 1, bias=True)
        self.row_mix = nn.Conv2d(c, c, 1, bias=True)
        for conv in (self.col_mix, self.row_mix):
            nn.init.zeros_(conv.weight)
            nn.init.zeros_(conv.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        col = self.col_mix(F.gelu(self.col_dw(x.mean(dim=2, keepdim=True))))
        row = self.row_mix(F.gelu(self.row_dw(x.mean(dim=3, keepdim=True))))
        return x + col + row


class TIDY(nn.Module):
    """TIDY denoiser: ``[B, C, H, W]`` float -> ``[B, C, H, W]`` (any H, W; padded and cropped back).

    Keyword-only arguments:
        in_channels: image channels C (1 for thermal).
        width: channels after the intro conv (doubles at each encoder level).
        enc_blocks: NAFBlocks per encoder level (its length is the number of down-samplings).
        middle_blocks: NAFBlocks at the lowest resolution.
        dec_blocks: NAFBlocks per decoder level (same length as ``enc_blocks``).
        dwt_levels: Haar DWT levels before the network (0 disables the DWT: ablation; 1 = paper).
        film: use the FiLM conditioner after the intro conv.
        global_residual: add the input's wavelet coefficients to the prediction (the authors do not).
        dw_expand, ffn_expand: NAFBlock expansions (2 in NAFNet).
        plain_levels: the first ``plain_levels`` resolution levels (encoder level i and the decoder
            level that mirrors it) use NAFBlocks without LayerNorm (cheaper; 0 = NAFNet everywhere).
        film_mode: ``"linear"`` (:class:`FiLM`, the paper's) or ``"deep"`` (:class:`DeepFiLM`).
        strip: add a :class:`StripContext` after FiLM and before the ending conv (full column
            and row statistics at the first level; off in the paper).
        clamp: clamp the output to [0, 1] (off for training).
    """

    def __init__(
        self,
        *,
        in_channels: int = 1,
        width: int = 32,
        enc_blocks: Sequence[int] = (2, 2, 4, 8),
        middle_blocks: int = 12,
        dec_blocks: Sequence[int] = (2, 2, 2, 2),
        dwt_levels: int = 1,
        film: bool = True,
        global_residual: bool = False,
        dw_expand: int = 2,
        ffn_expand: int = 2,
        plain_levels: int = 0,
        film_mode: str = "linear",
        strip: bool = False,
        clamp: bool = False,
    ) -> None:
        super().__init__()
        enc_blocks, dec_blocks = [int(n) for n in enc_blocks], [int(n) for n in dec_blocks]
        if len(enc_blocks) != len(dec_blocks):
            raise TidyError(
                f"tidy/model.py: enc_blocks {enc_blocks} and dec_blocks {dec_blocks} must have the same length"
            )
        if dwt_levels not in (0, 1, 2):
            raise TidyError(f"tidy/model.py: dwt_levels must be 0, 1 or 2, got {dwt_levels}")
        if in_channels < 1 or width < 1 or middle_blocks < 0 or min(enc_blocks + dec_blocks, default=0) < 0:
            raise TidyError("tidy/model.py: in_channels and width must be >= 1 and block counts >= 0")
        if plain_levels < 0:
            raise TidyError(f"tidy/model.py: plain_levels must be >= 0, got {plain_levels}")
        if film_mode not in ("linear", "deep"):
            raise TidyError(f"tidy/model.py: film_mode must be 'linear' or 'deep', got {film_mode!r}")
        self.in_channels = in_channels
        self.dwt_levels = dwt_levels
        self.global_residual = global_residual
        self.clamp = clamp
        self.config: dict[str, Any] = dict(
            in_channels=in_channels, width=width, enc_blocks=enc_blocks, middle_blocks=middle_blocks,
            dec_blocks=dec_blocks, dwt_levels=dwt_levels, film=film, global_residual=global_residual,
            dw_expand=dw_expand, ffn_expand=ffn_expand, plain_levels=plain_levels,
        )
        # Only non-default options enter the config, so older weight files keep matching it.
        if film_mode != "linear":
            self.config["film_mode"] = film_mode
        if strip:
            self.config["strip"] = True
        coeff_ch = in_channels * 4**dwt_levels

        def block(c: int, level: int) -> NAFBlock:
            return NAFBlock(c=c, dw_expand=dw_expand, ffn_expand=ffn_expand, norm=level >= plain_levels)

        self.intro = nn.Conv2d(coeff_ch, width, 3, padding=1, bias=True)
        film_cls = DeepFiLM if film_mode == "deep" else FiLM
        self.film = film_cls(in_channels=in_channels, width=width) if film else None
        self.strip_in = StripContext(c=width) if strip else None
        self.strip_out = StripContext(c=width) if strip else None
        self.encoders = nn.ModuleList()
        self.downs = nn.ModuleList()
        self.ups = nn.ModuleList()
        self.decoders = nn.ModuleList()
        c = width
        for level, n in enumerate(enc_blocks):
            self.encoders.append(nn.Sequential(*[block(c, level) for _ in range(n)]))
            self.downs.append(nn.Conv2d(c, 2 * c, 2, stride=2, bias=True))
            c *= 2
        self.middle = nn.Sequential(*[block(c, len(enc_blocks)) for _ in range(middle_blocks)])
        for i, n in enumerate(dec_blocks):
            level = len(enc_blocks) - 1 - i
            self.ups.append(nn.Sequential(nn.Conv2d(c, 2 * c, 1, bias=False), nn.PixelShuffle(2)))
            c //= 2
            self.decoders.append(nn.Sequential(*[block(c, level) for _ in range(n)]))
        self.ending = nn.Conv2d(width, coeff_ch, 3, padding=1, bias=True)
        self.multiple = 2**dwt_levels * 2 ** len(enc_blocks)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.dim() != 4 or x.shape[1] != self.in_channels:
            raise TidyError(
                f"tidy/model.py: TIDY expects [B, {self.in_channels}, H, W], got shape {tuple(x.shape)}"
            )
        h, w = x.shape[-2], x.shape[-1]
        m = self.multiple
        ph, pw = (m - h % m) % m, (m - w % m) % m
        # While exporting, always emit the Pad node so that the graph pads any H, W correctly.
        pad = bool(ph or pw) or torch.onnx.is_in_onnx_export()
        xp = F.pad(x, (0, pw, 0, ph), mode="replicate") if pad else x
        z = xp
        for _ in range(self.dwt_levels):
            z = dwt_stack(z)
        f = self.intro(z)
        if self.film is not None:
            gamma, beta = self.film(x)
            f = gamma * f + beta
        if self.strip_in is not None:
            f = self.strip_in(f)
        skips = []
        for enc, down in zip(self.encoders, self.downs):
            f = enc(f)
            skips.append(f)
            f = down(f)
        f = self.middle(f)
        for dec, up, skip in zip(self.decoders, self.ups, reversed(skips)):
            f = dec(up(f) + skip)
        if self.strip_out is not None:
            f = self.strip_out(f)
        zh = self.ending(f)
        if self.global_residual:
            zh = zh + z
        for _ in range(self.dwt_levels):
            zh = idwt_stack(zh)
        y = zh[:, :, :h, :w]
        return y.clamp(0.0, 1.0) if self.clamp else y


# Named presets: plain kwargs for TIDY (nerfstudio-style dict of named instances).
PRESETS: dict[str, dict[str, Any]] = {
    # The authors' NAFNet-SIDD-width64 backbone, single channel (about 116M parameters).
    "paper": dict(width=64, enc_blocks=[2, 2, 4, 8], middle_blocks=12, dec_blocks=[2, 2, 2, 2]),
    "base": dict(width=32, enc_blocks=[2, 2, 4, 8], middle_blocks=12, dec_blocks=[2, 2, 2, 2]),
    # Real-time CPU design (bench/model_speed.py times the candidates): width 16 (widths that are
    # not a multiple of 8 run slower in onnxruntime's blocked layout), one block per level, two
    # middle blocks, and LayerNorm only in the middle blocks (plain_levels=3): in onnxruntime a norm
    # is a few memory-bound passes over the feature map, dear beside its arithmetic at the
    # full-resolution levels.
    "lite": dict(width=16, enc_blocks=[1, 1, 1], middle_blocks=2, dec_blocks=[1, 1, 1], plain_levels=3),
    # TIDY-lite v2: a level-2 Haar DWT front (16 bands at a quarter of lite's pixels, so a width-32
    # convolution costs the multiply-adds of a width-16 one at lite's resolution), two encoder levels, the
    # column/row StripContext, the nonlinear DeepFiLM, and a global residual (the network predicts
    # the noise, so leaving a clean frame alone is the easy default).
    "lite2": dict(width=32, dwt_levels=2, enc_blocks=[2, 2], middle_blocks=2, dec_blocks=[1, 1], plain_levels=2,
                  strip=True, film_mode="deep", global_residual=True),
    # For tests: fast on the CPU at any size.
    "tiny": dict(width=8, enc_blocks=[1, 1], middle_blocks=1, dec_blocks=[1, 1]),
}


def build_model(preset: str = "lite", **overrides: Any) -> TIDY:
    """A :class:`TIDY` from a named preset, with keyword overrides (e.g. ``film=False``)."""
    if preset not in PRESETS:
        raise TidyError(f"tidy/model.py: unknown model preset {preset!r}; choose one of {sorted(PRESETS)}")
    kwargs = dict(PRESETS[preset])
    kwargs.update(overrides)
    try:
        return TIDY(**kwargs)
    except TypeError as exc:  # unknown override name
        raise TidyError(f"tidy/model.py: bad override for preset {preset!r}: {exc}") from None


def model_complexity(preset_or_model: str | nn.Module, height: int, width: int) -> dict[str, int]:
    """Parameters and multiply-accumulates of one forward pass on a ``[1, C, height, width]`` image.

    MACs are counted with forward hooks on every ``nn.Conv2d`` and ``nn.Linear``:
    ``out.numel() * in_channels / groups * kh * kw`` for a conv, ``out.numel() * in_features`` for a
    linear layer. Not counted: the fixed Haar DWT/IDWT convolutions (functional, 1 MAC per input
    pixel each), LayerNorm, SimpleGate, channel-attention multiplies, pooling, padding and the
    other elementwise ops (together a few percent of the MACs but many memory-bound passes).
    A preset name is built with its defaults; the forward runs on zeros under ``torch.no_grad``.
    """
    model = build_model(preset_or_model) if isinstance(preset_or_model, str) else preset_or_model
    params = sum(p.numel() for p in model.parameters())
    macs = 0

    def hook(mod: nn.Module, _inp: Any, out: torch.Tensor) -> None:
        nonlocal macs
        if isinstance(mod, nn.Conv2d):
            kh, kw = mod.kernel_size
            macs += out.numel() * (mod.in_channels // mod.groups) * kh * kw
        else:
            macs += out.numel() * mod.in_features

    handles = [m.register_forward_hook(hook) for m in model.modules() if isinstance(m, (nn.Conv2d, nn.Linear))]
    in_ch = getattr(model, "in_channels", 1)
    try:
        with torch.no_grad():
            model(torch.zeros(1, in_ch, int(height), int(width)))
    finally:
        for h in handles:
            h.remove()
    return {"params": int(params), "macs": int(macs)}
