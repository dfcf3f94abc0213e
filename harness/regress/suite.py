"""The suite model of ``harness regress``: typed suite configuration, parsing and loading suites.

A suite (YAML, loaded into :class:`SuiteConfig`) lists :class:`RunSpec` s: a pipeline, its
:class:`SequenceSpec` s, the variants to compare, the trials and stage-parameter overrides; the
per-metric :class:`Tolerance` s say how far each metric may move. :func:`worsen`,
:func:`impersonate` and :func:`with_params` derive the gate's self-tests: a deliberately worse
denoiser, a weaker denoiser under a stronger one's row, a stage parameter changed (a broken
odometry).
"""

from __future__ import annotations

import copy
import dataclasses
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harness.config import from_dict
from harness.errors import HarnessError

# Package data: harness/suites/ holds each suite's YAML and, beside it, its baseline JSON.
SUITE_DIR = Path(__file__).resolve().parents[1] / "suites"
BETTER = ("lower", "higher", "both")
DEFAULT_LEVEL = 0.0002
"""The per-metric level of the one-sided rank test. A default-suite run makes many such tests that
the margin does not settle (the trajectory metrics of every vo and tio row, whose trials spread
by more than their tolerance), so the level is this low for a whole run to raise a false alarm in
about 1 % of runs, the target that :mod:`harness.regress.calibration` checks on the baseline's
own trials."""
DEFAULT_SUCCESS_LEVEL = 0.01
"""The level of Fisher's one-sided test of the share of working trials: one test a row, and only
the rows whose baseline failed in some trials can raise a false alarm, so it can be higher than the
per-metric level."""
DEFAULT_SUCCESS_MARGIN = 0.25
"""The practical margin on the share of working trials: a drop by more than this (and significant
by Fisher's one-sided test) is a regression."""
CHECK_SEED_OFFSET = 1_000_000
"""Added to a run's seed in a check (not in ``--update``): trial ``k`` of a check is seeded
``seed + CHECK_SEED_OFFSET + 1000 k``, the baseline's ``seed + 1000 k``, so a check's trials never
repeat the baseline's (they are disjoint while a baseline has fewer than 1000 trials)."""


# ---------------------------------------------------------------------------------------------
# Typed suite configuration
# ---------------------------------------------------------------------------------------------

@dataclass
class Tolerance:
    """How far one metric may move before it counts as a regression: the practical margin.

    The allowed change is ``max(abs, rel * |baseline value|)`` (times ``--tolerance-scale``); for a
    metric with trials on both sides the baseline value is the median of its working trials, and
    the move is the Hodges-Lehmann effect of the new trials against the baseline's (a ratio when
    ``ratio`` is set, else a shift), which must also be significant by the one-sided rank test.
    """

    rel: float = 0.0
    """Relative part, a fraction of the baseline value (0.15 = 15 %)."""
    abs: float = 0.0
    """Absolute part, in the metric's units (a floor for values near zero)."""
    better: str = "lower"
    """Which direction is good: lower (errors), higher (counts, ratios of good things) or both."""
    ratio: bool = False
    """Measure the effect as the ratio new / baseline (positive metrics whose trials spread by a
    factor, such as ATE): a ratio ``r`` is a move of ``(r - 1) * |baseline median|``."""

    def __post_init__(self) -> None:
        if self.better not in BETTER:
            raise HarnessError(f"tolerance: better must be one of {', '.join(BETTER)}, got {self.better!r}")
        if self.rel < 0 or self.abs < 0:
            raise HarnessError(f"tolerance: rel and abs must be >= 0, got rel={self.rel}, abs={self.abs}")

    def allowed(self, old: float, scale: float = 1.0) -> float:
        return max(self.abs, self.rel * abs(old)) * scale


DEFAULT_TOLERANCES: dict[str, Tolerance] = {
    # tio: odometry (metres / degrees) and track statistics
    "ate_rmse": Tolerance(rel=0.15, abs=0.002, better="lower", ratio=True),
    "rpe_trans_rmse": Tolerance(rel=0.20, abs=0.002, better="lower", ratio=True),
    "rpe_rot_deg": Tolerance(rel=0.20, abs=0.05, better="lower", ratio=True),
    "coverage": Tolerance(abs=0.05, better="higher"),
    "static_ratio": Tolerance(abs=0.03, better="lower"),
    "features_per_frame": Tolerance(rel=0.10, abs=2.0, better="higher"),
    "mean_track_length": Tolerance(rel=0.15, abs=0.5, better="higher"),
    "inlier_ratio": Tolerance(abs=0.05, better="higher"),
    # tio and depth: temporal stability against the clean frames (grey levels; None without them)
    "flicker": Tolerance(rel=0.20, abs=0.1, better="lower"),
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
TRIALS_KEY = "trials"
"""A row's per-trial values: ``{metric: [value per trial]}`` (``None`` where a trial has none)."""
SUCCESS_KEY = "success"
"""The per-trial success in ``trials``: 1 when the trial was evaluated and did not fail, else 0."""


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
        """The :class:`~harness.core.sequence.Sequence` this spec describes."""
        if self.synthetic is not None:
            from harness.datasets.synthetic.sequence import SyntheticSequence

            _check_synthetic_keys(self)
            return SyntheticSequence(**self.synthetic)
        from harness.datasets import open_sequence

        return open_sequence(self.name, dataset=self.dataset)


def _check_synthetic_keys(spec: SequenceSpec) -> None:
    from harness.datasets.synthetic.sequence import SyntheticConfig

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
    """Perturbation trials of a check (default: the pipeline's)."""
    baseline_trials: int | None = None
    """Trials when the baseline is written (``--update``; default: ``trials``). More baseline trials
    than a check runs give the rank test more power at the same level."""
    seed: int | None = None
    """Base seed (default: the pipeline's); a check adds :data:`CHECK_SEED_OFFSET` to it."""
    params: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Stage parameter overrides: ``{stage name: {param: value}}`` merged over the pipeline's."""
    variant_overrides: dict[str, VariantOverride] = field(default_factory=dict)
    """``{variant: {denoiser, params}}``: run another denoiser under this variant's row."""
    optional: bool = False
    """Skip this run (with a note) when its pipeline does not exist in this checkout."""


@dataclass
class SuiteConfig:
    """A regression suite (see the :mod:`harness.regress` docstring)."""

    name: str
    description: str = ""
    runs: list[RunSpec] = field(default_factory=list)
    tolerances: dict[str, Tolerance] = field(default_factory=dict)
    """Per-metric tolerances, merged over :data:`DEFAULT_TOLERANCES`; ``null`` drops a metric."""
    baseline: str | None = None
    """Baseline JSON (relative to the suite file); default ``<name>.json`` beside the suite file."""
    level: float = DEFAULT_LEVEL
    """Per-metric level of the one-sided tests (see :data:`DEFAULT_LEVEL`)."""
    success_margin: float = DEFAULT_SUCCESS_MARGIN
    """Practical margin on the share of working trials (see :data:`DEFAULT_SUCCESS_MARGIN`)."""
    success_level: float = DEFAULT_SUCCESS_LEVEL
    """Level of Fisher's test of the share of working trials (see :data:`DEFAULT_SUCCESS_LEVEL`)."""
    source: str = ""

    def __post_init__(self) -> None:
        for name in ("level", "success_level"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0 < v < 1):
                raise HarnessError(f"suite {self.name}: {name} must be a number in (0, 1), got {v!r}")
        if not (isinstance(self.success_margin, (int, float)) and 0 <= self.success_margin < 1):
            raise HarnessError(f"suite {self.name}: success_margin must be a number in [0, 1), "
                               f"got {self.success_margin!r}")

    def all_tolerances(self) -> dict[str, Tolerance]:
        out = dict(DEFAULT_TOLERANCES)
        for k, v in self.tolerances.items():
            if v is None:
                out.pop(k, None)
            else:
                out[k] = v
        return out

    def baseline_path(self) -> Path:
        """Where the baseline is read and (``--update``) written: ``baseline`` if set (relative to the
        suite file), else ``<name>.json`` beside the suite file; a suite built in memory has no file,
        so its default is ``harness/suites/<name>.json``. A built-in suite in a checkout (editable
        install) therefore reads and rewrites the committed ``harness/suites/<name>.json``."""
        from_file = self.source.endswith((".yaml", ".yml"))  # load_suite sets source to the file's path
        folder = Path(self.source).parent if from_file else SUITE_DIR
        if self.baseline:
            p = Path(os.path.expanduser(self.baseline))
            return p if p.is_absolute() else folder / p
        return folder / f"{self.name}.json"


def _pipeline_label(p: str) -> str:
    return Path(p).stem if p.endswith((".yaml", ".yml")) else p


# ---------------------------------------------------------------------------------------------
# Parsing and loading
# ---------------------------------------------------------------------------------------------

def _parse_suite(data: Any, where: str) -> SuiteConfig:
    if not isinstance(data, dict):
        raise HarnessError(f"{where}: a suite file must hold a mapping")
    data = dict(data)
    if "band_widen" in data:
        raise HarnessError(f"{where}: 'band_widen' belonged to the band rule, which is gone (the gate is a "
                           "one-sided rank test with the tolerance as margin); delete the key, or set 'level'")
    runs_raw = data.pop("runs", None)
    tol_raw = data.pop("tolerances", None) or {}
    if not isinstance(runs_raw, list) or not runs_raw:
        raise HarnessError(f"{where}: 'runs' must be a non-empty list")
    if not isinstance(tol_raw, dict):
        raise HarnessError(f"{where}: 'tolerances' must be a mapping metric -> {{rel, abs, better}}")
    tolerances = _parse_tolerances(tol_raw, where)
    runs = [_parse_run(r, f"{where}: runs[{i}]") for i, r in enumerate(runs_raw)]
    cfg = from_dict(SuiteConfig, data, where)
    cfg.runs, cfg.tolerances, cfg.source = runs, tolerances, where
    _check_unique_rows(runs, where)
    return cfg


def _parse_tolerances(tol_raw: dict, where: str) -> dict[str, Tolerance | None]:
    """``{metric: {rel, abs, better}}``; a ``null`` entry stays None (it drops a default metric)."""
    return {str(k): (None if v is None else from_dict(Tolerance, v, f"{where}: tolerances.{k}"))
            for k, v in tol_raw.items()}


def _parse_run(r: Any, w: str) -> RunSpec:
    """One entry of ``runs:``; ``w`` names it in error messages (``<file>: runs[<i>]``)."""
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
    return spec


def _check_unique_rows(runs: list[RunSpec], where: str) -> None:
    # Two runs of one pipeline on one sequence label would write the same row keys.
    labels = [f"{_pipeline_label(r.pipeline)}/{s.key}" for r in runs for s in r.sequences]
    dup = sorted({x for x in labels if labels.count(x) > 1})
    if dup:
        raise HarnessError(f"{where}: rows repeat ({', '.join(dup)}); give the sequences distinct 'label's")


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
# Derived suites
# ---------------------------------------------------------------------------------------------

def _run_variants(r: RunSpec) -> list[str]:
    if r.variants is not None:
        return list(r.variants)
    from harness.pipeline import load_pipeline

    try:
        return list(load_pipeline(r.pipeline).default_variants)
    except HarnessError:
        return []


def impersonate(suite: SuiteConfig, swaps: dict[str, str]) -> SuiteConfig:
    """A copy of ``suite`` in which each ``row variant -> other variant`` of ``swaps`` runs the other
    variant's denoiser under the row's own baseline (``tidy=destripe``: the destriper posing as
    TIDY): a self-test that the gate tells the two apart where the baseline separates them."""
    from harness.pipeline import load_pipeline

    out = copy.deepcopy(suite)
    found = set()
    for r in out.runs:
        have = _run_variants(r)
        for row, other in swaps.items():
            if row in have:
                vs = load_pipeline(r.pipeline).variant(other)
                r.variant_overrides[row] = VariantOverride(vs.denoiser, dict(vs.params))
                found.add(row)
    missing = [v for v in swaps if v not in found]
    if missing:
        raise HarnessError(f"--swap: no run of suite {suite.name!r} has variant(s) {', '.join(missing)}")
    return out


def with_params(suite: SuiteConfig, params: dict[str, dict[str, Any]]) -> SuiteConfig:
    """A copy of ``suite`` with stage parameters overridden in every run whose pipeline has the stage
    (``{"odometry": {"use_gyro": False}}``: a broken odometry, which the gate must catch)."""
    from harness.pipeline import load_pipeline

    out = copy.deepcopy(suite)
    used = set()
    for r in out.runs:
        try:
            stages = {st.name for st in load_pipeline(r.pipeline).stages}
        except HarnessError:
            continue
        for stage, kv in params.items():
            if stage in stages:
                r.params[stage] = {**r.params.get(stage, {}), **kv}
                used.add(stage)
    missing = sorted(set(params) - used)
    if missing:
        raise HarnessError(f"--param: no run of suite {suite.name!r} has stage(s) {', '.join(missing)}")
    return out


def worsen(suite: SuiteConfig, variants: list[str], sigma: float = 6.0, stripe_sigma: float = 6.0) -> SuiteConfig:
    """A copy of ``suite`` whose ``variants`` (in every run that has them) use the ``add_noise``
    denoiser instead of their own, under their own rows: a self-test that the suite and its
    tolerances catch a worse front-end."""
    out = copy.deepcopy(suite)
    found = set()
    for r in out.runs:
        cfg_variants = _run_variants(r)
        for v in variants:
            if v in cfg_variants:
                r.variant_overrides[v] = VariantOverride("add_noise", {"sigma": sigma, "stripe_sigma": stripe_sigma})
                found.add(v)
    missing = [v for v in variants if v not in found]
    if missing:
        raise HarnessError(f"--worsen: no run of suite {suite.name!r} has variant(s) {', '.join(missing)}")
    return out
