"""``harness sweep``: one pipeline over many sequences x variants x trials, resumable.

A **unit** is one sequence with all its variants and trials (one :func:`harness.runner.run`).
Units run through :func:`harness.sweep.executor.run_units` (a local process pool, or Ray) and
each writes, under ``<out>/units/<key>/``, the run folder (metrics.json, trajectories) and at the
very end ``unit.json``: its key, request and metrics, written atomically (a temporary name renamed), so
a unit is either finished or absent. A sweep started again finds the finished units by their
``unit.json`` (same pipeline, variants and trials) and runs only the others. A unit that fails
leaves no ``unit.json``; its error goes into the tables instead of stopping the sweep.

What can be checked without reading a frame is checked first, in this process, by
:func:`check_request`: the pipeline, the variants and every sequence name (a registered name or
alias, or a bag/folder path that exists). A bad one is a :class:`HarnessError` naming it and the
valid choices, raised before any worker starts or any file is written.

At the top of ``<out>`` :func:`harness.sweep.tables.write_tables` writes ``sweep.md``,
``sweep.csv``, ``sweep.json`` and ``sweep.png``.
"""

from __future__ import annotations

import difflib
import json
import os
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from harness.errors import HarnessError
from harness.sweep.executor import UnitFailure, run_units
from tidy.fileio import atomic_write

UNIT_FILE = "unit.json"


@dataclass(frozen=True)
class SweepUnit:
    """One sequence's run: plain strings and numbers, so it pickles to any worker."""

    pipeline: str
    sequence: str
    out_dir: str
    dataset: str | None = None
    root: str | None = None
    variants: tuple[str, ...] | None = None
    trials: int | None = None
    seed: int | None = None
    max_frames: int | None = None
    sinks: bool = False

    @property
    def key(self) -> str:
        return self.sequence if self.dataset is None else f"{self.dataset}/{self.sequence}"

    @property
    def folder(self) -> Path:
        return Path(self.out_dir) / "units" / safe_name(self.key)


def safe_name(key: str) -> str:
    """A unit key as one folder name."""
    return re.sub(r"[^A-Za-z0-9_.\-]+", "__", key.strip("/")) or "_"


@dataclass
class SweepConfig:
    """What ``harness sweep`` was asked to run."""

    pipeline: str
    sequences: list[str]
    out: str
    dataset: str | None = None
    root: str | None = None
    variants: list[str] | None = None
    trials: int | None = None
    seed: int | None = None
    max_frames: int | None = None
    sinks: bool = False
    workers: int | None = None
    ray: str | None = None  #: None: local pool; "": a local Ray; else a cluster address

    def units(self) -> list[SweepUnit]:
        if not self.sequences:
            raise HarnessError("sweep: no sequences (give --seqs A,B,... or --dataset NAME)")
        if len(set(self.sequences)) != len(self.sequences):
            raise HarnessError(f"sweep: sequences repeat: {', '.join(self.sequences)}")
        return [SweepUnit(pipeline=self.pipeline, sequence=s, out_dir=str(self.out), dataset=self.dataset,
                          root=self.root, variants=None if self.variants is None else tuple(self.variants),
                          trials=self.trials, seed=self.seed, max_frames=self.max_frames, sinks=self.sinks)
                for s in self.sequences]  # fmt: skip


def dataset_sequences(dataset: str, split: str | None = None, registry=None) -> list[str]:
    """The registered sequences of ``dataset`` (those of ``split`` only, when given)."""
    from harness.datasets import load_registry

    reg = registry or load_registry()
    ds = reg.dataset(dataset)
    seqs = [s.name for s in ds.sequences.values() if split is None or s.split == split]
    if not seqs:
        splits = sorted({str(s.split) for s in ds.sequences.values()})
        raise HarnessError(f"sweep: dataset {ds.name} has no sequences" + (f" in split {split!r} (splits: {', '.join(splits)})" if split else ""))
    return seqs


def check_request(cfg: SweepConfig, registry=None) -> None:
    """Raise :class:`HarnessError` (one line: the bad item and the valid ones) unless the pipeline
    loads, every variant is one of its variants and every sequence resolves in the dataset registry
    or is an existing path. Reads no frame, starts no worker, writes nothing."""
    from harness.pipeline import available_pipelines, load_pipeline

    try:
        pcfg = load_pipeline(cfg.pipeline)
    except HarnessError as exc:
        if Path(cfg.pipeline).suffix in (".yaml", ".yml") and Path(cfg.pipeline).exists():
            raise HarnessError(f"sweep: pipeline {cfg.pipeline}: {exc}") from None  # a broken file: its own message
        raise HarnessError(f"sweep: unknown pipeline {cfg.pipeline!r}; valid: {', '.join(available_pipelines())} "
                           "(or a path to a pipeline .yaml)") from None  # fmt: skip
    variants = list(cfg.variants) if cfg.variants else list(pcfg.default_variants)
    if len(set(variants)) != len(variants):
        raise HarnessError(f"sweep: variants repeat: {', '.join(variants)}")
    for v in variants:
        if v not in pcfg.variants:
            raise HarnessError(f"sweep: unknown variant {v!r} of pipeline {pcfg.name!r}; valid: {', '.join(pcfg.variants)}")
    if cfg.trials is not None and cfg.trials < 1:
        raise HarnessError(f"sweep: --trials must be >= 1, got {cfg.trials}")
    if cfg.max_frames is not None and cfg.max_frames < 1:
        raise HarnessError(f"sweep: --max-frames must be >= 1, got {cfg.max_frames}")
    if cfg.workers is not None and cfg.workers < 1:
        raise HarnessError(f"sweep: --workers must be >= 1, got {cfg.workers}")
    cfg.units()  # no sequences, or repeated ones
    from harness.datasets.registry import expand, load_registry

    reg = registry or load_registry()
    pool = [reg.dataset(cfg.dataset)] if cfg.dataset else list(reg.datasets.values())
    for name in cfg.sequences:
        # as open_sequence reads a name: an existing path (with a "/" or ending in .bag) opens directly
        if ("/" in name or name.endswith(".bag")) and Path(expand(name)).exists():
            continue
        try:
            reg.resolve(name, cfg.dataset)
        except HarnessError as exc:
            if "ambiguous" in str(exc):
                raise HarnessError(f"sweep: {exc}") from None
            valid = [s if cfg.dataset else f"{d.name}/{s}" for d in pool for s in d.sequences]
            what = "no such path and no registered sequence" if "/" in name or name.endswith(".bag") else "unknown sequence"
            where = f" in dataset {pool[0].name}" if cfg.dataset else ""
            bare = {s: full for full, s in zip(valid, (v.rsplit("/", 1)[-1] for v in valid))}
            close = difflib.get_close_matches(name, valid, n=3, cutoff=0.6) or \
                [bare[c] for c in difflib.get_close_matches(Path(name).stem, list(bare), n=3, cutoff=0.6)]
            hint = f" (did you mean {' or '.join(close)}?)" if close else ""
            raise HarnessError(f"sweep: {what} {name!r}{where}{hint}; valid: {', '.join(valid)}") from None


def _request(unit: SweepUnit) -> dict[str, Any]:
    return {"pipeline": unit.pipeline, "variants": None if unit.variants is None else list(unit.variants),
            "trials": unit.trials, "seed": unit.seed, "max_frames": unit.max_frames}


def finished(unit: SweepUnit) -> dict[str, Any] | None:
    """The unit's record when it finished earlier with the same request, else None."""
    f = unit.folder / UNIT_FILE
    if not f.is_file():
        return None
    try:
        doc = json.loads(f.read_text())
    except (OSError, ValueError):
        return None
    return doc if doc.get("request") == _request(unit) else None


def run_unit(unit: SweepUnit) -> dict[str, Any]:
    """Run one unit (in a worker) and write its ``unit.json``; returns that record."""
    from harness.runner import run

    t0 = time.perf_counter()
    unit.folder.mkdir(parents=True, exist_ok=True)
    res = run(unit.pipeline, unit.sequence, dataset=unit.dataset, root=unit.root,
              variants=None if unit.variants is None else list(unit.variants), trials=unit.trials, seed=unit.seed,
              max_frames=unit.max_frames, out=unit.folder, sinks=unit.sinks, progress=False)  # fmt: skip
    from harness.sinks.report import _jsonable

    doc = {"key": unit.key, "request": _request(unit), "run_dir": str(res.out_dir), "wall_s": time.perf_counter() - t0,
           "pid": os.getpid(), "metrics": _jsonable(res.metrics())}  # fmt: skip
    atomic_write(unit.folder / UNIT_FILE, json.dumps(doc, indent=1))
    return doc


@dataclass
class SweepResult:
    """Per unit key: its record (``metrics`` etc.), or ``{"error": message}``; plus what was skipped."""

    config: SweepConfig
    units: dict[str, dict[str, Any]] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)
    wall_s: float = 0.0

    def failed(self) -> list[str]:
        return [k for k, u in self.units.items() if "error" in u]


def run_sweep(cfg: SweepConfig, progress: Callable[[int, int, str, str], None] | None = None) -> SweepResult:
    """Every unit of ``cfg`` not finished before, on the configured executor; then the tables.

    The request is checked first (:func:`check_request`): a bad pipeline, variant or sequence
    raises before any worker starts or anything is written under ``cfg.out``."""
    from harness.sweep.tables import write_tables

    from harness.pipeline import load_pipeline

    t0 = time.perf_counter()
    check_request(cfg)
    spec = load_pipeline(cfg.pipeline).compare
    units = cfg.units()
    res = SweepResult(config=cfg)
    todo = []
    for u in units:
        prev = finished(u)
        if prev is not None:
            res.units[u.key] = prev
            res.skipped.append(u.key)
        else:
            todo.append(u)

    def on_done(done: int, total: int, unit: SweepUnit, result: Any) -> None:
        if progress is not None:
            state = f"failed: {result.message}" if isinstance(result, UnitFailure) else f"{result['wall_s']:.0f} s"
            progress(done, total, unit.key, state)

    results = run_units(run_unit, todo, workers=cfg.workers, ray_address=cfg.ray, progress=on_done)
    for u, r in zip(todo, results):
        res.units[u.key] = {"key": u.key, "error": r.message} if isinstance(r, UnitFailure) else r
    res.units = {u.key: res.units[u.key] for u in units}  # the requested order
    res.wall_s = time.perf_counter() - t0
    write_tables(res, Path(cfg.out), spec.references, spec.alpha)
    return res


def replace_variants(base: SweepResult, new: SweepResult, variants: list[str], references, alpha: float,
                     margin: float) -> SweepResult:
    """``base``'s units with the ``variants`` of ``new``'s units in their place (a rerun of the
    variants whose code changed, the others' trials kept), each unit's comparisons recomputed over
    the combined trials; a unit either side lacks or failed keeps ``base``'s record or error."""
    import copy

    from harness.eval.compare import compare_variants, comparison_pairs
    from harness.sinks.report import _jsonable

    out = SweepResult(config=base.config, skipped=list(base.skipped), wall_s=base.wall_s + new.wall_s)
    for key, u in base.units.items():
        n = new.units.get(key)
        if "error" in u or n is None or "error" in n:
            out.units[key] = u if n is None or "error" not in n else n
            continue
        m = copy.deepcopy(u)
        order = list(m["metrics"]["variants"])
        for v in variants:
            if v not in n["metrics"]["variants"]:
                raise HarnessError(f"sweep: the rerun of {key} has no variant {v!r}")
            m["metrics"]["variants"][v] = n["metrics"]["variants"][v]
            if v not in order:
                order.append(v)
        m["metrics"]["variants"] = {v: m["metrics"]["variants"][v] for v in order}
        trials = {v: list(r["ate_trials"]) for v, r in m["metrics"]["variants"].items()
                  if isinstance(r.get("ate_trials"), list) and len(r["ate_trials"]) >= 2}
        pairs = comparison_pairs(list(trials), references) if len(trials) >= 2 else []
        m["metrics"]["comparisons"] = [_jsonable(c.to_dict()) for c in compare_variants(trials, pairs, alpha, margin)] \
            if pairs else []
        m["rerun"] = {"variants": list(variants), "run_dir": n["run_dir"], "request": n["request"]}
        out.units[key] = m
    return out

