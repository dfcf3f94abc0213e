"""``tidy denoise`` and ``tidy export-onnx`` end to end, in process, with a random ``tiny`` model."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from conftest import smooth_thermal_image
from tidy import weights as W
from tidy.cli import main
from tidy.denoiser import Denoiser
from tidy.model import build_model


@pytest.fixture(scope="module", autouse=True)
def onnx_cache(tmp_path_factory):
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("TIDY_CACHE", str(tmp_path_factory.mktemp("tidy_cache")))
        yield


@pytest.fixture(scope="module")
def model_file(tmp_path_factory) -> Path:
    torch.manual_seed(0)
    m = build_model("tiny")
    with torch.no_grad():
        for p in m.parameters():
            p.add_(0.02 * torch.randn_like(p))
    path = tmp_path_factory.mktemp("w") / "tiny.pt"
    W.save_weights(m, path, "tiny")
    return path


@pytest.fixture
def folder(tmp_path) -> Path:
    """in/a.png, in/b.png, in/c.tif (8-bit), in/bad.png (garbage), in/sub/d.png."""
    d = tmp_path / "in"
    (d / "sub").mkdir(parents=True)
    for i, name in enumerate(["a.png", "b.png", "c.tif"]):
        cv2.imwrite(str(d / name), smooth_thermal_image(48, 64, seed=i))
    (d / "bad.png").write_bytes(b"\x89PNG\r\n\x1a\n this is not really a png")
    cv2.imwrite(str(d / "sub" / "d.png"), smooth_thermal_image(40, 56, seed=7))
    return d


def files_under(d: Path) -> list[str]:
    return sorted(str(p.relative_to(d)) for p in d.rglob("*") if p.is_file())


def test_folder_in_folder_out_names_kept_and_corrupt_file_reported(folder, tmp_path, model_file, capsys):
    out = tmp_path / "out"
    rc = main(["denoise", "-i", str(folder), "-o", str(out), "--model", str(model_file)])
    cap = capsys.readouterr()
    assert rc == 1  # one file failed
    assert files_under(out) == ["a.png", "b.png", "c.png"]  # names kept (.tif -> .png), no temp files
    errors = [ln for ln in cap.err.splitlines() if "error" in ln]
    assert len(errors) == 1 and str(folder / "bad.png") in errors[0] and "cannot decode" in errors[0]
    assert "Traceback" not in cap.err
    assert "denoised 3 of 4 image(s)" in cap.out and "images/s" in cap.out and "1 failed" in cap.out
    den = Denoiser.from_pretrained(model_file, backend="onnx")
    for name in ["a.png", "b.png"]:
        got = cv2.imread(str(out / name), cv2.IMREAD_UNCHANGED)
        src = cv2.imread(str(folder / name), cv2.IMREAD_UNCHANGED)
        assert got.dtype == np.uint8 and got.shape == src.shape
        assert np.array_equal(got, den(src))


def test_recursive_keeps_subfolders(folder, tmp_path, model_file, capsys):
    (folder / "bad.png").unlink()
    out = tmp_path / "out"
    rc = main(["denoise", "-i", str(folder), "-o", str(out), "--model", str(model_file), "--recursive",
               "--backend", "torch"])
    assert rc == 0
    assert files_under(out) == ["a.png", "b.png", "c.png", "sub/d.png"]
    assert cv2.imread(str(out / "sub" / "d.png"), cv2.IMREAD_UNCHANGED).shape == (40, 56)
    assert "denoised 4 of 4" in capsys.readouterr().out


def test_single_file_to_file_and_to_folder(folder, tmp_path, model_file):
    dst = tmp_path / "x" / "result.png"
    assert main(["denoise", "-i", str(folder / "a.png"), "-o", str(dst), "--model", str(model_file)]) == 0
    assert dst.is_file()
    outdir = tmp_path / "dir"
    outdir.mkdir()
    assert main(["denoise", "-i", str(folder / "c.tif"), "-o", str(outdir), "--model", str(model_file)]) == 0
    assert files_under(outdir) == ["c.png"]


def test_16bit_input_writes_8bit_png_or_16bit_with_keep(tmp_path, model_file):
    from tidy.radiometry import celsius_to_raw

    img = smooth_thermal_image(48, 64).astype(np.float64)
    raw = np.round(celsius_to_raw(20.0 + img / 255.0 * 6.0)).astype(np.uint16)
    d = tmp_path / "raw"
    d.mkdir()
    cv2.imwrite(str(d / "r.png"), raw)
    assert main(["denoise", "-i", str(d), "-o", str(tmp_path / "o8"), "--model", str(model_file)]) == 0
    assert cv2.imread(str(tmp_path / "o8" / "r.png"), cv2.IMREAD_UNCHANGED).dtype == np.uint8
    assert main(["denoise", "-i", str(d), "-o", str(tmp_path / "o16"), "--model", str(model_file),
                 "--keep-16bit"]) == 0
    out16 = cv2.imread(str(tmp_path / "o16" / "r.png"), cv2.IMREAD_UNCHANGED)
    assert out16.dtype == np.uint16
    assert np.array_equal(out16, Denoiser.from_pretrained(model_file, backend="onnx", keep_16bit=True)(raw))


def test_missing_input_and_missing_model_are_one_line_errors(tmp_path, folder, capsys):
    assert main(["denoise", "-i", str(tmp_path / "nope"), "-o", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "input not found" in err
    assert main(["denoise", "-i", str(folder), "-o", str(tmp_path / "o"), "--model", str(tmp_path / "m.pt")]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "weights file not found" in err
    assert not (tmp_path / "o").exists()


def test_output_must_not_be_the_input_folder(folder, model_file):
    assert main(["denoise", "-i", str(folder), "-o", str(folder), "--model", str(model_file)]) == 2


def test_export_onnx_has_dynamic_height_and_width(tmp_path, model_file, capsys):
    import onnx
    import onnxruntime as ort

    path = tmp_path / "m.onnx"
    assert main(["export-onnx", "--model", str(model_file), "-o", str(path)]) == 0
    assert "onnxruntime matches torch" in capsys.readouterr().out
    dims = onnx.load(str(path)).graph.input[0].type.tensor_type.shape.dim
    assert [d.dim_param or d.dim_value for d in dims] == ["batch", 1, "height", "width"]
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    for shape in [(1, 1, 32, 48), (2, 1, 61, 83)]:
        assert sess.run(None, {"image": np.zeros(shape, np.float32)})[0].shape == shape


def test_help_says_what_happens_to_16bit(capsys):
    with pytest.raises(SystemExit):
        main(["denoise", "--help"])
    text = capsys.readouterr().out
    assert "16-bit" in text and "8-bit PNG" in text and "--keep-16bit" in text
