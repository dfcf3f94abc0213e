"""The machine a benchmark ran on, for the figures it prints: CPU model, cores, load, versions."""

from __future__ import annotations

import importlib
import os
import platform

from tidy.fileio import cpu_model  # noqa: F401 - re-exported for the benchmarks


def load_average() -> tuple[float, float, float]:
    """1, 5 and 15 minute load averages (NaN where the OS has none)."""
    try:
        return os.getloadavg()
    except (OSError, AttributeError):
        return (float("nan"),) * 3


def machine_info(threads: int, modules: tuple[str, ...] = ("numpy", "cv2")) -> dict:
    """Plain data: CPU, logical cores, threads used, load average, Python and ``modules``' versions."""
    info = {"cpu": cpu_model(), "logical_cores": os.cpu_count(), "python": platform.python_version()}
    for name in modules:
        info["opencv" if name == "cv2" else name] = importlib.import_module(name).__version__
    info.update({"threads": threads, "loadavg_1_5_15": [round(x, 2) for x in load_average()],
                 "platform": platform.platform()})  # fmt: skip
    return info


def machine_line(threads: int, modules: tuple[str, ...] = ("torch", "onnxruntime")) -> str:
    """The same in one line, for a printed report."""
    versions = ", ".join(f"{m} {importlib.import_module(m).__version__}" for m in modules)
    load = "/".join(f"{v:.1f}" for v in load_average())
    return (f"{cpu_model()}, {os.cpu_count()} logical CPUs, {threads} threads used, load average {load}; "
            f"{versions}, Python {platform.python_version()}")
