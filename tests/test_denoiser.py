"""tidy.Denoiser: dtype/shape round trips, backends, 16-bit paths, errors, weights files.

A randomly initialised ``tiny`` model saved in the weights format in a temp folder stands in for
trained weights (so these tests never depend on them), except the two tests of the shipped
``lite`` weights, which skip only while ``tidy/weights/lite.pt`` is not in the checkout.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import torch
from torch import nn

from conftest import REQUIRE_DATA, smooth_thermal_image
from tidy import weights as W
from tidy.denoiser import MIN_SIDE, Denoiser
from tidy.errors import TidyError
from tidy.model import build_model


def random_tiny(seed: int = 0) -> nn.Module:
    """A ``tiny`` TIDY with all parameters perturbed (zero-initialised blocks become active)."""
    torch.manual_seed(seed)
    m = build_model("tiny")
    with torch.no_grad():
        for p in m.parameters():
            p.add_(0.02 * torch.randn_like(p))
    return m.eval()


class Identity(nn.Module):
    in_channels = 1

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x


class Blur3(nn.Module):
    """3x3 box blur, a stand-in 'denoiser' with a known effect."""

    in_channels = 1

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return nn.functional.avg_pool2d(nn.functional.pad(x, (1, 1, 1, 1), mode="replicate"), 3, 1)


@pytest.fixture(scope="module", autouse=True)
def onnx_cache(tmp_path_factory):
    d = tmp_path_factory.mktemp("tidy_cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("TIDY_CACHE", str(d))
        yield d


@pytest.fixture(scope="module")
def tiny_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("w") / "tiny.pt"
    W.save_weights(random_tiny(), path, "tiny", {"note": "random init, test only"})
    return path


@pytest.fixture(scope="module")
def den(tiny_file) -> Denoiser:
    return Denoiser.from_pretrained(tiny_file, backend="torch")


@pytest.fixture(scope="module")
def den_onnx(tiny_file) -> Denoiser:
    return Denoiser.from_pretrained(tiny_file, backend="onnx")


def raw16(h: int = 96, w: int = 128, seed: int = 0) -> np.ndarray:
    from tidy.radiometry import celsius_to_raw

    img = smooth_thermal_image(h, w, seed=seed).astype(np.float64)
    noise = np.random.default_rng(seed).normal(0.0, 3.0, img.shape)
    return np.round(celsius_to_raw(20.0 + img / 255.0 * 8.0) + noise).astype(np.uint16)


# ------------------------------------------------------------------ round trips


def test_uint8_image_round_trip(den):
    x = smooth_thermal_image(64, 80)
    y = den(x)
    assert y.dtype == np.uint8 and y.shape == (64, 80)
    assert np.array_equal(y, den(x))  # deterministic
    assert 5 < np.abs(y.astype(int) - x).mean()  # the random net really changes the image
    assert y.std() > 5  # and is not saturated to a constant


def test_float_matches_uint8_path(den):
    x = smooth_thermal_image(64, 80)
    yf = den(x.astype(np.float32) / 255.0)
    assert yf.dtype == np.float32 and yf.shape == x.shape
    assert 0.0 <= yf.min() and yf.max() <= 1.0
    assert np.array_equal(den(x), np.rint(yf * 255.0).astype(np.uint8))
    y64 = den(x.astype(np.float64) / 255.0)
    assert y64.dtype == np.float64
    np.testing.assert_allclose(y64, yf, atol=1e-6)


def test_batch_equals_single_images_and_batch_size_splits(den, tiny_file):
    xs = np.stack([smooth_thermal_image(48, 64, seed=s) for s in range(5)]).astype(np.float32) / 255.0
    yb = den(xs)
    assert yb.shape == (5, 48, 64) and yb.dtype == np.float32
    for i in range(5):
        np.testing.assert_allclose(yb[i], den(xs[i]), atol=1e-5)
    small = Denoiser.from_pretrained(tiny_file, backend="torch", batch_size=2)
    np.testing.assert_allclose(small(xs), yb, atol=1e-5)
    assert den(np.ascontiguousarray(xs * 255).astype(np.uint8)).shape == (5, 48, 64)


def test_torch_tensor_in_torch_tensor_out(den):
    x = smooth_thermal_image(64, 80)
    t = torch.from_numpy(x)
    y = den(t)
    assert isinstance(y, torch.Tensor) and y.dtype == torch.uint8 and tuple(y.shape) == (64, 80)
    assert np.array_equal(y.numpy(), den(x))
    tb = torch.from_numpy(np.stack([x, x[::-1].copy()]).astype(np.float32) / 255.0).requires_grad_(False)
    yb = den(tb)
    assert isinstance(yb, torch.Tensor) and yb.dtype == torch.float32 and tuple(yb.shape) == (2, 64, 80)
    np.testing.assert_allclose(yb.numpy(), den(tb.numpy()), atol=1e-6)
    assert den(tb.double()).dtype == torch.float64


def test_odd_sizes_keep_shape(den):
    for h, w in [(MIN_SIDE, MIN_SIDE), (37, 45), (61, 83)]:
        assert den(np.full((h, w), 100, np.uint8)).shape == (h, w)


# ------------------------------------------------------------------ backends


def test_torch_and_onnxruntime_agree(den, den_onnx):
    x = np.stack([smooth_thermal_image(61, 83, seed=s) for s in (1, 2)]).astype(np.float32) / 255.0
    a, b = den(x), den_onnx(x)
    assert a.std() > 0.02  # a non-trivial output (not clamped flat)
    assert np.abs(a - b).max() < 1e-3
    u8 = (x * 255).astype(np.uint8)
    assert np.abs(den(u8).astype(int) - den_onnx(u8).astype(int)).max() <= 1


def test_onnx_export_is_cached_and_a_corrupt_cache_file_is_replaced(den_onnx, tiny_file, onnx_cache):
    path = den_onnx.onnx_path
    assert path is not None and path.parent == onnx_cache / "onnx" and path.suffix == ".onnx"
    assert len(path.stem) == 32
    assert not [p for p in path.parent.iterdir() if p.suffix == ".tmp"]  # atomic write left no temp file
    mtime = path.stat().st_mtime_ns
    again = Denoiser.from_pretrained(tiny_file, backend="onnx", spin=False)
    assert again.onnx_path == path and path.stat().st_mtime_ns == mtime  # reused, not re-exported
    x = smooth_thermal_image(32, 48)
    assert np.array_equal(again(x), den_onnx(x))
    path.write_bytes(b"garbage")
    fixed = Denoiser.from_pretrained(tiny_file, backend="onnx")
    assert np.array_equal(fixed(x), den_onnx(x))
    assert path.stat().st_size > 1000


def test_cuda_device_without_gpu_is_a_clear_error(tiny_file):
    if torch.cuda.is_available():
        pytest.skip("a CUDA GPU is present")
    with pytest.raises(TidyError, match="CUDA"):
        Denoiser.from_pretrained(tiny_file, device="cuda")


# ------------------------------------------------------------------ 16-bit


def test_uint16_goes_through_fieldscale_and_comes_back_8bit(den):
    from tidy.tonemap import fieldscale

    raw = raw16()
    y = den(raw)
    assert y.dtype == np.uint8 and y.shape == raw.shape
    assert np.array_equal(y, den(fieldscale(raw)))
    batch = np.stack([raw, raw16(seed=1)])
    assert den(batch).dtype == np.uint8 and den(batch).shape == batch.shape


def test_uint16_keep_16bit_percentile_inverse_is_exact():
    raw = raw16()
    ident = Denoiser(Identity(), tonemap="percentile", keep_16bit=True)
    out = ident(raw)
    assert out.dtype == np.uint16 and out.shape == raw.shape
    lo, hi = np.percentile(raw, [1.0, 99.0])
    inside = (raw >= lo) & (raw <= hi)
    # Identity network: back within half a tone step; clipped pixels keep their raw value.
    assert np.abs(out.astype(float) - raw)[inside].max() <= (hi - lo) / 255.0 / 2.0 + 0.5
    assert np.array_equal(out[~inside], raw[~inside])
    blur = Denoiser(Blur3(), tonemap="fixed", tonemap_options={"lo": float(lo), "hi": float(hi)}, keep_16bit=True)
    assert blur(raw).dtype == np.uint16


def test_uint16_keep_16bit_local_inverse_close_to_exact_inverse():
    """The local (Fieldscale) inverse, tried on a global map where the exact inverse is known."""
    from tidy.tonemap import percentile

    raw = raw16()
    exact = Denoiser(Blur3(), tonemap="percentile", keep_16bit=True)(raw).astype(float)
    local = Denoiser(Blur3(), tonemap=lambda r: percentile(r), keep_16bit=True)(raw).astype(float)
    lo, hi = np.percentile(raw, [1.0, 99.0])
    inside = (raw > lo) & (raw < hi)
    err = np.abs(local - exact)[inside]
    change = np.abs(exact - raw)[inside].mean()
    assert change > 2.0  # the blur removes noise of a few counts: there is something to map back
    assert err.mean() < 0.4 and np.percentile(err, 99) <= 1.5
    # Fieldscale: an unchanged tone value maps back to the same raw count.
    assert np.array_equal(Denoiser(Identity(), keep_16bit=True)(raw), raw)
    fs = Denoiser(Blur3(), keep_16bit=True)(raw).astype(float)
    assert 1.0 < np.abs(fs - raw).mean() < 6.0


# ------------------------------------------------------------------ errors


@pytest.mark.parametrize(
    "bad, match",
    [
        (np.zeros((32, 32), np.int32), "dtype int32"),
        (np.zeros((32, 32), bool), "dtype bool"),
        (np.zeros(32, np.uint8), r"\[H, W\]"),
        (np.zeros((2, 1, 32, 32), np.uint8), r"shape \(2, 1, 32, 32\)"),
        (np.zeros((0, 32, 32), np.uint8), "empty"),
        (np.zeros((0, 0), np.uint8), "empty"),
        (np.zeros((MIN_SIDE - 1, 64), np.uint8), "too small"),
        (np.full((32, 32), 200.0, np.float32), r"must be in \[0, 1\]"),
        ([[1, 2], [3, 4]], "numpy array or torch tensor"),
    ],
)
def test_bad_input_is_a_one_line_error(den, bad, match):
    with pytest.raises(TidyError, match=match) as ei:
        den(bad)
    assert "\n" not in str(ei.value)


def test_nan_raises_or_propagates(tiny_file, den):
    x = smooth_thermal_image(32, 48).astype(np.float32) / 255.0
    x[5, 7] = np.nan
    x[9, 9] = np.inf
    with pytest.raises(TidyError, match="2 NaN/inf"):
        den(x)
    prop = Denoiser.from_pretrained(tiny_file, nan_policy="propagate")
    y = prop(x)
    assert np.isnan(y[5, 7]) and np.isnan(y[9, 9]) and np.isfinite(y).sum() == y.size - 2
    with pytest.raises(TidyError, match="no finite pixel"):
        prop(np.full((16, 16), np.nan, np.float32))


@pytest.mark.parametrize("kw, match", [({"backend": "tensorrt"}, "unknown backend"),
                                        ({"nan_policy": "zero"}, "nan_policy"),
                                        ({"batch_size": 0}, "batch_size"),
                                        ({"device": "tpu"}, "device"),
                                        ({"tonemap": "nosuch"}, "unknown tone map")])
def test_bad_options(tiny_file, kw, match):
    with pytest.raises(TidyError, match=match):
        Denoiser.from_pretrained(tiny_file, **kw)


# ------------------------------------------------------------------ weights files


def test_corrupt_shipped_weights_give_sha256_error(tiny_file, tmp_path, monkeypatch):
    data = tiny_file.read_bytes()
    (tmp_path / "lite.pt").write_bytes(data)
    monkeypatch.setattr(W, "WEIGHTS_DIR", tmp_path)
    monkeypatch.setitem(W.PRETRAINED, "lite", dict(W.PRETRAINED["lite"], sha256=W.sha256_file(tiny_file)))
    assert Denoiser.from_pretrained("lite").name == "lite"  # intact: loads
    bad = bytearray(data)
    bad[len(bad) // 2] ^= 0xFF
    (tmp_path / "lite.pt").write_bytes(bytes(bad))
    with pytest.raises(TidyError, match="SHA-256 mismatch") as ei:
        Denoiser.from_pretrained("lite")
    assert str(tmp_path / "lite.pt") in str(ei.value) and "\n" not in str(ei.value)


def test_missing_shipped_weights_say_how_to_train(tmp_path, monkeypatch):
    monkeypatch.setattr(W, "WEIGHTS_DIR", tmp_path)
    with pytest.raises(TidyError, match=r"lite\.pt.*tidy train --config configs/train_lite\.yaml"):
        Denoiser.from_pretrained("lite")


@pytest.mark.parametrize("content", [b"", b"not a torch file", b"PK\x03\x04broken zip"])
def test_corrupt_checkpoint_path_is_a_tidy_error(tmp_path, content):
    p = tmp_path / "ckpt.pt"
    p.write_bytes(content)
    with pytest.raises(TidyError, match="cannot read as TIDY weights") as ei:
        Denoiser.from_pretrained(p)
    assert str(p) in str(ei.value) and "\n" not in str(ei.value)


def test_truncated_weights_file(tiny_file, tmp_path):
    p = tmp_path / "cut.pt"
    p.write_bytes(tiny_file.read_bytes()[:2000])
    with pytest.raises(TidyError, match=str(p)):
        Denoiser.from_pretrained(p)


def test_unknown_names_and_missing_paths(tmp_path):
    with pytest.raises(TidyError, match="unknown model 'nosuch'"):
        Denoiser.from_pretrained("nosuch")
    with pytest.raises(TidyError, match="preset without shipped weights"):
        Denoiser.from_pretrained("base")
    with pytest.raises(TidyError, match="weights file not found"):
        Denoiser.from_pretrained(tmp_path / "missing.pt")


def test_weights_that_do_not_fit_the_preset(tmp_path):
    p = tmp_path / "w.pt"
    W.save_weights(random_tiny(), p, "tiny")
    doc = torch.load(p, weights_only=True)
    doc["model_kwargs"]["width"] = 16
    torch.save(doc, p)
    with pytest.raises(TidyError, match="do not fit model preset 'tiny'"):
        Denoiser.from_pretrained(p)
    torch.save({"format": "x", "state_dict": doc["state_dict"]}, p)
    with pytest.raises(TidyError, match="which model preset"):
        Denoiser.from_pretrained(p)


def test_training_checkpoint_and_fp16_weights_load(tmp_path, den):
    """The two files tidy.train writes: a full checkpoint and an fp16 weights-only export."""
    m = random_tiny()
    ck = {"format": "tidy-checkpoint-v1", "preset": "tiny", "model_kwargs": m.config,
          "model": {"module." + k: v for k, v in m.state_dict().items()},
          "optimizer": {"state": {}, "param_groups": [{"lr": 1e-3, "params": [0, 1]}]}, "step": 7,
          "config": {"name": "tiny", "model": {"preset": "tiny", "overrides": {}}}, "git": "abc",
          "rng": torch.get_rng_state()}
    torch.save(ck, tmp_path / "last.pt")
    x = smooth_thermal_image(48, 64).astype(np.float32) / 255.0
    d = Denoiser.from_pretrained(tmp_path / "last.pt")
    np.testing.assert_allclose(d(x), den(x), atol=1e-6)
    assert d.meta["step"] == 7
    fp16 = {"format": "tidy-weights-v1", "preset": "tiny", "model_kwargs": m.config,
            "state_dict": {k: v.half() for k, v in m.state_dict().items()}, "metadata": {"step": 7}}
    torch.save(fp16, tmp_path / "weights.pt")
    d16 = Denoiser.from_pretrained(tmp_path / "weights.pt")
    assert np.abs(d16(x) - den(x)).max() < 2e-2


def test_weights_written_by_tidy_train_load(tmp_path, den):
    from tidy import train

    m = random_tiny()
    ck = {"format": train.CHECKPOINT_FORMAT, "preset": "tiny", "model_kwargs": m.config, "model": m.state_dict(),
          "step": 3, "config": {"name": "t"}}
    out = train.export_weights(ck, tmp_path / "weights.pt", dtype="float32")
    x = smooth_thermal_image(48, 64).astype(np.float32) / 255.0
    np.testing.assert_allclose(Denoiser.from_pretrained(out)(x), den(x), atol=1e-6)


# ------------------------------------------------------------------ shipped weights


LITE = W.WEIGHTS_DIR / "lite.pt"


@pytest.mark.skipif(not LITE.is_file() and not REQUIRE_DATA, reason="tidy/weights/lite.pt not committed")
def test_shipped_lite_weights_load():
    assert W.PRETRAINED["lite"]["sha256"] == W.sha256_file(LITE), "update PRETRAINED['lite']['sha256']"
    d = Denoiser.from_pretrained("lite", backend="torch")
    assert d.meta["preset"] == "lite"
    assert d(np.full((64, 80), 128, np.uint8)).dtype == np.uint8


# The quality of shipped weights against the best classical filter on the same held-out images is
# tests/test_shipped_weights.py: a gain over the noisy input alone, which a Gaussian blur also
# shows, would test nothing about training.


@pytest.mark.skipif(not LITE.is_file() and not REQUIRE_DATA, reason="tidy/weights/lite.pt not committed")
def test_shipped_lite_removes_dead_and_hot_pixels():
    """Isolated defects are corners a KLT tracker locks onto (static tracks): TIDY must fill them in.

    Pins the shipped weights (fine-tuned with dense defects): the median residual error at the
    defects stays under 40 % of the noisy error.
    """
    clean = smooth_thermal_image(256, 320)
    rng = np.random.default_rng(0)
    ys, xs = rng.integers(6, 250, 40), rng.integers(6, 314, 40)
    noisy = clean.copy()
    hot = np.arange(40) % 2 == 0
    noisy[ys[hot], xs[hot]] = 255  # hot: saturated
    noisy[ys[~hot], xs[~hot]] = np.clip(clean[ys[~hot], xs[~hot]].astype(int) - 60, 0, 255)  # dead: stuck low
    out = Denoiser.from_pretrained("lite", backend="torch")(noisy).astype(float)
    before = np.abs(noisy[ys, xs].astype(float) - clean[ys, xs])
    after = np.abs(out[ys, xs] - clean[ys, xs])
    assert np.median(after / before) <= 0.40, f"median residual {np.median(after / before):.2f} of the defect"
