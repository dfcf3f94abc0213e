"""ONNX export: dynamic H/W, onnxruntime matches torch, the fast export form is the same function."""

from __future__ import annotations

from collections import Counter

import numpy as np
import onnx
import onnxruntime as ort
import pytest
import torch

from tidy.errors import TidyError
from tidy.export import export_form, export_onnx
from tidy.model import FiLM, NAFBlock, build_model


def _randomise(model: torch.nn.Module, seed: int) -> torch.nn.Module:
    """Non-zero residual scales and FiLM head (they start at zero), so every branch shows."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for m in model.modules():
            if isinstance(m, NAFBlock):
                m.beta.copy_(0.2 * torch.randn(m.beta.shape, generator=g))
                m.gamma.copy_(0.2 * torch.randn(m.gamma.shape, generator=g))
            if isinstance(m, FiLM):
                m.linear.weight.copy_(0.2 * torch.randn(m.linear.weight.shape, generator=g))
    return model


@pytest.fixture(scope="module")
def tiny_net() -> torch.nn.Module:
    torch.manual_seed(0)
    # plain_levels=1 so the graph holds both norm-free and LayerNorm blocks.
    return _randomise(build_model("tiny", plain_levels=1), seed=3).eval()


@pytest.fixture(scope="module")
def tiny_onnx(tiny_net, tmp_path_factory):
    path = tmp_path_factory.mktemp("onnx") / "tiny.onnx"
    export_onnx(tiny_net, path)
    return path


def test_export_form_is_the_same_function(tiny_net):
    fast = export_form(tiny_net)
    x = torch.rand(2, 1, 37, 45, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        assert torch.allclose(fast(x), tiny_net(x), atol=1e-5)
    # The original keeps its modules and its training-time LayerNorm form.
    assert all(getattr(m, "mode", "nchw") == "nchw" for m in tiny_net.modules())
    assert any(isinstance(m, torch.nn.PixelShuffle) for m in tiny_net.modules())
    assert not any(isinstance(m, torch.nn.PixelShuffle) for m in fast.modules())


@pytest.mark.parametrize("hw", [(37, 45), (64, 80), (20, 101)])
def test_onnxruntime_matches_torch_at_dynamic_sizes(tiny_net, tiny_onnx, hw):
    sess = ort.InferenceSession(str(tiny_onnx), providers=["CPUExecutionProvider"])
    x = torch.rand(1, 1, *hw, generator=torch.Generator().manual_seed(hw[0]))
    (y,) = sess.run(None, {"image": x.numpy()})
    with torch.no_grad():
        ref = tiny_net(x).numpy()
    assert y.shape == ref.shape == (1, 1, *hw)
    assert np.abs(y - ref).max() < 1e-4


def test_batch_axis_is_dynamic(tiny_net, tiny_onnx):
    sess = ort.InferenceSession(str(tiny_onnx), providers=["CPUExecutionProvider"])
    x = torch.rand(3, 1, 30, 33, generator=torch.Generator().manual_seed(9))
    (y,) = sess.run(None, {"image": x.numpy()})
    assert np.abs(y - tiny_net(x).detach().numpy()).max() < 1e-4


def test_graph_uses_layernormalization_and_no_pixel_shuffle(tiny_onnx):
    ops = Counter(n.op_type for n in onnx.load(str(tiny_onnx)).graph.node)
    # tiny with plain_levels=1: the level-1 encoder/decoder and middle blocks have 2 norms each.
    assert ops["LayerNormalization"] == 6
    assert ops["DepthToSpace"] == 0 and ops["ConvTranspose"] == 3  # 2 up-samplings + the IDWT
    assert ops["ReduceMean"] <= 1  # only FiLM's pooling, no hand-written norm statistics
    inp = onnx.load(str(tiny_onnx)).graph.input[0]
    dims = [d.dim_param or d.dim_value for d in inp.type.tensor_type.shape.dim]
    assert dims == ["batch", 1, "height", "width"]


def test_plain_export_without_rewrites_matches_too(tiny_net, tmp_path):
    path = export_onnx(tiny_net, tmp_path / "plain.onnx", fast_form=False, nhwc_layernorm=False)
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    x = torch.rand(1, 1, 26, 19, generator=torch.Generator().manual_seed(4))
    (y,) = sess.run(None, {"image": x.numpy()})
    assert np.abs(y - tiny_net(x).detach().numpy()).max() < 1e-4
    assert not list(tmp_path.glob("*.tmp"))  # the temporary name is gone


def test_export_to_missing_folder_is_a_tidy_error(tiny_net, tmp_path):
    with pytest.raises(TidyError, match="does not exist"):
        export_onnx(tiny_net, tmp_path / "nope" / "x.onnx")


@pytest.mark.parametrize("hw", [(1, 1), (1, 9), (7, 1), (2, 2), (33, 47)])
def test_closed_form_film_equals_conv_then_pool(tiny_net, hw):
    fast = export_form(tiny_net)
    x = torch.rand(2, 1, *hw, generator=torch.Generator().manual_seed(sum(hw)))
    with torch.no_grad():
        g0, b0 = tiny_net.film(x)
        g1, b1 = fast.film(x)
    assert torch.allclose(g0, g1, atol=1e-6) and torch.allclose(b0, b1, atol=1e-6)
