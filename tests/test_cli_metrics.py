"""``tidy metrics``: table and JSON output, 8/16-bit PNG/TIFF, colour input, errors."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from tidy.cli import main
from tidy.metrics import psnr, ssim, wavelet_entropy, wdsi

from conftest import smooth_thermal_image


@pytest.fixture
def images(tmp_path):
    clean = smooth_thermal_image(96, 128, seed=0)
    rng = np.random.default_rng(5)
    noisy = np.clip(clean + rng.normal(0, 8, clean.shape), 0, 255).astype(np.uint8)
    striped = np.clip(clean + 6 * rng.normal(size=clean.shape[1])[None, :], 0, 255).astype(np.uint8)
    paths = {}
    for name, img in [("clean", clean), ("noisy", noisy), ("striped", striped)]:
        paths[name] = tmp_path / f"{name}.png"
        assert cv2.imwrite(str(paths[name]), img)
    paths["clean16"] = tmp_path / "clean16.tif"
    assert cv2.imwrite(str(paths["clean16"]), clean.astype(np.uint16) * 257)
    paths["noisy16"] = tmp_path / "noisy16.png"
    assert cv2.imwrite(str(paths["noisy16"]), noisy.astype(np.uint16) * 257)
    paths["colour"] = tmp_path / "colour.png"
    assert cv2.imwrite(str(paths["colour"]), np.dstack([noisy, noisy, noisy]))
    return {"clean": clean, "noisy": noisy, "striped": striped}, paths


def _table(out: str) -> dict[str, list[str]]:
    lines = out.strip().splitlines()
    return {ln.split()[0]: ln.split()[1:] for ln in lines}


def test_table_without_references(images, capsys):
    arrays, paths = images
    rc = main(["metrics", str(paths["noisy"]), str(paths["striped"])])
    assert rc == 0
    rows = _table(capsys.readouterr().out)
    assert rows["file"] == ["WE", "WDSI"]
    we_n, wd_n = (float(v) for v in rows[str(paths["noisy"])])
    we_s, wd_s = (float(v) for v in rows[str(paths["striped"])])
    assert we_n == pytest.approx(wavelet_entropy(arrays["noisy"]), abs=5e-5)
    assert wd_s == pytest.approx(wdsi(arrays["striped"]), abs=5e-5)
    assert wd_s > wd_n + 0.1  # the striped file stands out in the WDSI column
    assert [float(v) for v in rows["mean"]] == pytest.approx([(we_n + we_s) / 2, (wd_n + wd_s) / 2], abs=1e-4)


def test_json_with_references_8_and_16_bit(images, capsys):
    arrays, paths = images
    rc = main(["metrics", str(paths["noisy"]), str(paths["noisy16"]), "--ref", str(paths["clean"]),
               str(paths["clean16"]), "--json", "--levels", "2"])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["levels"] == 2
    first, second = doc["images"]
    expected_psnr = psnr(arrays["noisy"], arrays["clean"])
    # the 16-bit pair is the 8-bit pair times 257, so every metric is the same
    for row in (first, second):
        assert row["psnr"] == pytest.approx(expected_psnr, abs=1e-9)
        assert row["ssim"] == pytest.approx(ssim(arrays["noisy"], arrays["clean"]), abs=1e-9)
        assert row["we"] == pytest.approx(wavelet_entropy(arrays["noisy"], levels=2), abs=1e-12)
        assert row["wdsi"] == pytest.approx(wdsi(arrays["noisy"], levels=2), abs=1e-12)
    assert doc["mean"]["psnr"] == pytest.approx(expected_psnr, abs=1e-9)
    assert 25 < expected_psnr < 35


def test_identical_reference_gives_inf_psnr(images, capsys):
    _, paths = images
    assert main(["metrics", str(paths["clean"]), "--ref", str(paths["clean"])]) == 0
    rows = _table(capsys.readouterr().out)
    assert rows["file"] == ["WE", "WDSI", "PSNR", "SSIM"]
    assert rows[str(paths["clean"])][2:] == ["inf", "1.0000"]
    assert main(["metrics", str(paths["clean"]), "--ref", str(paths["clean"]), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["images"][0]["psnr"] is None


def test_colour_image_is_converted_to_gray(images, capsys):
    arrays, paths = images
    assert main(["metrics", str(paths["colour"]), "--json"]) == 0
    row = json.loads(capsys.readouterr().out)["images"][0]
    assert row["we"] == pytest.approx(wavelet_entropy(arrays["noisy"]), abs=1e-12)


def test_corrupt_file_is_one_line_error(images, tmp_path, capsys):
    _, paths = images
    bad = tmp_path / "broken.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n not really a png")
    assert main(["metrics", str(paths["noisy"]), str(bad)]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert str(bad) in err and "cannot read" in err


def test_missing_file_and_bad_reference(images, tmp_path, capsys):
    _, paths = images
    assert main(["metrics", str(tmp_path / "nope.png")]) == 1
    assert "nope.png: no such file" in capsys.readouterr().err
    assert main(["metrics", str(paths["noisy"]), "--ref", str(tmp_path / "gone.tif")]) == 1
    assert "gone.tif: no such file" in capsys.readouterr().err


def test_reference_count_mismatch_is_usage_error(images, capsys):
    _, paths = images
    rc = main(["metrics", str(paths["noisy"]), str(paths["striped"]), "--ref", str(paths["clean"])])
    assert rc == 2
    assert "got 2 images but 1 references" in capsys.readouterr().err


def test_size_and_dtype_mismatch(images, tmp_path, capsys):
    arrays, paths = images
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), arrays["clean"][:64, :64])
    assert main(["metrics", str(paths["noisy"]), "--ref", str(small)]) == 1
    assert "differs from reference" in capsys.readouterr().err
    assert main(["metrics", str(paths["noisy"]), "--ref", str(paths["clean16"])]) == 1
    assert "pass --data-range" in capsys.readouterr().err


def test_too_small_image_names_the_file(tmp_path, capsys):
    tiny = tmp_path / "tiny.png"
    cv2.imwrite(str(tiny), np.zeros((12, 40), np.uint8))
    assert main(["metrics", str(tiny)]) == 1
    err = capsys.readouterr().err
    assert f"{tiny}: 12x40 is too small for 3 wavelet levels" in err
    assert main(["metrics", str(tiny), "--levels", "1"]) == 0
    assert main(["metrics", str(tiny), "--levels", "0"]) == 2
