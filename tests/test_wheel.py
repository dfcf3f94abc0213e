"""The wheel carries everything its commands read: built from this checkout, installed into a
folder of its own and run from a folder outside the checkout, ``harness run tio``, ``harness list``,
``harness regress --help`` and ``tidy denoise`` work on the installed files alone.

The venv holds an editable install of the checkout; ``PYTHONPATH`` puts the installed copy first,
and the first check is that the modules really come from there.
"""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> dict:
    """Build the wheel, install it with ``--target``; the paths and an environment that uses it."""
    tmp = tmp_path_factory.mktemp("wheel")
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    subprocess.run([*pip, "wheel", "--no-deps", "--no-build-isolation", "-w", str(tmp / "dist"), "."], cwd=ROOT,
                   check=True, capture_output=True, text=True, timeout=300)  # fmt: skip
    wheels = sorted((tmp / "dist").glob("tidy_harness-*.whl"))
    assert len(wheels) == 1, wheels
    site = tmp / "site"
    subprocess.run([*pip, "install", "--no-deps", "--target", str(site), str(wheels[0])], check=True,
                   capture_output=True, text=True, timeout=300)  # fmt: skip
    outside = tmp / "elsewhere"
    outside.mkdir()
    # The rendered-sequence cache is the session's own (TIDY_CACHE or ~/.cache/tidy-harness), shared
    # with the demo and the other tests: the installed copy renders nothing the checkout has rendered.
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(PYTHONPATH=str(site), PYTHONDONTWRITEBYTECODE="1")
    return {"tmp": tmp, "wheel": wheels[0], "site": site, "cwd": outside, "env": env}


def _py(installed: dict, *args: str, timeout: int = 300) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, *args], cwd=installed["cwd"], env=installed["env"], capture_output=True,
                          text=True, timeout=timeout)  # fmt: skip
    assert proc.returncode == 0, f"{args}: exit {proc.returncode}\n{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}"
    return proc


def test_wheel_holds_the_package_data_and_only_checkout_files(installed):
    names = set(zipfile.ZipFile(installed["wheel"]).namelist())
    for data in ("harness/datasets.yaml", "harness/pipelines/tio.yaml", "harness/pipelines/depth.yaml",
                 "harness/pipelines/variants.yaml", "harness/suites/default.yaml", "harness/suites/default.json",
                 "tidy/weights/lite2.pt", "tidy/weights/lite.pt", "tidy/data_split.json"):
        assert data in names, data
    # a stale build/ folder must not smuggle in modules the checkout no longer has
    stale = [n for n in names if n.startswith(("tidy/", "harness/")) and not (ROOT / n).is_file()]
    assert not stale, stale
    dist_info = next(n for n in names if n.endswith(".dist-info/entry_points.txt"))
    scripts = zipfile.ZipFile(installed["wheel"]).read(dist_info).decode()
    # the console scripts are the modules run below with `python -m`
    assert "harness = harness.cli:main" in scripts and "tidy = tidy.cli:main" in scripts


def test_modules_come_from_the_install_not_the_checkout(installed):
    out = _py(installed, "-c", "import harness, tidy; print(harness.__file__); print(tidy.__file__)").stdout.split()
    site = installed["site"].resolve()
    assert [Path(p).resolve().is_relative_to(site) for p in out] == [True, True], (out, site)


def test_harness_run_vo_and_tio_from_the_installed_presets(installed):
    proc = _py(installed, "-m", "harness.cli", "run", "vo", "--max-frames", "30", "--trials", "1", "--no-rerun",
               "--no-mcap", "--no-progress", "--out", str(installed["tmp"] / "runs"))
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("vo on synthetic/corridor_circle: 30 frames"), proc.stdout
    rows = {ln.split()[0]: ln.split() for ln in lines if ln.split() and ln.split()[0] in ("none", "tidy")}
    assert set(rows) == {"none", "tidy"}, proc.stdout  # default variants; tidy runs on the shipped weights
    assert float(rows["tidy"][1]) < 0.05  # ATE [m] on a 1 m path
    # the thermal-inertial pipeline (gtsam from the install) needs 1.5 s of motion to initialise
    proc = _py(installed, "-m", "harness.cli", "run", "tio", "--max-frames", "120", "--trials", "1", "--variants", "tidy",
               "--no-rerun", "--no-mcap", "--no-progress", "--out", str(installed["tmp"] / "runs"))
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("tio on synthetic/corridor_circle: 120 frames"), proc.stdout
    header = lines[1].split()
    assert header[1:4] == ["ATE", "[m]", "ATE"] and "unaligned" in header and "success" in header, lines[1]
    tidy = next(ln.split() for ln in lines if ln.startswith("tidy"))
    assert float(tidy[1]) < 0.1, proc.stdout  # 4-DoF ATE [m]: within 10 cm on the 120-frame corridor
    assert (installed["tmp"] / "runs" / "tio").is_dir() and (installed["tmp"] / "runs" / "vo").is_dir()


def test_harness_list_and_regress_help(installed):
    out = _py(installed, "-m", "harness.cli", "list", "--no-gt-check").stdout
    assert out.startswith(f"registry: {installed['site'] / 'harness' / 'datasets.yaml'}"), out[:300]
    assert "synthetic" in out and "corridor_circle" in out
    out = _py(installed, "-m", "harness.cli", "regress", "--help").stdout
    assert "--update" in out and "harness/suites/default.json" in out
    out = _py(installed, "-c", "from harness.regress import load_suite; print(load_suite('default').baseline_path())")
    baseline = Path(out.stdout.strip())
    assert baseline.is_file() and baseline.resolve().is_relative_to(installed["site"].resolve())


def test_tidy_denoise_one_image(installed):
    import cv2

    rng = np.random.default_rng(0)
    yy, xx = np.mgrid[0:64, 0:80]
    img = np.clip(120 + 40 * np.sin(xx / 9.0) * np.cos(yy / 7.0) + rng.normal(0, 10, (64, 80)), 0, 255)
    src, dst = installed["cwd"] / "noisy.png", installed["cwd"] / "out" / "den.png"
    cv2.imwrite(str(src), img.astype(np.uint8))
    out = _py(installed, "-m", "tidy.cli", "denoise", "-i", str(src), "-o", str(dst), "--no-progress").stdout
    assert "denoised 1 of 1 image(s)" in out and "model lite2" in out, out
    den = cv2.imread(str(dst), cv2.IMREAD_UNCHANGED)
    assert den.shape == (64, 80) and den.dtype == np.uint8
