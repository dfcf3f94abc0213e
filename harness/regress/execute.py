"""Running a regression suite: resolve each run's pipeline, skip what cannot run here, run the rest.

:func:`run_suite` runs each pipeline x sequence of a suite once (all its variants in one pass of
the reader, see :func:`harness.runner.run`) and keeps, per row, the compared subset of the
metrics (:func:`_row_metrics`) in a :class:`SuiteResult`, with the seeds its trials ran with.

A check and ``--update`` run different trials of the same instrument: the baseline's trial ``k``
is seeded ``seed + 1000 k`` (the runner's rule), a check's ``seed + CHECK_SEED_OFFSET + 1000 k``
(:data:`~harness.regress.suite.CHECK_SEED_OFFSET`), so a check never replays a baseline trial and
the comparison is one of two independent draws. The sequences themselves (a synthetic sequence's
own ``seed``: its rendering noise) are the same in both.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from harness.errors import HarnessError
from harness.regress.suite import (CHECK_SEED_OFFSET, FAIL_KEY, SUCCESS_KEY, TRIALS_KEY, RunSpec, SuiteConfig,
                                   Tolerance, _check_synthetic_keys)

TRIAL_SEED_STEP = 1000
"""The runner seeds trial ``k`` with ``seed + TRIAL_SEED_STEP * k`` (:func:`harness.runner.build_branches`)."""


def trial_seeds(seed: int, trials: int) -> list[int]:
    """The seeds of ``trials`` trials of a run with base ``seed``, as the runner derives them."""
    return [int(seed) + TRIAL_SEED_STEP * k for k in range(int(trials))]


@dataclass
class SuiteResult:
    """What a suite run produced: row key -> compared metrics, and rows skipped on purpose."""

    suite: str
    rows: dict[str, dict[str, Any]]
    skipped: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    warnings: dict[str, dict[str, int]] = field(default_factory=dict)  # "<pipeline>/<seq>" -> runner warnings
    wall_s: float = 0.0
    seeds: dict[str, dict[str, Any]] = field(default_factory=dict)
    """``"<pipeline>/<seq>"`` -> ``{"seed": base seed, "trial_seeds": [...]}``: what the trials ran with."""


def _resolve_pipeline(run: RunSpec, suite: SuiteConfig):
    from harness.pipeline import PIPELINE_DIR, load_pipeline, validate

    p = run.pipeline
    if p.endswith((".yaml", ".yml")) and not Path(p).is_absolute() and suite.source:
        cand = Path(suite.source).parent / p
        if cand.exists():
            p = str(cand)
    if run.optional and not p.endswith((".yaml", ".yml")) and not (PIPELINE_DIR / f"{p}.yaml").exists():
        return None
    cfg = copy.deepcopy(load_pipeline(p))
    names = [s.name for s in cfg.stages]
    for stage, params in run.params.items():
        if stage not in names:
            raise HarnessError(f"{suite.source or suite.name}: params for stage {stage!r}, which pipeline "
                               f"{cfg.name!r} does not have; its stages: {', '.join(names)}")
        for s in cfg.stages:
            if s.name == stage:
                s.params = {**s.params, **params}
    for vname, ov in run.variant_overrides.items():
        vs = cfg.variant(vname)
        vs.denoiser, vs.params = ov.denoiser, dict(ov.params)
        vs.description = f"override: {ov.denoiser}"
    validate(cfg)  # overrides are checked like the pipeline file itself
    return cfg


def _skip_reason(cfg, variant: str) -> str | None:
    """Why a variant cannot run in this checkout (shipped TIDY weights missing), else None."""
    from harness.stages.denoise import NETWORK_DENOISERS

    vs = cfg.variant(variant)
    if vs.denoiser not in NETWORK_DENOISERS:
        return None
    try:
        from tidy import weights as W
    except ImportError as exc:
        return f"tidy is not importable ({exc})"
    model = str(vs.params.get("model") or W.DEFAULT_MODEL)
    if model in W.PRETRAINED:
        path = W.pretrained_path(model)
        if not path.is_file():
            return f"shipped weights {path} not found"
    return None


def _clean_number(x: Any) -> Any:
    if isinstance(x, bool) or x is None:
        return x
    if isinstance(x, (int, float)) or hasattr(x, "__float__"):
        f = float(x)
        return f if math.isfinite(f) else None
    return x


# Kept in the baseline for a reader (how far the trials spread), not compared.
SPREAD_KEYS = ("ate_trials", "ate_lo", "ate_hi", "ate_band")


def _trial_table(trials: list[dict[str, Any]], tolerances: dict[str, Tolerance]) -> dict[str, list]:
    """Per-trial values of the compared metrics, ``{metric: [value per trial]}``, plus ``success``
    (1/0) when the trials were evaluated against ground truth. A failed trial has no trajectory
    numbers (``None``); its tracking statistics still count."""
    from harness.eval.trajectory import TrajectoryMetrics

    traj = {f.name for f in dataclasses.fields(TrajectoryMetrics)}
    out: dict[str, list] = {}
    for k in tolerances:
        if any(k in t for t in trials):
            out[k] = [None if (k in traj and t.get(FAIL_KEY)) else _clean_number(t.get(k)) for t in trials]
    if any(t.get("evaluated") for t in trials):
        out[SUCCESS_KEY] = [int(bool(t.get("evaluated")) and not t.get(FAIL_KEY, False)) for t in trials]
    return out


def _row_metrics(metrics: dict[str, Any], tolerances: dict[str, Tolerance], oracle: bool = False,
                 trials: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    """The compared subset of one variant's metrics (NaN -> None), plus ``failed`` and ``reason``, the
    trials' ATE spread, ``oracle`` for the noise-free variant (which must never fail) and, with two or
    more ``trials`` (the per-trial summaries), their values under ``trials``."""
    out: dict[str, Any] = {}
    if FAIL_KEY in metrics:
        out[FAIL_KEY] = bool(metrics[FAIL_KEY])
        if metrics.get("reason"):
            out["reason"] = str(metrics["reason"])
    for k in tolerances:
        if k in metrics:
            out[k] = _clean_number(metrics[k])
    for k in SPREAD_KEYS:
        if k in metrics:
            v = metrics[k]
            out[k] = [_clean_number(x) for x in v] if isinstance(v, list) else _clean_number(v)
    if oracle:
        out["oracle"] = True
    if trials is not None and len(trials) >= 2:
        out[TRIALS_KEY] = _trial_table(trials, tolerances)
    return out


def run_suite(suite: SuiteConfig, progress: Callable[[str], None] | None = None,
              workers: int | None = 1, update: bool = False) -> SuiteResult:
    """Run every pipeline x sequence of ``suite`` once; returns the compared metrics per row.

    ``progress``: called with a one-line message per run (the CLI prints it).
    ``workers``: runs (pipeline x sequence) at once on a local process pool
    (:func:`harness.sweep.executor.run_units`; 1 = in this process, one after the other). Every run
    is seeded by the suite, so the rows do not depend on the number of workers.
    ``update``: run each run's ``baseline_trials`` (when set) instead of its ``trials``, at the run's
    own seed; a check runs at the seed plus :data:`~harness.regress.suite.CHECK_SEED_OFFSET`.
    """
    from harness.sweep.executor import UnitFailure, run_units

    t0 = time.perf_counter()
    tolerances = suite.all_tolerances()
    res = SuiteResult(suite=suite.name, rows={})
    resolved = _resolve_and_check(suite)
    tasks: list[_Task] = []
    for run, cfg in resolved:
        if cfg is None:
            _skip_missing_pipeline(res, run)
            continue
        runnable = _runnable_variants(res, run, cfg)
        if runnable:
            trials = run.baseline_trials if (update and run.baseline_trials) else run.trials
            seed = _run_seed(run, cfg, update)
            tasks += [_Task(cfg=cfg, seq=s, variants=tuple(runnable), trials=trials, seed=seed)
                      for s in run.sequences]  # fmt: skip

    def on_done(done: int, total: int, task: "_Task", out: Any) -> None:
        if progress is not None:
            state = f" failed: {out.message}" if isinstance(out, UnitFailure) else ""
            progress(f"[{done}/{total}] {task.cfg.name} on {task.seq.key}: {', '.join(task.variants)}{state}")

    if workers == 1:  # in this process, one after the other (errors propagate as they are)
        outs = []
        for t in tasks:
            if progress is not None:
                progress(f"{t.cfg.name} on {t.seq.key}: {', '.join(t.variants)}")
            outs.append(_run_task(t))
    else:
        outs = run_units(_run_task, tasks, workers=workers, progress=on_done)
    for t, out in zip(tasks, outs):
        if isinstance(out, UnitFailure):
            raise HarnessError(f"{t.cfg.name} on {t.seq.key}: {out.message}")
        if out["warnings"]:
            res.warnings[f"{t.cfg.name}/{t.seq.key}"] = out["warnings"]
        res.seeds[f"{t.cfg.name}/{t.seq.key}"] = {"seed": t.seed, "trial_seeds": trial_seeds(t.seed, out["n_trials"])}
        for v in t.variants:
            oracle = t.cfg.variant(v).denoiser == "oracle_clean"
            res.rows[f"{t.cfg.name}/{t.seq.key}/{v}"] = _row_metrics(out["metrics"][v], tolerances, oracle=oracle,
                                                                     trials=out["trials"][v])
    res.wall_s = time.perf_counter() - t0
    return res


def _run_seed(run: RunSpec, cfg, update: bool) -> int:
    """The base seed a run's trials get: the run's (else its pipeline's) for the baseline, that plus
    :data:`~harness.regress.suite.CHECK_SEED_OFFSET` for a check."""
    seed = int(cfg.seed if run.seed is None else run.seed)
    return seed if update else seed + CHECK_SEED_OFFSET


@dataclass(frozen=True)
class _Task:
    """One pipeline on one sequence with all its runnable variants (picklable, for a worker)."""

    cfg: Any
    seq: Any
    variants: tuple[str, ...]
    trials: int | None
    seed: int | None


def _run_task(t: _Task) -> dict[str, Any]:
    """Run one task (possibly in a worker): its warnings and each variant's metrics."""
    from harness.runner import run as run_pipeline

    rr = run_pipeline(t.cfg, t.seq.open(), variants=list(t.variants), max_frames=t.seq.max_frames, trials=t.trials,
                      seed=t.seed, sinks=False, out=None, require_gt=_needs_gt(t.cfg))  # fmt: skip
    return {"warnings": dict(rr.warnings), "metrics": {v: dict(rr.variants[v].metrics) for v in t.variants},
            "trials": {v: [dict(s) for s in rr.variants[v].trials] for v in t.variants},
            "n_trials": max((len(rr.variants[v].trials) for v in t.variants), default=0)}


def _resolve_and_check(suite: SuiteConfig) -> list[tuple[RunSpec, Any]]:
    """Every run with its resolved pipeline (None: an optional pipeline this checkout lacks).

    Everything is resolved and checked first, so a typo in the last run fails before minutes of work.
    """
    resolved = [(run, _resolve_pipeline(run, suite)) for run in suite.runs]
    for run, cfg in resolved:
        for v in run.variants or (cfg.default_variants if cfg is not None else []):
            if cfg is not None:
                cfg.variant(v)
        for s in run.sequences:
            if s.synthetic is not None:
                _check_synthetic_keys(s)
    return resolved


def _skip_missing_pipeline(res: SuiteResult, run: RunSpec) -> None:
    """Record the rows of an optional run whose pipeline is not in this checkout as skipped."""
    res.notes.append(f"pipeline {run.pipeline!r} not in this checkout: its rows are skipped")
    for s in run.sequences:
        for v in run.variants or []:
            res.skipped[f"{run.pipeline}/{s.key}/{v}"] = f"pipeline {run.pipeline!r} not found"


def _runnable_variants(res: SuiteResult, run: RunSpec, cfg) -> list[str]:
    """The run's variants that can run here; the others' rows are recorded as skipped, with a note."""
    runnable = []
    for v in list(run.variants or cfg.default_variants):
        why = _skip_reason(cfg, v)
        if why is None:
            runnable.append(v)
            continue
        note = f"{cfg.name}: variant {v!r} skipped: {why}"
        if note not in res.notes:
            res.notes.append(note)
        for s in run.sequences:
            res.skipped[f"{cfg.name}/{s.key}/{v}"] = why
    return runnable


def _needs_gt(cfg) -> bool:
    """Whether a pipeline has a stage evaluated against the ground-truth trajectory."""
    from harness.stages.registry import get_stage_class

    return any(getattr(get_stage_class(spec.name, cfg.name), "needs_ground_truth", False) for spec in cfg.stages)
