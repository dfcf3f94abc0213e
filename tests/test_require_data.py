"""``TIDY_REQUIRE_DATA=1`` (set by .ci/run): a test whose real data is missing fails instead of
skipping; without it the same test skips."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PROBE = '''
def test_needs_real_data(shared_thermal):
    assert shared_thermal.is_dir()
'''


def _run(tmp_path: Path, require: str | None) -> subprocess.CompletedProcess:
    (tmp_path / "test_probe.py").write_text(PROBE)
    (tmp_path / "conftest.py").write_text((ROOT / "tests" / "conftest.py").read_text())
    env = {k: v for k, v in os.environ.items() if k != "TIDY_REQUIRE_DATA"}
    env["TIDY_SHARED_THERMAL"] = str(tmp_path / "no-such-folder")
    if require is not None:
        env["TIDY_REQUIRE_DATA"] = require
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "no:xdist",
                           str(tmp_path / "test_probe.py"), "-rs"], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=120)


def test_missing_data_skips_without_the_flag(tmp_path):
    out = _run(tmp_path, None)
    assert out.returncode == 0 and "1 skipped" in out.stdout, out.stdout


def test_missing_data_fails_under_the_flag(tmp_path):
    out = _run(tmp_path, "1")
    assert out.returncode == 1 and "skipped" not in out.stdout and "TIDY_REQUIRE_DATA" in out.stdout, out.stdout
