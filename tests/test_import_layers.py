"""The import-linter contracts in pyproject.toml hold, and they catch an import that breaks a layer.

Each check runs ``lint-imports`` on a copy of ``harness``, ``tidy`` and pyproject.toml in a tmp
folder, so a deliberately broken copy never touches the checkout. The registries name their
built-ins by import string, which import-linter cannot follow; the last test pins that each lists
only its own package's classes.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")
LAYERS = "harness layers: data flows one way, the shared run types at the bottom"
TIDY_ALONE = "tidy (the denoiser library) never imports the harness"
EVIDENCE_APART = "the evidence noise families never import the training side"
TRAINING_APART = "the training side never imports the evidence noise families"
EVIDENCE_EACH = "the evidence noise families are written apart from each other"
NOISE_CONTRACTS = (EVIDENCE_APART, TRAINING_APART, EVIDENCE_EACH)

pytestmark = pytest.mark.skipif(not LINT_IMPORTS.exists(), reason="lint-imports is not installed next to python")


def _copy(tmp_path: Path) -> Path:
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for pkg in ("harness", "tidy"):
        shutil.copytree(ROOT / pkg, tmp_path / pkg, ignore=ignore)
    shutil.copy2(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    return tmp_path


def _lint(root: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(root)}
    return subprocess.run([str(LINT_IMPORTS), "--no-cache"], cwd=root, env=env, capture_output=True, text=True,
                          timeout=300)  # fmt: skip


def _append_import(root: Path, module: str, imported: str) -> None:
    path = root / (module.replace(".", "/") + ".py")
    path.write_text(path.read_text() + f"\nimport {imported}  # noqa: E402,F401\n")


def test_the_contracts_hold(tmp_path):
    res = _lint(_copy(tmp_path))
    assert res.returncode == 0, res.stdout + res.stderr
    assert f"{LAYERS} KEPT" in res.stdout and f"{TIDY_ALONE} KEPT" in res.stdout
    assert all(f"{name} KEPT" in res.stdout for name in NOISE_CONTRACTS)
    assert "5 kept, 0 broken" in res.stdout


@pytest.mark.parametrize(
    ("module", "imported", "message"),
    [
        ("harness.vo.ransac", "harness.stages.base", "harness.vo is not allowed to import harness.stages"),
        ("harness.stages.klt_stage", "harness.runner", "harness.stages is not allowed to import harness.runner"),
        ("harness.stages.registry", "harness.sinks.base", "harness.stages is not allowed to import harness.sinks"),
        # siblings: the odometry knows nothing of the evaluation, nor the evaluation of the odometry
        ("harness.vo.odometry", "harness.eval.trajectory", "harness.vo is not allowed to import harness.eval"),
        ("harness.eval.track_stats", "harness.vo.klt", "harness.eval is not allowed to import harness.vo"),
    ],
)
def test_an_import_across_a_layer_breaks_the_contract(tmp_path, module, imported, message):
    root = _copy(tmp_path)
    _append_import(root, module, imported)
    res = _lint(root)
    assert res.returncode == 1, res.stdout + res.stderr
    assert f"{LAYERS} BROKEN" in res.stdout and f"{TIDY_ALONE} KEPT" in res.stdout
    assert message in res.stdout
    assert f"{module} -> {imported}" in res.stdout


@pytest.mark.parametrize(
    ("module", "imported", "contract", "message"),
    [
        ("tidy.noise.heldout", "tidy.noise.camera", EVIDENCE_APART,
         "tidy.noise.heldout is not allowed to import tidy.noise.camera"),
        # through the package's own namespace, which re-exports the camera model
        ("tidy.noise.real_pattern", "tidy.noise", EVIDENCE_APART,
         "tidy.noise.real_pattern is not allowed to import tidy.noise.camera"),
        ("tidy.noise.independent", "tidy.train.config", EVIDENCE_APART,
         "tidy.noise.independent is not allowed to import tidy.train"),
        ("tidy.noise.wide", "tidy.noise.heldout", TRAINING_APART,
         "tidy.noise.wide is not allowed to import tidy.noise.heldout"),
        ("tidy.train.loop", "tidy.noise.independent", TRAINING_APART,
         "tidy.train is not allowed to import tidy.noise.independent"),
        ("tidy.noise.heldout", "tidy.noise.real_pattern", EVIDENCE_EACH,
         "tidy.noise.heldout is not allowed to import tidy.noise.real_pattern"),
    ],
)
def test_an_import_between_training_and_evidence_noise_breaks_its_contract(tmp_path, module, imported, contract,
                                                                           message):
    root = _copy(tmp_path)
    _append_import(root, module, imported)
    res = _lint(root)
    assert res.returncode == 1, res.stdout + res.stderr
    assert f"{contract} BROKEN" in res.stdout and f"{TIDY_ALONE} KEPT" in res.stdout, res.stdout
    assert message in res.stdout, res.stdout


def test_tidy_importing_the_harness_breaks_its_contract(tmp_path):
    root = _copy(tmp_path)
    _append_import(root, "tidy.wavelets", "harness.errors")
    res = _lint(root)
    assert res.returncode == 1 and f"{TIDY_ALONE} BROKEN" in res.stdout, res.stdout + res.stderr


def test_each_registry_names_only_its_own_package():
    from harness.sinks.registry import BUILTIN_SINKS
    from harness.stages.registry import BUILTIN_STAGES

    assert sorted(BUILTIN_STAGES) == ["depth", "klt", "odometry", "vio"]
    assert sorted(BUILTIN_SINKS) == ["mcap", "rerun"]
    assert all(v.startswith("harness.stages.") for v in BUILTIN_STAGES.values())
    assert all(v.startswith("harness.sinks.") for v in BUILTIN_SINKS.values())
