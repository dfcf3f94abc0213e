"""Differentiable PSNR / WE / WDSI losses: agreement with tidy.metrics, gradients, TidyLoss."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from tidy.errors import TidyError
from tidy.losses import TidyLoss, psnr_loss, wavelet_entropy_loss, wdsi_loss
from tidy.metrics import psnr, wavelet_entropy, wdsi


def _batch(*imgs: np.ndarray) -> torch.Tensor:
    return torch.stack([torch.from_numpy(np.asarray(i, dtype=np.float64)) for i in imgs])[:, None]


def _noisy01(img: np.ndarray, sigma255: float, seed: int = 1234) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.clip(img / 255.0 + rng.normal(0, sigma255 / 255.0, img.shape), 0, 1)


# --------------------------------------------------------------------------- agreement with numpy


@pytest.mark.parametrize("levels", [1, 2, 3])
@pytest.mark.parametrize("gamma", [1.0, 2.0, 0.5])
def test_losses_match_numpy_metrics_per_sample(synthetic_image, levels, gamma, rng):
    a = synthetic_image / 255.0
    b = _noisy01(synthetic_image, 8)
    c = np.clip(a + 0.03 * rng.normal(size=a.shape[1])[None, :], 0, 1)  # column stripes
    x = _batch(a, b, c)
    we = wavelet_entropy_loss(x, levels=levels, gamma=gamma)
    wd = wdsi_loss(x, levels=levels)
    assert we.shape == wd.shape == (3,)
    for i, img in enumerate((a, b, c)):
        assert abs(we[i].item() - wavelet_entropy(img, levels=levels, gamma=gamma)) < 1e-6
        assert abs(wd[i].item() - wdsi(img, levels=levels)) < 1e-6


@pytest.mark.parametrize("shape", [(37, 50), (33, 17), (64, 64)])
def test_losses_match_numpy_on_odd_sizes(shape, rng):
    img = rng.random(shape)
    x = _batch(img)
    assert abs(wavelet_entropy_loss(x, levels=1).item() - wavelet_entropy(img, levels=1)) < 1e-6
    assert abs(wdsi_loss(x, levels=1).item() - wdsi(img, levels=1)) < 1e-6


def test_losses_match_numpy_on_real_image(real_clean_image):
    img = real_clean_image / 255.0
    x = _batch(img)
    assert abs(wavelet_entropy_loss(x).item() - wavelet_entropy(img)) < 1e-6
    assert abs(wdsi_loss(x).item() - wdsi(img)) < 1e-6


def test_float32_is_close(synthetic_image):
    img = synthetic_image / 255.0
    x = _batch(img).float()
    assert abs(wavelet_entropy_loss(x).item() - wavelet_entropy(img)) < 1e-4
    assert abs(wdsi_loss(x).item() - wdsi(img)) < 1e-4


def test_channels_are_averaged(rng):
    a, b = rng.random((32, 32)), rng.random((32, 32)) ** 3
    x = torch.from_numpy(np.stack([a, b]))[None]  # [1, 2, H, W]
    assert wdsi_loss(x, levels=2).item() == pytest.approx((wdsi(a, 2) + wdsi(b, 2)) / 2, abs=1e-9)
    assert wavelet_entropy_loss(x, levels=2).item() == pytest.approx(
        (wavelet_entropy(a, 2) + wavelet_entropy(b, 2)) / 2, abs=1e-9)


# ------------------------------------------------------------------------------------- gradients


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_finite_gradients_on_constant_image(dtype):
    x = torch.full((2, 1, 32, 48), 0.5, dtype=dtype, requires_grad=True)
    for fn in (lambda t: wavelet_entropy_loss(t), lambda t: wavelet_entropy_loss(t, gamma=0.5), wdsi_loss):
        x.grad = None
        v = fn(x)
        assert torch.isfinite(v).all() and (v.abs() < 1e-5).all()
        v.sum().backward()
        assert torch.isfinite(x.grad).all()
    x.grad = None
    total, parts = TidyLoss(mode="target_distance")(x, x.detach() * 0.9)
    total.backward()
    assert torch.isfinite(x.grad).all() and all(math.isfinite(v) for v in parts.values())


def test_gradcheck(rng):
    x = torch.from_numpy(rng.random((2, 1, 16, 16))).requires_grad_(True)
    assert torch.autograd.gradcheck(lambda t: wavelet_entropy_loss(t, levels=2), (x,))
    assert torch.autograd.gradcheck(lambda t: wavelet_entropy_loss(t, levels=2, gamma=1.7), (x,))
    assert torch.autograd.gradcheck(lambda t: wdsi_loss(t, levels=2), (x,))
    y = torch.from_numpy(rng.random((2, 1, 16, 16)))
    assert torch.autograd.gradcheck(lambda t: psnr_loss(t, y), (x,))


def _descend(loss_fn, x0: np.ndarray, steps: int = 30, lr: float = 2e-3) -> np.ndarray:
    x = _batch(x0).requires_grad_(True)
    opt = torch.optim.Adam([x], lr=lr)
    for _ in range(steps):
        opt.zero_grad()
        loss_fn(x).sum().backward()
        opt.step()
    return x.detach()[0, 0].numpy()


def test_we_descent_lowers_the_metric_of_a_noisy_image(synthetic_image):
    noisy = _noisy01(synthetic_image, 10)
    before = wavelet_entropy(noisy)
    after = wavelet_entropy(_descend(wavelet_entropy_loss, noisy))
    assert before > 0.99
    assert after < before - 0.05, (before, after)


def test_wdsi_descent_lowers_the_metric_of_a_striped_image(synthetic_image, rng):
    striped = np.clip(synthetic_image / 255.0 + 0.03 * rng.normal(size=synthetic_image.shape[1])[None, :], 0, 1)
    before = wdsi(striped)
    after = wdsi(_descend(wdsi_loss, striped))
    assert before > 0.6
    assert after < before - 0.2, (before, after)


# ------------------------------------------------------------------------------------ PSNR loss


def test_psnr_loss_is_minus_psnr(rng):
    t = rng.random((3, 1, 24, 24))
    p = np.clip(t + rng.normal(0, [0.01, 0.05, 0.1], (24, 24, 3)).transpose(2, 0, 1)[:, None], 0, 1)
    mse = ((p - t) ** 2).mean(axis=(1, 2, 3))
    got = psnr_loss(torch.from_numpy(p), torch.from_numpy(t)).item()
    assert got == pytest.approx(np.mean(10 * np.log10(mse + 1e-8)), abs=1e-9)
    # ... which is -PSNR up to the 1e-8 (4e-4 dB at the smallest MSE here, 1e-4)
    assert got == pytest.approx(-np.mean([psnr(p[i, 0], t[i, 0], data_range=1.0) for i in range(3)]), abs=1e-3)
    assert got < 0  # negative by design
    assert psnr_loss(torch.from_numpy(t), torch.from_numpy(t)).item() == pytest.approx(-80.0)


def test_minimising_psnr_loss_raises_psnr(rng):
    t = torch.from_numpy(rng.random((1, 1, 32, 32)))
    p = (t + 0.1 * torch.from_numpy(rng.normal(size=(1, 1, 32, 32)))).requires_grad_(True)
    before = psnr(p.detach()[0, 0].numpy(), t[0, 0].numpy(), data_range=1.0)
    opt = torch.optim.SGD([p], lr=0.05)
    for _ in range(5):
        opt.zero_grad()
        psnr_loss(p, t).backward()
        opt.step()
    after = psnr(p.detach()[0, 0].numpy(), t[0, 0].numpy(), data_range=1.0)
    assert after > before + 1.0


# -------------------------------------------------------------------------------------- TidyLoss


def test_tidy_loss_prediction_mode_sums_the_terms(synthetic_image):
    target = _batch(synthetic_image / 255.0, synthetic_image / 255.0)
    pred = _batch(_noisy01(synthetic_image, 5, seed=1), _noisy01(synthetic_image, 15, seed=2))
    total, parts = TidyLoss()(pred, target)
    we = wavelet_entropy_loss(pred).mean().item()
    wd = wdsi_loss(pred).mean().item()
    ps = psnr_loss(pred, target).item()
    assert parts["we"] == pytest.approx(we) and parts["wdsi"] == pytest.approx(wd)
    assert parts["psnr_loss"] == pytest.approx(ps)
    assert total.item() == pytest.approx(ps + 0.2 * we + 0.4 * wd)
    assert parts["total"] == pytest.approx(total.item())
    assert set(parts) == {"psnr_loss", "we", "wdsi", "total"}


def test_tidy_loss_target_distance_mode(synthetic_image):
    clean = _batch(synthetic_image / 255.0)
    noisy = _batch(_noisy01(synthetic_image, 10))
    loss = TidyLoss(mode="target_distance")
    _, same = loss(clean, clean)
    assert same["we"] == 0.0 and same["wdsi"] == 0.0
    _, parts = loss(noisy, clean)
    assert parts["we"] == pytest.approx(abs(wavelet_entropy(noisy[0, 0].numpy()) - wavelet_entropy(clean[0, 0].numpy())), abs=1e-6)
    assert parts["wdsi"] == pytest.approx(abs(wdsi(noisy[0, 0].numpy()) - wdsi(clean[0, 0].numpy())), abs=1e-6)


def test_tidy_loss_weights_and_validation(rng):
    p, t = torch.rand(2, 1, 32, 32), torch.rand(2, 1, 32, 32)
    total, parts = TidyLoss(lambda_we=0.0, lambda_wdsi=0.0)(p, t)
    assert total.item() == pytest.approx(parts["psnr_loss"]) and parts["we"] == 0.0
    with pytest.raises(TidyError, match="unknown TidyLoss mode 'distance'; choose one of prediction, target_distance"):
        TidyLoss(mode="distance")
    with pytest.raises(TidyError, match=r"expected a batch \[B, C, H, W\], got shape \(32, 32\)"):
        TidyLoss()(p[0, 0], t[0, 0])
    with pytest.raises(TidyError, match="does not match"):
        psnr_loss(p, t[:, :, :16])
    with pytest.raises(TidyError, match="too small for 3 wavelet levels"):
        wdsi_loss(torch.rand(1, 1, 8, 64))


def test_tidy_loss_descent_cleans_a_noisy_prediction(synthetic_image):
    """A few steps on the image itself under the full loss raise PSNR and lower WE."""
    clean = _batch(synthetic_image / 255.0)
    noisy = _noisy01(synthetic_image, 10)
    x = _batch(noisy).requires_grad_(True)
    opt = torch.optim.Adam([x], lr=2e-3)
    loss = TidyLoss()
    for _ in range(20):
        opt.zero_grad()
        loss(x, clean)[0].backward()
        opt.step()
    out = x.detach()[0, 0].numpy()
    ref = clean[0, 0].numpy()
    assert psnr(out, ref, data_range=1.0) > psnr(noisy, ref, data_range=1.0) + 3.0
    assert wavelet_entropy(out) < wavelet_entropy(noisy)
