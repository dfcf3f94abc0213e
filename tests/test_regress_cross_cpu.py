"""The default regression suite on other CPU code paths: OpenCV's AVX2 and FMA3 kernels switched off
(``OPENCV_CPU_DISABLE=AVX2,FMA3``, the SSE4 paths another x86-64 CPU runs), against the same
committed baseline. OpenCV reads the variable once, when it is imported, so the suite runs in a
subprocess. The baseline's trials perturb the front-end as another CPU does; this is where that is
checked on every CI run (tests/test_regress.py runs the same suite on the machine's own paths)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest


@pytest.mark.slow
def test_default_suite_passes_on_opencv_sse4_paths():
    env = dict(os.environ)
    env["OPENCV_CPU_DISABLE"] = os.environ.get("OPENCV_CPU_DISABLE") or "AVX2,FMA3"
    probe = subprocess.run([sys.executable, "-c", "import cv2; print(cv2.getCPUFeaturesLine())"], env=env,
                           capture_output=True, text=True, check=True)
    if "AVX2" in probe.stdout:  # on a CPU with AVX2 the line marks it switched off with "?"
        assert "AVX2?" in probe.stdout, probe.stdout
    out = subprocess.run([sys.executable, "-m", "harness.cli", "regress", "--quiet", "--changed-only"], env=env,
                         capture_output=True, text=True, timeout=1500)
    print(out.stdout[-6000:])
    assert out.returncode == 0, out.stderr[-4000:]
    assert "regress: OK, no regression" in out.stdout
