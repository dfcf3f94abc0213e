"""``tidy`` stands alone: with every ``harness`` import blocked, the denoiser, the metrics CLI and
training (including frames rendered from the synthetic world) still work.

The block is an import hook in a fresh interpreter, so a lazy ``import harness`` inside a function
fails too (import-linter's forbidden contract checks the same statically, this checks it runs).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SCRIPT = textwrap.dedent(
    """
    import sys, importlib.abc

    class BlockHarness(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name == "harness" or name.startswith("harness."):
                raise ImportError(f"blocked: {name}")
            return None

    sys.meta_path.insert(0, BlockHarness())
    try:
        import harness  # noqa: F401
    except ImportError as exc:
        print("harness import blocked:", exc)
    else:
        raise SystemExit("the import hook did not block harness")

    import json, pathlib
    import cv2, numpy as np
    import tidy
    from tidy.cli import main
    from tidy.train import config_from_dict, load_checkpoint, train

    out = pathlib.Path(sys.argv[1])
    rng = np.random.default_rng(0)
    yy, xx = np.mgrid[0:64, 0:64]
    clean_dir = out / "clean"
    clean_dir.mkdir()
    for i in range(4):
        img = (100 + 40 * np.sin(xx / (7.0 + i)) * np.cos(yy / 9.0)).astype(np.uint8)
        cv2.imwrite(str(clean_dir / f"c_{i}.png"), img)
    noisy = np.clip(img + rng.normal(0, 12, img.shape) + rng.normal(0, 10, (1, 64)), 0, 255).astype(np.uint8)

    den = tidy.Denoiser.from_pretrained("lite")
    res = den(noisy)
    assert res.shape == noisy.shape and res.dtype == np.uint8, (res.shape, res.dtype)

    cv2.imwrite(str(out / "noisy.png"), noisy)
    cv2.imwrite(str(out / "den.png"), res)
    assert main(["metrics", str(out / "noisy.png"), str(out / "den.png"), "--ref", str(clean_dir / "c_3.png"),
                 str(clean_dir / "c_3.png")]) == 0

    cfg = config_from_dict({
        "name": "t", "seed": 0, "max_steps": 3, "threads": 1, "device": "cpu", "log_every": 1, "val_every": 0,
        "ckpt_every_minutes": None, "export_dtype": "float32", "model": {"preset": "tiny"},
        "data": {"clean_dirs": [str(clean_dir)], "crop": 32, "batch_size": 2, "val_crop": 32, "val_max_files": 2,
                 "final_val_full": False, "synthetic_frames": 2, "noise_mix": {"raw16": 1.0, "gaussian": 1.0}},
        "optim": {"lr": 2e-3, "cosine_steps": 3},
    })
    train(cfg, out / "run", progress=False)
    ck = load_checkpoint(out / "run" / "last.pt")
    assert ck["step"] == 3, ck["step"]
    assert not [m for m in sys.modules if m == "harness" or m.startswith("harness.")]
    print("STANDALONE OK", json.dumps({"steps": ck["step"]}))
    """
)


def test_tidy_runs_with_harness_imports_blocked(tmp_path):
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(tmp_path)], cwd=ROOT, capture_output=True, text=True,
                          timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    assert "harness import blocked" in proc.stdout
    assert "STANDALONE OK" in proc.stdout
