"""Regression of downstream metrics against a committed baseline (``harness regress``).

A **suite** (YAML, loaded into :class:`SuiteConfig`) lists runs: a pipeline, the sequences it runs
on (a registry name such as ``synthetic/corridor_circle``, or a ``synthetic:`` spec that builds a
:class:`~harness.datasets.synthetic.SyntheticSequence` directly, so CI can use small frames), the
variants to compare, the trials, and optional stage-parameter overrides (smaller images want
smaller pixel thresholds). Every (pipeline, sequence, variant) is one **row**, keyed
``"<pipeline>/<sequence label>/<variant>"``.

:func:`run_suite` runs it (each pipeline x sequence once, all its variants in one pass of the
reader, see :func:`harness.runner.run`); :func:`compare` checks every metric of every row against
the **baseline** (``tests/baselines/<suite>.json``, written by :func:`write_baseline` /
``--update``) under per-metric :class:`Tolerance` s:

* a metric regresses when it moved in its worse direction by more than
  ``max(abs, rel * |baseline|) * tolerance_scale`` (``better: lower`` for errors such as ATE,
  ``higher`` for features per frame or delta < 1.25; ``both`` flags either direction);
  a move beyond the tolerance in the good direction is reported as an improvement, not a failure;
* ``failed`` (the odometry's ``Fail``): a row that was not Fail must stay Fail-free; a row that was
  Fail and now works is an improvement; Fail == Fail compares nothing else (its numbers are NaN);
* a baseline row that the run did not produce is a regression (``missing``), unless the suite
  skipped it on purpose (e.g. the ``tidy`` variant without shipped weights: ``skipped`` with the
  reason); a row without a baseline is ``new`` (run ``--update`` to record it).

Determinism: the runner seeds every RANSAC and the synthetic world is a function of its seed, so
the same suite on the same machine gives the same numbers (a test runs a suite twice). Other
machines (other OpenCV builds, SIMD paths) may differ slightly; the tolerances absorb that.

Example:
    >>> suite = load_suite("default")            # doctest: +SKIP
    >>> report = regress(suite)                  # doctest: +SKIP
    >>> print(report.table()); report.ok         # doctest: +SKIP
"""

from __future__ import annotations

import copy
import dataclasses
import datetime as _dt
import json
import math
import os
import platform
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from harness.config import from_dict
from harness.errors import HarnessError

SUITE_DIR = Path(__file__).resolve().parent / "suites"
REPO_ROOT = Path(__file__).resolve().parents[1]
BASELINE_DIR = REPO_ROOT / "tests" / "baselines"
BASELINE_FORMAT = "tidy-harness-regress-baseline-v1"
BETTER = ("lower", "higher", "both")


# ---------------------------------------------------------------------------------------------
# Typed suite configuration
# ---------------------------------------------------------------------------------------------

@dataclass
class Tolerance:
    """How far one metric may move before it counts as a regression.

    The allowed change is ``max(abs, rel * |baseline value|)`` (times ``--tolerance-scale``).
    """

    rel: float = 0.0
    """Relative part, a fraction of the baseline value (0.15 = 15 %)."""
    abs: float = 0.0
    """Absolute part, in the metric's units (a floor for values near zero)."""
    better: str = "lower"
    """Which direction is good: lower (errors), higher (counts, ratios of good things) or both."""

    def __post_init__(self) -> None:
        if self.better not in BETTER:
            raise HarnessError(f"tolerance: better must be one of {', '.join(BETTER)}, got {self.better!r}")
        if self.rel < 0 or self.abs < 0:
            raise HarnessError(f"tolerance: rel and abs must be >= 0, got rel={self.rel}, abs={self.abs}")

    def allowed(self, old: float, scale: float = 1.0) -> float:
        return max(self.abs, self.rel * abs(old)) * scale


DEFAULT_TOLERANCES: dict[str, Tolerance] = {
    # tio: odometry (metres / degrees) and track statistics
    "ate_rmse": Tolerance(rel=0.15, abs=0.002, better="lower"),
    "rpe_trans_rmse": Tolerance(rel=0.20, abs=0.002, better="lower"),
    "rpe_rot_deg": Tolerance(rel=0.20, abs=0.05, better="lower"),
    "coverage": Tolerance(abs=0.05, better="higher"),
    "static_ratio": Tolerance(abs=0.03, better="lower"),
    "features_per_frame": Tolerance(rel=0.10, abs=2.0, better="higher"),
    "mean_track_length": Tolerance(rel=0.15, abs=0.5, better="higher"),
    "inlier_ratio": Tolerance(abs=0.05, better="higher"),
    # depth (MS2/ViViD protocol)
    "abs_rel": Tolerance(abs=0.02, better="lower"),
    "sq_rel": Tolerance(rel=0.20, abs=0.02, better="lower"),
    "rmse": Tolerance(rel=0.10, abs=0.05, better="lower"),
    "rmse_log": Tolerance(abs=0.02, better="lower"),
    "a1": Tolerance(abs=0.02, better="higher"),
    "a2": Tolerance(abs=0.02, better="higher"),
    "a3": Tolerance(abs=0.02, better="higher"),
    "density": Tolerance(abs=0.03, better="higher"),
}
"""Metrics compared by default and their tolerances (a suite's ``tolerances:`` overrides them)."""

FAIL_KEY = "failed"


@dataclass
class SequenceSpec:
    """One sequence of a run: a registry name, or a synthetic spec built directly."""

    name: str | None = None
    """Registry name (``synthetic/corridor_circle``, an alias, or a bag path)."""
    synthetic: dict[str, Any] | None = None
    """Keywords of SyntheticSequence (scene, trajectory, frames, noise, seed, width, height, stereo, ...)."""
    label: str | None = None
    """Row label (default: the name, or ``<scene>_<trajectory>_<width>x<height>_s<seed>``)."""
    max_frames: int | None = None
    """Stop after this many frames."""
    dataset: str | None = None
    """Dataset name when ``name`` is ambiguous."""

    def __post_init__(self) -> None:
        if (self.name is None) == (self.synthetic is None):
            raise HarnessError("suite sequence: give exactly one of 'name' or 'synthetic'")
        if self.synthetic is not None and not isinstance(self.synthetic, dict):
            raise HarnessError("suite sequence: 'synthetic' must be a mapping of SyntheticSequence keywords")

    @property
    def key(self) -> str:
        if self.label:
            return self.label
        if self.name is not None:
            return self.name.replace("/", "_")
        s = self.synthetic or {}
        w, h = s.get("width", 640), s.get("height", 512)
        stereo = "_stereo" if s.get("stereo") else ""
        return (f"{s.get('scene', 'corridor')}_{s.get('trajectory', 'circle')}_{w}x{h}_"
                f"{s.get('noise', 'indoor_severe')}_s{s.get('seed', 0)}{stereo}")

    def open(self):
        """The :class:`~harness.datasets.base.Sequence` this spec describes."""
        if self.synthetic is not None:
            from harness.datasets.synthetic import SyntheticSequence

            _check_synthetic_keys(self)
            return SyntheticSequence(**self.synthetic)
        from harness.datasets.registry import open_sequence

        return open_sequence(self.name, dataset=self.dataset)


def _check_synthetic_keys(spec: SequenceSpec) -> None:
    from harness.datasets.synthetic import SyntheticConfig

    valid = [f.name for f in dataclasses.fields(SyntheticConfig)]
    bad = sorted(set(spec.synthetic or {}) - set(valid))
    if bad:
        raise HarnessError(f"suite sequence {spec.key}: unknown synthetic key(s) {', '.join(bad)}; "
                           f"valid keys: {', '.join(valid)}")


@dataclass
class VariantOverride:
    """Replace a variant's denoiser for this run while keeping its row (and so its baseline)."""

    denoiser: str
    params: dict[str, Any] = field(default_factory=dict)


@dataclass
class RunSpec:
    """One pipeline over some sequences with some variants."""

    pipeline: str
    """Pipeline preset name (tio, depth) or a path to a pipeline YAML (relative to the suite file)."""
    sequences: list[SequenceSpec] = field(default_factory=list)
    variants: list[str] | None = None
    """Variants to compare (default: the pipeline's default_variants)."""
    trials: int | None = None
    """RANSAC-seed trials (default: the pipeline's)."""
    seed: int | None = None
    """Base seed (default: the pipeline's)."""
    params: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Stage parameter overrides: ``{stage name: {param: value}}`` merged over the pipeline's."""
    variant_overrides: dict[str, VariantOverride] = field(default_factory=dict)
    """``{variant: {denoiser, params}}``: run another denoiser under this variant's row."""
    optional: bool = False
    """Skip this run (with a note) when its pipeline does not exist in this checkout."""


@dataclass
class SuiteConfig:
    """A regression suite (see the module docstring)."""

    name: str
    description: str = ""
    runs: list[RunSpec] = field(default_factory=list)
    tolerances: dict[str, Tolerance] = field(default_factory=dict)
    """Per-metric tolerances, merged over :data:`DEFAULT_TOLERANCES`; ``null`` drops a metric."""
    baseline: str | None = None
    """Baseline JSON (relative to the suite file); default ``tests/baselines/<name>.json``."""
    source: str = ""

    def all_tolerances(self) -> dict[str, Tolerance]:
        out = dict(DEFAULT_TOLERANCES)
        for k, v in self.tolerances.items():
            if v is None:
                out.pop(k, None)
            else:
                out[k] = v
        return out

    def baseline_path(self) -> Path:
        if self.baseline:
            p = Path(os.path.expanduser(self.baseline))
            if not p.is_absolute() and self.source:
                p = Path(self.source).parent / p
            return p
        return BASELINE_DIR / f"{self.name}.json"


def _parse_suite(data: Any, where: str) -> SuiteConfig:
    if not isinstance(data, dict):
        raise HarnessError(f"{where}: a suite file must hold a mapping")
    data = dict(data)
    runs_raw = data.pop("runs", None)
    tol_raw = data.pop("tolerances", None) or {}
    if not isinstance(runs_raw, list) or not runs_raw:
        raise HarnessError(f"{where}: 'runs' must be a non-empty list")
    if not isinstance(tol_raw, dict):
        raise HarnessError(f"{where}: 'tolerances' must be a mapping metric -> {{rel, abs, better}}")
    tolerances = {str(k): (None if v is None else from_dict(Tolerance, v, f"{where}: tolerances.{k}"))
                  for k, v in tol_raw.items()}
    runs = []
    for i, r in enumerate(runs_raw):
        w = f"{where}: runs[{i}]"
        if not isinstance(r, dict):
            raise HarnessError(f"{w}: expected a mapping")
        r = dict(r)
        seqs_raw = r.pop("sequences", None)
        if not isinstance(seqs_raw, list) or not seqs_raw:
            raise HarnessError(f"{w}: 'sequences' must be a non-empty list")
        seqs = [from_dict(SequenceSpec, {"name": s} if isinstance(s, str) else s, f"{w}.sequences[{j}]")
                for j, s in enumerate(seqs_raw)]
        ov_raw = r.pop("variant_overrides", None) or {}
        if not isinstance(ov_raw, dict):
            raise HarnessError(f"{w}: 'variant_overrides' must be a mapping variant -> {{denoiser, params}}")
        overrides = {str(k): from_dict(VariantOverride, v, f"{w}.variant_overrides.{k}") for k, v in ov_raw.items()}
        params = r.get("params") or {}
        if not isinstance(params, dict) or not all(isinstance(v, dict) for v in params.values()):
            raise HarnessError(f"{w}: 'params' must map a stage name to a mapping of parameters")
        spec = from_dict(RunSpec, r, w)
        spec.sequences, spec.variant_overrides, spec.params = seqs, overrides, dict(params)
        if spec.variants is not None and (not isinstance(spec.variants, list) or not spec.variants):
            raise HarnessError(f"{w}: 'variants' must be a non-empty list")
        runs.append(spec)
    cfg = from_dict(SuiteConfig, data, where)
    cfg.runs, cfg.tolerances, cfg.source = runs, tolerances, where
    labels = [f"{_pipeline_label(r.pipeline)}/{s.key}" for r in runs for s in r.sequences]
    dup = sorted({x for x in labels if labels.count(x) > 1})
    if dup:
        raise HarnessError(f"{where}: rows repeat ({', '.join(dup)}); give the sequences distinct 'label's")
    return cfg


def available_suites() -> list[str]:
    return sorted(p.stem for p in SUITE_DIR.glob("*.yaml"))


def load_suite(name_or_path: str | Path = "default") -> SuiteConfig:
    """A suite by name (``harness/suites/<name>.yaml``) or by YAML path."""
    import yaml

    path = Path(name_or_path)
    if not (path.suffix in (".yaml", ".yml") and path.exists()):
        cand = SUITE_DIR / f"{name_or_path}.yaml"
        if not cand.exists():
            if path.suffix in (".yaml", ".yml"):
                raise HarnessError(f"{path}: suite file not found")
            raise HarnessError(f"unknown suite {str(name_or_path)!r}; suites: {', '.join(available_suites()) or '(none)'}"
                               " (or pass a path to a .yaml file)")
        path = cand
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise HarnessError(f"{path}: cannot read suite ({str(exc).splitlines()[0]})") from None
    return _parse_suite(data, str(path))


def parse_suite(data: dict, where: str = "suite") -> SuiteConfig:
    """A suite from a plain mapping (what the YAML file holds)."""
    return _parse_suite(copy.deepcopy(data), where)


# ---------------------------------------------------------------------------------------------
# Running
# ---------------------------------------------------------------------------------------------

@dataclass
class SuiteResult:
    """What a suite run produced: row key -> compared metrics, and rows skipped on purpose."""

    suite: str
    rows: dict[str, dict[str, Any]]
    skipped: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    warnings: dict[str, dict[str, int]] = field(default_factory=dict)  # "<pipeline>/<seq>" -> runner warnings
    wall_s: float = 0.0


def _pipeline_label(p: str) -> str:
    return Path(p).stem if p.endswith((".yaml", ".yml")) else p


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
    vs = cfg.variant(variant)
    if vs.denoiser != "tidy":
        return None
    model = str(vs.params.get("model", "lite"))
    try:
        from tidy import weights as W
    except ImportError as exc:
        return f"tidy is not importable ({exc})"
    if model in W.PRETRAINED:
        path = W.pretrained_path(model)
        if not path.is_file():
            return f"shipped weights {path.relative_to(REPO_ROOT) if path.is_relative_to(REPO_ROOT) else path} not found"
    return None


def worsen(suite: SuiteConfig, variants: list[str], sigma: float = 6.0, stripe_sigma: float = 6.0) -> SuiteConfig:
    """A copy of ``suite`` whose ``variants`` (in every run that has them) use the ``add_noise``
    denoiser instead of their own, under their own rows: a self-test that the suite and its
    tolerances catch a worse front-end."""
    out = copy.deepcopy(suite)
    found = set()
    for r in out.runs:
        for v in variants:
            cfg_variants = r.variants
            if cfg_variants is None:
                from harness.pipeline import load_pipeline

                try:
                    cfg_variants = load_pipeline(r.pipeline).default_variants
                except HarnessError:
                    cfg_variants = []
            if v in cfg_variants:
                r.variant_overrides[v] = VariantOverride("add_noise", {"sigma": sigma, "stripe_sigma": stripe_sigma})
                found.add(v)
    missing = [v for v in variants if v not in found]
    if missing:
        raise HarnessError(f"--worsen: no run of suite {suite.name!r} has variant(s) {', '.join(missing)}")
    return out


def run_suite(suite: SuiteConfig, progress: Callable[[str], None] | None = None) -> SuiteResult:
    """Run every pipeline x sequence of ``suite`` once; returns the compared metrics per row.

    ``progress``: called with a one-line message before each run (the CLI prints it).
    """
    from harness.runner import run as run_pipeline

    t0 = time.perf_counter()
    tolerances = suite.all_tolerances()
    res = SuiteResult(suite=suite.name, rows={})
    # Resolve and check everything first, so a typo in the last run fails before minutes of work.
    resolved = [(run, _resolve_pipeline(run, suite)) for run in suite.runs]
    for run, cfg in resolved:
        for v in run.variants or (cfg.default_variants if cfg is not None else []):
            if cfg is not None:
                cfg.variant(v)
        for s in run.sequences:
            if s.synthetic is not None:
                _check_synthetic_keys(s)
    for run, cfg in resolved:
        if cfg is None:
            res.notes.append(f"pipeline {run.pipeline!r} not in this checkout: its rows are skipped")
            for s in run.sequences:
                for v in run.variants or []:
                    res.skipped[f"{run.pipeline}/{s.key}/{v}"] = f"pipeline {run.pipeline!r} not found"
            continue
        variants = list(run.variants or cfg.default_variants)
        runnable = []
        for v in variants:
            why = _skip_reason(cfg, v)
            if why is None:
                runnable.append(v)
                continue
            note = f"{cfg.name}: variant {v!r} skipped: {why}"
            if note not in res.notes:
                res.notes.append(note)
            for s in run.sequences:
                res.skipped[f"{cfg.name}/{s.key}/{v}"] = why
        if not runnable:
            continue
        for s in run.sequences:
            if progress is not None:
                progress(f"{cfg.name} on {s.key}: {', '.join(runnable)}")
            seq = s.open()
            rr = run_pipeline(cfg, seq, variants=runnable, max_frames=s.max_frames, trials=run.trials,
                              seed=run.seed, sinks=False, out=None)
            if rr.warnings:
                res.warnings[f"{cfg.name}/{s.key}"] = dict(rr.warnings)
            for v in runnable:
                res.rows[f"{cfg.name}/{s.key}/{v}"] = _row_metrics(rr.variants[v].metrics, tolerances)
    res.wall_s = time.perf_counter() - t0
    return res


def _clean_number(x: Any) -> Any:
    if isinstance(x, bool) or x is None:
        return x
    if isinstance(x, (int, float)) or hasattr(x, "__float__"):
        f = float(x)
        return f if math.isfinite(f) else None
    return x


def _row_metrics(metrics: dict[str, Any], tolerances: dict[str, Tolerance]) -> dict[str, Any]:
    """The compared subset of one variant's metrics (NaN -> None), plus ``failed`` and ``reason``."""
    out: dict[str, Any] = {}
    if FAIL_KEY in metrics:
        out[FAIL_KEY] = bool(metrics[FAIL_KEY])
        if metrics.get("reason"):
            out["reason"] = str(metrics["reason"])
    for k in tolerances:
        if k in metrics:
            out[k] = _clean_number(metrics[k])
    return out


# ---------------------------------------------------------------------------------------------
# Baseline files
# ---------------------------------------------------------------------------------------------

def load_baseline(path: str | Path) -> dict[str, Any]:
    """A baseline file: ``{"format", "suite", "rows": {key: {metric: value}}, ...}``."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise HarnessError(f"{path}: baseline not found; create it with `harness regress --update`") from None
    except (OSError, ValueError) as exc:
        raise HarnessError(f"{path}: cannot read baseline ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != BASELINE_FORMAT or not isinstance(data.get("rows"), dict):
        raise HarnessError(f"{path}: not a regress baseline (expected format {BASELINE_FORMAT!r} with 'rows')")
    return data


def _git_revision() -> str | None:
    from harness.runner import _git_revision as g

    return g()


def write_baseline(result: SuiteResult, path: str | Path, keep: dict[str, Any] | None = None) -> Path:
    """Write ``result`` as the baseline at ``path`` (temporary file + rename: never half a file).

    Rows the run skipped on purpose (``result.skipped``) keep their old values from ``keep``
    (the previous baseline), so updating without the TIDY weights does not drop TIDY's rows.
    """
    path = Path(path)
    rows = dict(sorted(result.rows.items()))
    kept = []
    if keep:
        for k, v in keep.get("rows", {}).items():
            if k in result.skipped and k not in rows:
                rows[k] = v
                kept.append(k)
    doc = {
        "format": BASELINE_FORMAT,
        "suite": result.suite,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "git_revision": _git_revision(),
        "machine": f"{platform.machine()} {platform.system()} python {platform.python_version()}",
        "kept_from_previous": sorted(kept),
        "rows": dict(sorted(rows.items())),
    }
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    except OSError as exc:
        raise HarnessError(f"{path}: cannot write the baseline ({exc.strerror or exc})") from None
    try:
        with os.fdopen(fd, "w") as f:
            f.write(json.dumps(doc, indent=1, sort_keys=False) + "\n")
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


# ---------------------------------------------------------------------------------------------
# Comparison
# ---------------------------------------------------------------------------------------------

@dataclass
class MetricDiff:
    """One metric of one row: baseline, now, and the verdict."""

    row: str
    metric: str
    old: Any
    new: Any
    allowed: float | None = None
    status: str = "ok"  # ok | regressed | improved | new | missing
    note: str = ""

    @property
    def delta(self) -> float | None:
        if isinstance(self.old, bool) or isinstance(self.new, bool):
            return None
        if isinstance(self.old, (int, float)) and isinstance(self.new, (int, float)):
            return float(self.new) - float(self.old)
        return None


@dataclass
class RowReport:
    key: str
    status: str  # ok | regressed | improved | new | missing | skipped
    diffs: list[MetricDiff] = field(default_factory=list)
    note: str = ""


@dataclass
class RegressReport:
    """The verdict of :func:`compare`; ``ok`` is False when any row regressed."""

    suite: str
    rows: list[RowReport]
    baseline_path: str = ""
    tolerance_scale: float = 1.0
    notes: list[str] = field(default_factory=list)
    wall_s: float = 0.0

    @property
    def regressions(self) -> list[RowReport]:
        return [r for r in self.rows if r.status in ("regressed", "missing")]

    @property
    def ok(self) -> bool:
        return not self.regressions

    def counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for r in self.rows:
            out[r.status] = out.get(r.status, 0) + 1
        return out

    def table(self, only_changed: bool = False) -> str:
        """Old, new and delta of every compared metric, one line each; rows marked by verdict."""
        kw = max([len("row")] + [len(r.key) for r in self.rows])
        lines = [f"{'row':<{kw}} {'metric':<19} {'baseline':>10} {'now':>10} {'delta':>10} {'allowed':>9}  verdict"]
        lines.append("-" * len(lines[0]))
        blank = f"{'-':<19} {'':>10} {'':>10} {'':>10} {'':>9}"
        for r in self.rows:
            if r.status == "skipped":
                lines.append(f"{r.key:<{kw}} {blank}  skipped: {r.note}")
                continue
            if r.status in ("new", "missing") and not r.diffs:
                lines.append(f"{r.key:<{kw}} {blank}  {r.status}: {r.note}")
                continue
            shown = 0
            for d in r.diffs:
                if only_changed and d.status == "ok":
                    continue
                verdict = d.status.upper() if d.status == "regressed" else d.status
                if d.note:
                    verdict += f" ({d.note})"
                lines.append(f"{r.key:<{kw}} {d.metric:<19} {_fmt(d.old):>10} {_fmt(d.new):>10} "
                             f"{_fmt(d.delta, True):>10} {_fmt(d.allowed):>9}  {verdict}")
                shown += 1
            if not shown:
                lines.append(f"{r.key:<{kw}} {blank}  {r.status}: {r.note or f'{len(r.diffs)} metrics within tolerance'}")
        c = self.counts()
        lines.append("")
        lines.append(f"suite {self.suite}: {len(self.rows)} rows: " + ", ".join(f"{v} {k}" for k, v in sorted(c.items()))
                     + f" (tolerance scale {self.tolerance_scale:g}; baseline {self.baseline_path})")
        return "\n".join(lines)

    def regression_lines(self) -> list[str]:
        """One line per offending row: what moved, from what to what."""
        out = []
        for r in self.regressions:
            bad = [d for d in r.diffs if d.status in ("regressed", "missing")]
            what = "; ".join(f"{d.metric} {_fmt(d.old)} -> {_fmt(d.new)}" + (f" ({d.note})" if d.note else "")
                             for d in bad) or r.note
            out.append(f"{r.key}: {what}")
        return out


def _fmt(x: Any, signed: bool = False) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "Fail" if x else "ok"
    if isinstance(x, (int, float)):
        x = float(x)
        if not math.isfinite(x):
            return "nan"
        a = abs(x)
        s = f"{x:+.4g}" if signed else f"{x:.4g}"
        return s if a >= 1e-4 or a == 0 else (f"{x:+.2e}" if signed else f"{x:.2e}")
    return str(x)


def _num(x: Any) -> float | None:
    if x is None or isinstance(x, bool):
        return None
    try:
        f = float(x)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def compare_row(key: str, old: dict[str, Any], new: dict[str, Any], tolerances: dict[str, Tolerance],
                scale: float = 1.0) -> RowReport:
    """Verdict for one row (see the module docstring for the rules)."""
    diffs: list[MetricDiff] = []
    old_fail, new_fail = bool(old.get(FAIL_KEY, False)), bool(new.get(FAIL_KEY, False))
    if FAIL_KEY in old or FAIL_KEY in new:
        if not old_fail and new_fail:
            diffs.append(MetricDiff(key, FAIL_KEY, False, True, status="regressed",
                                    note=f"now Fail: {new.get('reason', '')}".strip()))
            return RowReport(key, "regressed", diffs)
        if old_fail and not new_fail:
            diffs.append(MetricDiff(key, FAIL_KEY, True, False, status="improved", note="was Fail, now works"))
        else:
            diffs.append(MetricDiff(key, FAIL_KEY, old_fail, new_fail, status="ok"))
        if old_fail and new_fail:
            return RowReport(key, "ok", diffs, note="Fail in both")
    for metric, tol in tolerances.items():
        if metric not in old and metric not in new:
            continue
        o, n = _num(old.get(metric)), _num(new.get(metric))
        if metric not in old:
            diffs.append(MetricDiff(key, metric, None, n, status="new"))
            continue
        if o is None and n is None:
            diffs.append(MetricDiff(key, metric, None, None, status="ok"))
            continue
        if o is None:
            status = "improved" if old_fail else "new"
            diffs.append(MetricDiff(key, metric, None, n, status=status, note="no baseline value"))
            continue
        if n is None:
            diffs.append(MetricDiff(key, metric, o, None, status="regressed", note="no value now"))
            continue
        allowed = tol.allowed(o, scale)
        d = n - o
        worse = d if tol.better == "lower" else -d if tol.better == "higher" else abs(d)
        better = -d if tol.better == "lower" else d if tol.better == "higher" else 0.0
        # A hair of float slack, so a value exactly at the limit is not a regression.
        eps = 1e-12 * max(1.0, abs(o))
        if worse > allowed + eps:
            status = "regressed"
        elif better > allowed + eps:
            status = "improved"
        else:
            status = "ok"
        diffs.append(MetricDiff(key, metric, o, n, allowed=allowed, status=status))
    statuses = {d.status for d in diffs}
    row_status = "regressed" if "regressed" in statuses else "improved" if "improved" in statuses else "ok"
    return RowReport(key, row_status, diffs)


def compare(result: SuiteResult, baseline: dict[str, Any], tolerances: dict[str, Tolerance],
            scale: float = 1.0, baseline_path: str | Path = "") -> RegressReport:
    """Compare a suite run with a baseline; see the module docstring for the rules."""
    if scale <= 0 or not math.isfinite(scale):
        raise HarnessError(f"--tolerance-scale must be a positive number, got {scale}")
    base_rows: dict[str, Any] = baseline.get("rows", {})
    rows: list[RowReport] = []
    for key in sorted(set(base_rows) | set(result.rows) | set(result.skipped)):
        if key in result.skipped:
            rows.append(RowReport(key, "skipped", note=result.skipped[key]))
        elif key not in result.rows:
            rows.append(RowReport(key, "missing", note="in the baseline but not produced by this suite run"))
        elif key not in base_rows:
            rows.append(RowReport(key, "new", note="no baseline row; run `harness regress --update` to record it"))
        else:
            rows.append(compare_row(key, base_rows[key], result.rows[key], tolerances, scale))
    notes = list(result.notes)
    if baseline.get("suite") not in (None, result.suite):
        notes.append(f"baseline was written for suite {baseline.get('suite')!r}, not {result.suite!r}")
    return RegressReport(result.suite, rows, str(baseline_path), scale, notes, result.wall_s)


def regress(suite: SuiteConfig | str | Path = "default", baseline: str | Path | None = None, *,
            update: bool = False, tolerance_scale: float = 1.0,
            progress: Callable[[str], None] | None = None) -> tuple[RegressReport | None, SuiteResult]:
    """Run ``suite`` and compare with (or, ``update=True``, rewrite) its baseline.

    Returns ``(report, result)``; ``report`` is None after an update.
    """
    cfg = suite if isinstance(suite, SuiteConfig) else load_suite(suite)
    path = Path(baseline) if baseline is not None else cfg.baseline_path()
    if tolerance_scale <= 0 or not math.isfinite(tolerance_scale):
        raise HarnessError(f"--tolerance-scale must be a positive number, got {tolerance_scale}")
    old = None
    if not update:
        old = load_baseline(path)  # fail before minutes of running when it is missing
    elif path.is_file():
        try:
            old = load_baseline(path)
        except HarnessError:
            old = None
    result = run_suite(cfg, progress=progress)
    if update:
        write_baseline(result, path, keep=old)
        return None, result
    return compare(result, old, cfg.all_tolerances(), tolerance_scale, path), result
