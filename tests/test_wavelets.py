"""Haar DWT/IDWT against PyWavelets, exact reconstruction, gradients, devices and dtypes."""

from __future__ import annotations

import numpy as np
import pytest
import pywt
import torch

from tidy.wavelets import HaarDWT, HaarIDWT, dwt2, dwt_stack, idwt2, idwt_stack, wavedec2, waverec2


def _max_err(ours, ref):
    a, details = ours
    errs = [np.abs(a.numpy() - ref[0]).max()]
    for d, r in zip(details, ref[1:]):
        errs += [np.abs(t.numpy() - rr).max() for t, rr in zip(d, r)]
    return max(errs)


@pytest.mark.parametrize("shape", [(64, 64), (37, 50), (33, 17), (8, 9)])
@pytest.mark.parametrize("level", [1, 2, 3])
def test_matches_pywavelets_random(shape, level, rng):
    x = rng.random(shape)
    ref = pywt.wavedec2(x, "haar", level=level)
    ours = wavedec2(torch.from_numpy(x), level)
    assert len(ours[1]) == level
    assert _max_err(ours, ref) < 1e-5
    rec = waverec2(ours, size=shape)
    assert rec.shape == shape
    assert torch.allclose(rec, torch.from_numpy(x), atol=1e-12)


@pytest.mark.parametrize("level", [1, 2, 3])
def test_matches_pywavelets_real_image(real_clean_image, level):
    x = real_clean_image.astype(np.float64) / 255.0
    x = x[:511, :639]  # odd sizes on a real frame
    ref = pywt.wavedec2(x, "haar", level=level)
    ours = wavedec2(torch.from_numpy(x).float(), level)
    assert _max_err(ours, ref) < 1e-5
    rec = waverec2(ours, size=x.shape)
    assert np.abs(rec.numpy() - x).max() < 1e-5


def test_band_orientation_row_and_column_stripes():
    """Row stripes land in cH, column stripes in cV (PyWavelets' naming)."""
    h, w = 32, 32
    rows = torch.zeros(h, w)
    rows[::2] = 1.0  # alternating rows
    cols = rows.T.clone()
    _, (cH, cV, cD) = dwt2(rows)
    assert cH.abs().sum() > 0 and cV.abs().sum() == 0 and cD.abs().sum() == 0
    _, (cH, cV, cD) = dwt2(cols)
    assert cV.abs().sum() > 0 and cH.abs().sum() == 0 and cD.abs().sum() == 0


def test_orthonormal_energy_preserved(rng):
    x = torch.from_numpy(rng.standard_normal((3, 2, 16, 24)))
    y = dwt_stack(x)
    assert y.shape == (3, 8, 8, 12)
    assert torch.allclose((x**2).sum(), (y**2).sum())
    assert torch.allclose(idwt_stack(y), x, atol=1e-12)


def test_stack_layout_is_band_major():
    x = torch.rand(1, 2, 8, 8, dtype=torch.float64)
    y = dwt_stack(x)
    a0, (h0, _, _) = dwt2(x[:, :1])
    a1, _ = dwt2(x[:, 1:])
    assert torch.allclose(y[:, 0:1], a0) and torch.allclose(y[:, 1:2], a1)
    assert torch.allclose(y[:, 2:3], h0)


def test_gradients_flow():
    x = torch.rand(2, 1, 15, 22, dtype=torch.float64, requires_grad=True)
    a, d = wavedec2(x, 2)
    loss = a.square().sum() + sum(t.abs().sum() for band in d for t in band)
    loss.backward()
    assert x.grad is not None and torch.isfinite(x.grad).all() and x.grad.abs().sum() > 0
    assert torch.autograd.gradcheck(lambda t: idwt2(*dwt2(t), size=t.shape[-2:]), (x[:1, :, :5, :7].detach().requires_grad_(),))


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_dtypes_kept(dtype):
    x = torch.rand(1, 1, 10, 10, dtype=dtype)
    assert dwt_stack(x).dtype == dtype and idwt_stack(dwt_stack(x)).dtype == dtype


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
def test_cuda_matches_cpu():
    x = torch.rand(2, 1, 33, 40)
    y = dwt_stack(x.cuda()).cpu()
    assert torch.allclose(y, dwt_stack(x), atol=1e-6)


def test_bad_input_messages():
    with pytest.raises(ValueError, match=r"\[B, C, H, W\]"):
        dwt_stack(torch.rand(4, 4))
    with pytest.raises(TypeError, match="floating-point"):
        dwt2(torch.zeros(4, 4, dtype=torch.uint8))
    with pytest.raises(ValueError, match="level"):
        wavedec2(torch.rand(8, 8), 0)


def test_onnx_export_roundtrip(tmp_path):
    import onnxruntime as ort

    class RoundTrip(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.dwt, self.idwt = HaarDWT(), HaarIDWT()

        def forward(self, x):
            return self.idwt(self.dwt(x) * 1.5)

    path = tmp_path / "haar.onnx"
    x = torch.rand(1, 1, 24, 32)
    torch.onnx.export(RoundTrip(), (x,), str(path), dynamo=False, input_names=["x"], output_names=["y"],
                      dynamic_axes={"x": {2: "h", 3: "w"}, "y": {2: "h", 3: "w"}}, opset_version=17)
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    x2 = torch.rand(1, 1, 40, 48)
    (y,) = sess.run(None, {"x": x2.numpy()})
    assert np.allclose(y, 1.5 * x2.numpy(), atol=1e-5)
