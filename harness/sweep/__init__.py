"""Sweeps: one pipeline over many sequences x variants x trials on a process pool or Ray.

:mod:`harness.sweep.executor` runs independent units (also for ``harness regress --workers``);
:mod:`harness.sweep.sweep` plans, runs and resumes a sweep; :mod:`harness.sweep.tables` writes the
tables across sequences.
"""

from harness.sweep.executor import UnitFailure, run_units
from harness.sweep.sweep import SweepConfig, SweepResult, SweepUnit, check_request, dataset_sequences, run_sweep

__all__ = ["UnitFailure", "run_units", "SweepConfig", "SweepResult", "SweepUnit", "check_request", "dataset_sequences",
           "run_sweep"]
