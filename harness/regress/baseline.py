"""Baseline files of ``harness regress``: reading them and (``--update``) writing them.

A baseline is JSON: ``{"format", "suite", "created", "git_revision", "machine", "cpu",
"opencv_cpu", "opencv_cpu_disable", "seeds", "check_seed_offset", "kept_from_previous",
"rows": {row key: {metric: value}}}``; by default it lives beside its suite file as
``<suite>.json`` (:meth:`~harness.regress.suite.SuiteConfig.baseline_path`). ``seeds`` says, per
``<pipeline>/<sequence>``, the base seed and every trial's seed the baseline ran with; a check runs
``check_seed_offset`` above them.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
from pathlib import Path
from typing import Any

from harness.errors import HarnessError
from harness.regress.execute import SuiteResult
from harness.regress.suite import CHECK_SEED_OFFSET
from tidy.fileio import atomic_write, cpu_model, git_revision

BASELINE_FORMAT = "tidy-harness-regress-baseline-v2"
READABLE_FORMATS = ("tidy-harness-regress-baseline-v1", BASELINE_FORMAT)
"""v2 rows add ``trials`` (per-trial values, judged by the one-sided rank test); v1 rows are judged
by the tolerances alone."""


def load_baseline(path: str | Path) -> dict[str, Any]:
    """A baseline file: ``{"format", "suite", "rows": {key: {metric: value}}, ...}``."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise HarnessError(f"{path}: baseline not found; create it with `harness regress --update`") from None
    except (OSError, ValueError) as exc:
        raise HarnessError(f"{path}: cannot read baseline ({exc})") from None
    if not isinstance(data, dict) or data.get("format") not in READABLE_FORMATS or not isinstance(data.get("rows"), dict):
        raise HarnessError(f"{path}: not a regress baseline (expected format {BASELINE_FORMAT!r} with 'rows')")
    return data


def write_baseline(result: SuiteResult, path: str | Path, keep: dict[str, Any] | None = None) -> Path:
    """Write ``result`` as the baseline at ``path`` (temporary file + rename: never half a file).

    Rows the run skipped on purpose (``result.skipped``) keep their old values from ``keep``
    (the previous baseline), so updating without the TIDY weights does not drop TIDY's rows.
    """
    path = Path(path)
    rows, kept = _baseline_rows(result, keep)
    doc = _baseline_doc(result, rows, kept)
    _write_json_atomically(path, doc)
    return path


def _baseline_rows(result: SuiteResult, keep: dict[str, Any] | None) -> tuple[dict[str, Any], list[str]]:
    """The rows to write: the run's, plus the previous values of rows it skipped on purpose."""
    rows = dict(sorted(result.rows.items()))
    kept = []
    if keep:
        for k, v in keep.get("rows", {}).items():
            if k in result.skipped and k not in rows:
                rows[k] = v
                kept.append(k)
    return rows, kept


def _opencv_cpu() -> str:
    """OpenCV's dispatched CPU features here (``?`` marks those switched off by ``OPENCV_CPU_DISABLE``)."""
    try:
        import cv2

        return cv2.getCPUFeaturesLine()
    except Exception:  # noqa: BLE001 - provenance only
        return "unknown"


def _baseline_doc(result: SuiteResult, rows: dict[str, Any], kept: list[str]) -> dict[str, Any]:
    """The baseline document, with where, when, on which code and with which seeds it was recorded."""
    return {
        "format": BASELINE_FORMAT,
        "suite": result.suite,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "git_revision": git_revision(short=True),
        "machine": f"{platform.machine()} {platform.system()} python {platform.python_version()}",
        "cpu": cpu_model(),
        "opencv_cpu": _opencv_cpu(),
        "opencv_cpu_disable": os.environ.get("OPENCV_CPU_DISABLE") or None,
        "seeds": dict(sorted(result.seeds.items())),
        "check_seed_offset": CHECK_SEED_OFFSET,
        "wall_s": round(float(result.wall_s), 1),
        "kept_from_previous": sorted(kept),
        "rows": dict(sorted(rows.items())),
    }


def _write_json_atomically(path: Path, doc: dict[str, Any]) -> None:
    """Write ``doc`` as JSON to ``path`` (atomically: a temporary file renamed over it)."""
    try:
        atomic_write(path, json.dumps(doc, indent=1, sort_keys=False) + "\n")
    except OSError as exc:
        raise HarnessError(f"{path}: cannot write the baseline ({exc.strerror or exc})") from None
