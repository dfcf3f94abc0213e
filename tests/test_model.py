"""TIDY network: shapes at odd sizes, preset sizes, options, gradients, FiLM, MAC counting."""

from __future__ import annotations

import pytest
import torch

from tidy.errors import TidyError
from tidy.model import (
    FiLM,
    LayerNorm2d,
    NAFBlock,
    PRESETS,
    TIDY,
    build_model,
    model_complexity,
    set_layernorm_mode,
)


def _randomise(model: torch.nn.Module, seed: int = 0) -> torch.nn.Module:
    """Give the zero-initialised residual scales and FiLM head non-zero values (seeded)."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for m in model.modules():
            if isinstance(m, NAFBlock):
                m.beta.copy_(0.2 * torch.randn(m.beta.shape, generator=g))
                m.gamma.copy_(0.2 * torch.randn(m.gamma.shape, generator=g))
            if isinstance(m, FiLM):
                m.linear.weight.copy_(0.2 * torch.randn(m.linear.weight.shape, generator=g))
                m.linear.bias.copy_(0.2 * torch.randn(m.linear.bias.shape, generator=g))
    return model


@pytest.fixture(scope="module")
def big_models() -> dict[str, TIDY]:
    torch.manual_seed(0)
    return {"paper": build_model("paper").eval(), "base": build_model("base").eval()}


@pytest.mark.parametrize("preset", ["tiny", "lite"])
@pytest.mark.parametrize("shape", [(1, 1, 37, 45), (2, 1, 23, 50), (1, 1, 5, 3)])
def test_small_presets_keep_shape(preset, shape):
    torch.manual_seed(0)
    net = _randomise(build_model(preset)).eval()
    with torch.no_grad():
        y = net(torch.rand(shape))
    assert y.shape == shape
    assert torch.isfinite(y).all()


@pytest.mark.parametrize("preset", ["paper", "base"])
def test_big_presets_keep_shape(big_models, preset):
    with torch.no_grad():
        y = big_models[preset](torch.rand(1, 1, 37, 45))
    assert y.shape == (1, 1, 37, 45)


def test_paper_parameter_count(big_models):
    n = sum(p.numel() for p in big_models["paper"].parameters())
    assert abs(n - 116e6) / 116e6 < 0.01
    assert n == 115_993_028  # width 64, enc [2,2,4,8], middle 12, dec [2,2,2,2], 1 channel, FiLM
    assert sum(p.numel() for p in big_models["base"].parameters()) == 29_162_724


def test_lite_under_budget_at_640x512():
    cx = model_complexity("lite", 512, 640)
    assert cx["macs"] < 1.5e9
    assert cx["params"] == sum(p.numel() for p in build_model("lite").parameters())


def test_macs_of_a_known_network():
    # tiny at 64x64 (DWT -> 32x32), film off; conv MACs = out pixels * out ch * in ch / groups * k * k.
    net = build_model("tiny", film=False)
    macs = model_complexity(net, 64, 64)["macs"]
    hw = 32 * 32
    w = 8
    # NAFBlock per pixel: conv1 c->2c, depthwise 3x3 on 2c, conv3 c->c, conv4 c->2c, conv5 c->c.
    blk = lambda c, px: px * (c * 2 * c + 2 * c * 9 + c * c + c * 2 * c + c * c)  # noqa: E731
    sca = lambda c: c * c  # 1x1 conv on the pooled [c, 1, 1] vector  # noqa: E731
    expect = hw * 4 * w * 9 + hw * w * 4 * 9  # intro + ending
    expect += blk(w, hw) + sca(w) + blk(2 * w, hw / 4) + sca(2 * w)  # encoders
    expect += (hw / 4) * w * 2 * w * 4 + (hw / 16) * 2 * w * 4 * w * 4  # downs (2x2 convs)
    expect += blk(4 * w, hw / 16) + sca(4 * w)  # middle
    expect += (hw / 16) * 4 * w * 8 * w + (hw / 4) * 2 * w * 4 * w  # ups (1x1 to 2c)
    expect += blk(2 * w, hw / 4) + sca(2 * w) + blk(w, hw) + sca(w)  # decoders
    assert macs == int(expect)


@pytest.mark.parametrize(
    "overrides",
    [dict(dwt_levels=0), dict(dwt_levels=2), dict(film=False), dict(global_residual=True),
     dict(plain_levels=1), dict(in_channels=3)],
)
def test_variants_work(overrides):
    torch.manual_seed(0)
    net = _randomise(build_model("tiny", **overrides)).eval()
    c = overrides.get("in_channels", 1)
    x = torch.rand(2, c, 29, 34)
    with torch.no_grad():
        y = net(x)
    assert y.shape == x.shape


def test_dwt_levels_change_the_working_resolution():
    assert build_model("tiny", dwt_levels=0).intro.in_channels == 1
    assert build_model("tiny", dwt_levels=1).intro.in_channels == 4
    assert build_model("tiny", dwt_levels=2).intro.in_channels == 16
    assert build_model("tiny", dwt_levels=2).multiple == 16
    m0 = model_complexity(build_model("tiny", dwt_levels=0, film=False), 64, 64)["macs"]
    m1 = model_complexity(build_model("tiny", dwt_levels=1, film=False), 64, 64)["macs"]
    assert 3.0 < m0 / m1 < 4.5  # the DWT divides the work by about 4 (paper Sec. III-A-1)


def test_global_residual_zero_network_is_identity():
    net = build_model("tiny", global_residual=True, film=False).eval()
    with torch.no_grad():
        net.ending.weight.zero_()
        net.ending.bias.zero_()
        x = torch.rand(1, 1, 21, 30)
        assert torch.allclose(net(x), x, atol=1e-6)


def test_initial_film_is_identity_and_nonzero_head_changes_output():
    torch.manual_seed(0)
    with_film = build_model("tiny").eval()
    torch.manual_seed(0)
    without = build_model("tiny", film=False).eval()
    # Same seed, but FiLM's conv consumes random numbers: copy the shared weights over.
    sd = {k: v for k, v in with_film.state_dict().items() if not k.startswith("film.")}
    without.load_state_dict(sd)
    x = torch.rand(1, 1, 32, 40, generator=torch.Generator().manual_seed(1))
    with torch.no_grad():
        assert torch.allclose(with_film(x), without(x), atol=1e-6)  # gamma = 1, beta = 0 at start
        gamma, beta = with_film.film(x)
        assert torch.equal(gamma, torch.ones_like(gamma)) and torch.equal(beta, torch.zeros_like(beta))
        with_film.film.linear.weight.normal_(0, 0.5, generator=torch.Generator().manual_seed(2))
        y = with_film(x)
    assert (y - without(x)).abs().max() > 1e-3
    # And the modulation depends on the image: two images give two different (gamma, beta).
    g1, _ = with_film.film(x)
    g2, _ = with_film.film(x * 0.3 + 0.5)
    assert (g1 - g2).abs().max() > 1e-4


def test_gradients_flow_to_every_parameter_and_the_input():
    torch.manual_seed(0)
    net = _randomise(build_model("tiny", plain_levels=1)).train()
    x = torch.rand(2, 1, 24, 31, requires_grad=True)
    net(x).square().mean().backward()
    assert x.grad is not None and x.grad.abs().sum() > 0
    for name, p in net.named_parameters():
        assert p.grad is not None and p.grad.abs().sum() > 0, name


def test_fresh_model_gradients_reach_residual_scales():
    # At initialisation beta/gamma are zero (NAFNet); they must still receive gradient.
    torch.manual_seed(0)
    net = build_model("tiny").train()
    net(torch.rand(1, 1, 16, 16)).mean().backward()
    blk = net.encoders[0][0]
    assert blk.beta.grad.abs().sum() > 0 and blk.gamma.grad.abs().sum() > 0


def test_layernorm_forms_are_equal():
    torch.manual_seed(0)
    ln = LayerNorm2d(12)
    with torch.no_grad():
        ln.weight.normal_()
        ln.bias.normal_()
    x = torch.randn(2, 12, 7, 9) * 3 + 1
    y_nchw = ln(x)
    ln.mode = "nhwc"
    y_nhwc = ln(x)
    assert torch.allclose(y_nchw, y_nhwc, atol=1e-5)
    # Normalised over channels: zero mean and unit variance per pixel before the affine part.
    ln2 = LayerNorm2d(12)
    z = ln2(x)
    assert torch.allclose(z.mean(1), torch.zeros(2, 7, 9), atol=1e-5)
    assert torch.allclose(z.var(1, unbiased=False), torch.ones(2, 7, 9), atol=1e-3)


def test_set_layernorm_mode_whole_model_keeps_output():
    torch.manual_seed(0)
    net = _randomise(build_model("tiny")).eval()
    x = torch.rand(1, 1, 19, 26)
    with torch.no_grad():
        a = net(x)
        b = set_layernorm_mode(net, "nhwc")(x)
    assert torch.allclose(a, b, atol=1e-5)
    with pytest.raises(TidyError, match="nchw"):
        set_layernorm_mode(net, "bogus")


def test_clamp_flag():
    torch.manual_seed(0)
    net = _randomise(build_model("tiny", clamp=True, global_residual=True)).eval()
    with torch.no_grad():
        net.ending.bias.fill_(5.0)
        y = net(torch.rand(1, 1, 16, 16))
    assert y.min() >= 0.0 and y.max() <= 1.0


def test_errors_are_one_line_tidy_errors():
    with pytest.raises(TidyError, match="unknown model preset 'huge'"):
        build_model("huge")
    with pytest.raises(TidyError, match="bad override"):
        build_model("tiny", widht=3)
    with pytest.raises(TidyError, match="same length"):
        TIDY(enc_blocks=[1, 1], dec_blocks=[1])
    with pytest.raises(TidyError, match=r"expects \[B, 1, H, W\]"):
        build_model("tiny")(torch.rand(1, 3, 8, 8))
    with pytest.raises(TidyError, match="dwt_levels"):
        build_model("tiny", dwt_levels=3)


def test_presets_are_plain_data(big_models):
    for name, kw in PRESETS.items():
        assert all(isinstance(v, (int, bool, list, str)) for v in kw.values()), name
        net = big_models[name] if name in big_models else build_model(name)
        assert {k: net.config[k] for k in kw} == kw


# ------------------------------------------------------------------ v2 options


def test_strip_context_and_deep_film_start_as_the_identity():
    from tidy.model import DeepFiLM, StripContext

    x = torch.randn(2, 8, 12, 20)
    assert torch.equal(StripContext(c=8)(x), x)
    gamma, beta = DeepFiLM(in_channels=1, width=8)(torch.rand(2, 1, 64, 80))
    assert torch.equal(gamma, torch.ones_like(gamma)) and torch.equal(beta, torch.zeros_like(beta))


def _randomised(model):
    g = torch.Generator().manual_seed(0)
    with torch.no_grad():
        for p in model.parameters():
            p.add_(0.1 * torch.randn(p.shape, generator=g))
    return model.eval()


def test_strip_context_sees_the_whole_column():
    """With StripContext, a change at the bottom of column 30 moves the top rows of column 30 far
    more than those of column 10 (the column's own mean). Without it, a small network reaches the
    top rows only through the global channel attention, which moves every column alike."""
    from tidy.model import TIDY

    def column_selectivity(strip: bool) -> float:
        torch.manual_seed(0)
        m = _randomised(TIDY(width=8, enc_blocks=[1], middle_blocks=1, dec_blocks=[1], film=False, strip=strip))
        x = torch.rand(1, 1, 128, 64)
        x2 = x.clone()
        x2[0, 0, -4:, 30] += 0.5  # the bottom of column 30
        with torch.no_grad():
            d = (m(x2) - m(x))[0, 0, :16].abs()
        return float(d[:, 30].mean() / d[:, 10].mean())

    assert column_selectivity(False) < 2.0
    assert column_selectivity(True) > 3.0  # StripContext carries the change up the whole column


def test_v2_options_enter_the_config_only_when_set():
    from tidy.model import TIDY

    assert "strip" not in TIDY(width=8, enc_blocks=[1], middle_blocks=1, dec_blocks=[1]).config
    m = TIDY(width=8, enc_blocks=[1], middle_blocks=1, dec_blocks=[1], strip=True, film_mode="deep")
    assert m.config["strip"] is True and m.config["film_mode"] == "deep"
    m2 = TIDY(**m.config)
    assert sum(p.numel() for p in m2.parameters()) == sum(p.numel() for p in m.parameters())
    with pytest.raises(TidyError, match="film_mode"):
        TIDY(film_mode="mlp")


def test_export_form_keeps_the_v2_options_exact():
    from tidy.export import export_form
    from tidy.model import TIDY

    torch.manual_seed(0)
    m = _randomised(TIDY(width=16, dwt_levels=2, enc_blocks=[1, 1], middle_blocks=1, dec_blocks=[1, 1],
                         plain_levels=2, strip=True, film_mode="deep"))
    x = torch.rand(1, 1, 67, 83)
    with torch.no_grad():
        torch.testing.assert_close(export_form(m)(x), m(x), atol=1e-5, rtol=0)
