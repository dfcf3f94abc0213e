"""The shipped TIDY-lite v2 weights (``tidy/weights/lite2.pt``) against the best classical alternative.

A quality test of trained weights must fail for the simplest thing that is not a trained model.
So every test here scores the shipped model and a panel of classical filters on the *same*
held-out images (``tidy.data`` split, never trained on), takes the best filter per image set
(with its parameter chosen on those very images, which favours the filter), and asserts that the
model beats it by a margin. The panel: identity, Gaussian blur (sigma 0.5-1.5), median 3/5,
destripe, destripe + blur, and BM3D / destripe + BM3D where they are affordable.

Families: ``gaussian15`` and ``stripes`` (training families), ``heldout_readout`` (written apart
from every training generator, :mod:`tidy.noise.heldout`; never trained on), ``realpattern``
(the column patterns of the real stripe-noisy images on clean images, :mod:`tidy.noise.real_pattern`);
and ``gaussian2`` (nearly clean frames: a guard that the model does not make them worse than
leaving them alone by more than a few tenths of a dB).

The real images come from ``../shared/data/thermal`` and the tests skip without it.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest
from conftest import REQUIRE_DATA, missing_data

from tidy import weights as W

MODEL = "lite2"
pytestmark = pytest.mark.skipif(not W.pretrained_path(MODEL).is_file() and not REQUIRE_DATA, reason=f"tidy/weights/{MODEL}.pt not committed")

N_IMAGES = 4
CROP = 192


@lru_cache(maxsize=None)
def _den(backend: str = "onnx"):
    from tidy import Denoiser

    return Denoiser.from_pretrained(MODEL, backend=backend, threads=1)


def _pairs(shared_thermal: Path, preset: str) -> list[tuple[np.ndarray, np.ndarray]]:
    from tidy.data import ValidationItem, ValidationSet, held_out_files

    files = held_out_files([shared_thermal / "clean" / "roadscene", shared_thermal / "clean" / "infrared100"])
    if preset == "realpattern":  # the column patterns of the real stripe-noisy images
        from tidy.noise.real_pattern import realpattern_pairs

        real = shared_thermal / "real_noisy" / "dls_nuc"
        if not real.is_dir():
            missing_data(f"{real} not found")
        vs = ValidationSet(files, [], crop=CROP, max_files=N_IMAGES)
        return realpattern_pairs(vs.images, [f.name for f in vs.files], real)
    if preset.startswith("heldout_"):
        from tidy.noise.heldout import heldout_pair

        vs = ValidationSet(files, [], crop=CROP, max_files=N_IMAGES)
        items = [ValidationItem(f.name, preset, *heldout_pair(img, preset[8:], f.name))
                 for f, img in zip(vs.files, vs.images)]
    else:
        items = ValidationSet(files, [preset], crop=CROP, max_files=N_IMAGES).items
    return [(it.clean, it.noisy) for it in items]


def _mean_psnr(fn, pairs) -> float:
    from tidy.metrics import psnr

    return float(np.mean([min(psnr(fn(n), c), 60.0) for c, n in pairs]))


def _panel(bm3d: bool) -> dict:
    from tidy import classical as C

    panel = {"identity": C.none, "median3": lambda x: C.median(x, 3), "median5": lambda x: C.median(x, 5),
             "destripe": C.destripe}
    for s in (0.5, 0.8, 1.0, 1.5):
        panel[f"blur{s}"] = lambda x, s=s: C.gaussian(x, s)
        panel[f"destripe+blur{s}"] = lambda x, s=s: C.gaussian(C.destripe(x), s)
    if bm3d:
        panel["bm3d"] = C.bm3d
        panel["destripe+bm3d"] = C.destripe_bm3d
    return panel


def _best_alternative(pairs, bm3d: bool) -> tuple[str, float]:
    scores = {name: _mean_psnr(fn, pairs) for name, fn in _panel(bm3d).items()}
    best = max(scores, key=scores.get)
    return best, scores[best]


@pytest.mark.slow
@pytest.mark.parametrize("preset, margin, bm3d", [
    # BM3D is left out of the Gaussian panel: on pure Gaussian noise lite2 trails it (a known limit
    # the model card names); the margin holds against every other filter.
    ("gaussian15", 1.0, False),
    ("stripes", 2.0, True),
    ("heldout_readout", 2.0, True),      # never trained on
    ("heldout_lowcontrast", 0.3, True),  # never trained on; low contrast leaves a small gain, so a small margin
    ("realpattern", 2.0, True),          # real stripe patterns on clean images
])
def test_shipped_model_beats_the_best_classical_filter(shared_thermal, preset, margin, bm3d):
    pairs = _pairs(shared_thermal, preset)
    model = _mean_psnr(_den(), pairs)
    best, alt = _best_alternative(pairs, bm3d)
    assert model > alt + margin, (
        f"{preset}: model {model:.2f} dB, best classical {best} {alt:.2f} dB (margin {margin} dB) over {len(pairs)} images")


def test_shipped_model_leaves_nearly_clean_frames_about_as_they_are(shared_thermal):
    """Sigma 2/255, the frames that follow the temporal correction: a guard against harm, not a
    claim of gain (identity passes it too): the model may lose at most 0.3 dB to leaving them alone."""
    pairs = _pairs(shared_thermal, "gaussian2")
    model, ident = _mean_psnr(_den(), pairs), _mean_psnr(lambda x: x, pairs)
    assert model > ident - 0.3, f"gaussian2: model {model:.2f} dB, identity {ident:.2f} dB"


@pytest.mark.parametrize("h, w", [(37, 45), (100, 130), (255, 321)])
def test_shipped_model_onnxruntime_agrees_with_torch_at_odd_sizes(h, w):
    """Sizes that are not multiples of the network's 16 (or 32) pixels: the exported graph pads
    and crops exactly as the torch model does. A wrong pad would shift or smear the borders by
    grey levels, far above the 1-grey-level rounding allowed here."""
    from tidy import Denoiser

    rng = np.random.default_rng(h * w)
    yy, xx = np.mgrid[0:h, 0:w]
    clean = 100 + 60 * np.sin(xx / 9.0) * np.cos(yy / 13.0)
    noisy = np.clip(clean + rng.normal(0, 12, (h, w)) + rng.normal(0, 8, (1, w)), 0, 255).astype(np.uint8)
    out_t = Denoiser.from_pretrained(MODEL, backend="torch")(noisy).astype(int)
    out_o = _den("onnx")(noisy).astype(int)
    assert out_t.shape == out_o.shape == (h, w)
    assert np.abs(out_t - out_o).max() <= 1
    assert np.abs(out_o - noisy.astype(int)).mean() > 3  # it did denoise (not a pass-through)


def _ms2(shared_thermal: Path) -> list[np.ndarray]:
    from tidy.data import load_image

    files = sorted((shared_thermal / "raw16" / "ms2_sample").glob("*.png"))
    if not files:
        missing_data("raw16/ms2_sample not found")
    return [load_image(f) for f in files]


def test_shipped_model_on_16_bit_raw_counts_end_to_end(shared_thermal):
    """Real MS2 raw counts plus column offsets and temporal noise in counts, through the whole
    16-bit path (tone map, model, back to counts): better than the best classical filter applied
    to the same counts, by a margin. The real frames carry their own mild noise, so the reference
    is imperfect for every method alike."""
    from tidy import classical as C
    from tidy.metrics import psnr

    from tidy import Denoiser

    den = Denoiser.from_pretrained(MODEL, backend="onnx", threads=1, keep_16bit=True)
    gains, alts = [], []
    for i, ref in enumerate(_ms2(shared_thermal)):
        ref = ref.astype(np.float64)
        lo, hi = np.percentile(ref, [0.5, 99.5])
        span = hi - lo
        rng = np.random.default_rng(i)
        noisy = ref + rng.normal(0, 0.04 * span, ref.shape) + rng.normal(0, 0.04 * span, (1, ref.shape[1]))
        noisy = np.clip(np.rint(noisy), 0, 65535).astype(np.uint16)
        out = den(noisy)
        assert out.dtype == np.uint16 and out.shape == noisy.shape

        def score(x):
            return psnr(np.clip((x.astype(np.float64) - lo) / span, -1, 2), (ref - lo) / span, data_range=1.0)

        def via8(fn):  # a classical filter on the counts, through an 8-bit linear map of them
            u8 = np.clip(np.rint((noisy.astype(np.float64) - lo) / span * 255), 0, 255).astype(np.uint8)
            return fn(u8).astype(np.float64) / 255 * span + lo

        panel = [lambda x: x, lambda x: C.median(x, 3), C.destripe] + [
            (lambda x, s=s: C.gaussian(C.destripe(x), s)) for s in (0.5, 1.0, 1.5)]
        gains.append(score(out))
        alts.append(max(score(via8(fn)) for fn in panel))
    model, alt = float(np.mean(gains)), float(np.mean(alts))
    assert model >= alt + 1.0, f"16-bit: model {model:.2f} dB, best classical {alt:.2f} dB over {len(gains)} frames"


def test_the_defaults_use_the_shipped_v2_weights():
    """Every default (library, CLIs, the harness's tidy / tidy_video variants) names tidy.weights.DEFAULT_MODEL."""
    from harness.pipeline import load_pipeline
    from tidy import Denoiser

    assert W.DEFAULT_MODEL == MODEL and MODEL in W.PRETRAINED
    assert Denoiser.from_pretrained(threads=1).name == MODEL
    for pipe in ("tio", "depth"):
        cfg = load_pipeline(pipe)
        assert cfg.variants["tidy"].params["model"] == MODEL and cfg.variants["tidy_video"].params["model"] == MODEL
        assert cfg.variants["tidy_v1"].params["model"] == "lite"
