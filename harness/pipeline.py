"""Pipeline definitions (``harness/pipelines/*.yaml``, shipped in the package) loaded into typed dataclasses.

A pipeline names its branch stages (run per variant, per trial, in order), its sinks (see every
variant of a frame), the tone mapping applied to 16-bit input, and the *variants* it can compare;
a variant is a denoiser choice (``none``, ``tidy``, ``median``, ...). The presets share one
variant set, ``harness/pipelines/variants.yaml``: a pipeline takes it with ``variants_file``, drops
what it does not offer with ``drop_variants`` and adds or overrides its own under ``variants``.
Unknown keys, stages, variant or denoiser names fail with the list of valid ones.

Example:
    >>> p = load_pipeline("tio")
    >>> [s.name for s in p.stages]
    ['klt', 'odometry']
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harness.config import from_dict
from harness.errors import HarnessError

# Package data: the presets travel with the code (a wheel too), found beside this file.
PIPELINE_DIR = Path(__file__).resolve().parent / "pipelines"
VARIANTS_FILE = "variants.yaml"
"""The presets' shared variant set in :data:`PIPELINE_DIR`; not a pipeline itself."""


@dataclass
class StageSpec:
    """One stage: its registry name and its parameters (validated against the stage's Config)."""

    name: str
    params: dict[str, Any] = field(default_factory=dict)


@dataclass
class VariantSpec:
    """One denoiser choice; ``denoiser`` is a name from :mod:`harness.stages.denoiser_registry`."""

    denoiser: str
    params: dict[str, Any] = field(default_factory=dict)
    description: str = ""


@dataclass
class TonemapSpec:
    """How 16-bit frames become 8-bit, in a temporally stable way.

    ``method``: ``fieldscale_video`` (Fieldscale fields smoothed over time) or ``fixed_sequence``
    (one range for the whole sequence, from percentiles of the first ``calib_frames`` frames, widened
    by ``margin`` of the span). 8-bit input is passed through unchanged.
    """

    method: str = "fixed_sequence"
    lo_percentile: float = 0.5
    hi_percentile: float = 99.5
    calib_frames: int = 1
    margin: float = 0.05
    params: dict[str, Any] = field(default_factory=dict)


@dataclass
class CompareSpec:
    """How a run's table compares its variants (``compare:`` in a pipeline file; the statistics are
    :mod:`harness.eval.compare`)."""

    references: list[str] | str = field(default_factory=lambda: ["none", "tidy"])
    """Each variant is compared with each of these that ran (``all``: every pair)."""
    alpha: float = 0.05
    """The family-wise error rate of the table's verdicts (Holm over its comparisons)."""
    margin: float = 1.11
    """Equivalence margin on the ATE ratio (``1/margin .. margin``)."""


@dataclass
class PipelineConfig:
    name: str
    description: str = ""
    stages: list[StageSpec] = field(default_factory=list)
    sinks: list[StageSpec] = field(default_factory=list)
    variants: dict[str, VariantSpec] = field(default_factory=dict)
    """This pipeline's variants: those of ``variants_file`` less ``drop_variants``, then its own."""
    variants_file: str = ""
    """A YAML file holding ``variants:`` (relative to the pipeline file, else in the presets' folder)."""
    drop_variants: list[str] = field(default_factory=list)
    """Variants of ``variants_file`` this pipeline does not offer."""
    default_variants: list[str] = field(default_factory=lambda: ["none", "tidy"])
    tonemap: TonemapSpec = field(default_factory=TonemapSpec)
    compare: CompareSpec = field(default_factory=CompareSpec)
    trials: int = 3
    seed: int = 0
    source: str = ""

    def variant(self, name: str) -> VariantSpec:
        if name not in self.variants:
            raise HarnessError(
                f"pipeline {self.name!r}: unknown variant {name!r}; valid variants: {', '.join(self.variants)}"
            )
        return self.variants[name]


def _parse(data: dict, where: str) -> PipelineConfig:
    if not isinstance(data, dict):
        raise HarnessError(f"{where}: a pipeline file must hold a mapping")
    data = dict(data)

    def _stages(key: str) -> list[StageSpec]:
        items = data.pop(key, []) or []
        if not isinstance(items, list):
            raise HarnessError(f"{where}: {key!r} must be a list of stages")
        out = []
        for i, item in enumerate(items):
            if isinstance(item, str):
                item = {"name": item}
            out.append(from_dict(StageSpec, item, f"{where}: {key}[{i}]"))
        return out

    stages, sinks = _stages("stages"), _stages("sinks")
    own = _variants(data.pop("variants", {}), where)
    tonemap = from_dict(TonemapSpec, data.pop("tonemap", {}), f"{where}: tonemap")
    compare = from_dict(CompareSpec, data.pop("compare", {}) or {}, f"{where}: compare")
    cfg = from_dict(PipelineConfig, data, where)
    variants = _shared_variants(cfg, where)
    variants.update(own)
    cfg.stages, cfg.sinks, cfg.variants, cfg.tonemap, cfg.compare = stages, sinks, variants, tonemap, compare
    cfg.source = where
    validate(cfg)
    return cfg


def _variants(raw: Any, where: str) -> dict[str, VariantSpec]:
    """``{name: {denoiser, params, description}}`` -> typed variants, in file order."""
    if not isinstance(raw or {}, dict):
        raise HarnessError(f"{where}: 'variants' must be a mapping of variant name -> {{denoiser, params}}")
    return {str(k): from_dict(VariantSpec, v, f"{where}: variants.{k}") for k, v in (raw or {}).items()}


def _shared_variants(cfg: PipelineConfig, where: str) -> dict[str, VariantSpec]:
    """The variants of ``cfg.variants_file`` less ``cfg.drop_variants`` (none without a file)."""
    import yaml

    if not isinstance(cfg.drop_variants, list):
        raise HarnessError(f"{where}: drop_variants must be a list of variant names")
    if not cfg.variants_file:
        if cfg.drop_variants:
            raise HarnessError(f"{where}: drop_variants without a variants_file to drop them from")
        return {}
    rel = Path(cfg.variants_file)
    here = Path(where).parent / rel if where.endswith((".yaml", ".yml")) else rel
    path = next((p for p in (here, PIPELINE_DIR / rel) if p.is_file()), None)
    if path is None:
        raise HarnessError(f"{where}: variants_file {cfg.variants_file!r} not found beside the pipeline or in {PIPELINE_DIR}")
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise HarnessError(f"{path}: cannot read variants ({str(exc).splitlines()[0]})") from None
    if not isinstance(data, dict) or set(data) != {"variants"}:
        raise HarnessError(f"{path}: a variants file holds one key, 'variants'")
    shared = _variants(data["variants"], str(path))
    unknown = [v for v in cfg.drop_variants if v not in shared]
    if unknown:
        raise HarnessError(f"{where}: drop_variants names {', '.join(map(repr, unknown))}, not in {path.name}; "
                           f"its variants: {', '.join(shared)}")
    return {k: v for k, v in shared.items() if k not in cfg.drop_variants}


def validate(cfg: PipelineConfig) -> None:
    """Check stage names, stage params, variant denoisers and defaults; raise HarnessError."""
    from harness.config import from_dict as _fd
    from harness.sinks.registry import get_sink_class
    from harness.stages.denoiser_registry import check_denoiser_name
    from harness.stages.registry import get_stage_class

    where = cfg.source or f"pipeline {cfg.name!r}"
    for kind, specs, get_class in (("stages", cfg.stages, get_stage_class), ("sinks", cfg.sinks, get_sink_class)):
        for spec in specs:
            cls = get_class(spec.name, where)
            _fd(cls.Config, spec.params, f"{where}: {kind}.{spec.name}.params")
    for name, v in cfg.variants.items():
        check_denoiser_name(v.denoiser, f"{where}: variant {name!r}")
    for name in cfg.default_variants:
        cfg.variant(name)
    if cfg.tonemap.method not in ("fieldscale_video", "fixed_sequence"):
        raise HarnessError(f"{where}: tonemap.method must be fieldscale_video or fixed_sequence, got {cfg.tonemap.method!r}")
    if cfg.trials < 1:
        raise HarnessError(f"{where}: trials must be >= 1")
    c = cfg.compare
    if isinstance(c.references, str) and c.references != "all":
        raise HarnessError(f"{where}: compare.references must be a list of variant names or 'all', got {c.references!r}")
    if not 0.0 < c.alpha < 0.5:
        raise HarnessError(f"{where}: compare.alpha must lie in (0, 0.5), got {c.alpha}")
    if not c.margin > 1.0:
        raise HarnessError(f"{where}: compare.margin must be above 1 (a ratio), got {c.margin}")


def available_pipelines() -> list[str]:
    """The preset names: the pipeline files shipped in :data:`PIPELINE_DIR`."""
    return sorted(p.stem for p in PIPELINE_DIR.glob("*.yaml") if p.name != VARIANTS_FILE)


def load_pipeline(name_or_path: str | Path) -> PipelineConfig:
    """A pipeline by preset name (``tio``, ``depth``, ...) or by YAML path."""
    import yaml

    path = Path(name_or_path)
    if not (path.suffix in (".yaml", ".yml") and path.exists()):
        path = PIPELINE_DIR / f"{name_or_path}.yaml"
        if not path.exists() or path.name == VARIANTS_FILE:
            raise HarnessError(
                f"unknown pipeline {str(name_or_path)!r}; presets: {', '.join(available_pipelines()) or '(none)'}"
                f" (or pass a path to a .yaml file)"
            )
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise HarnessError(f"{path}: cannot read pipeline ({str(exc).splitlines()[0]})") from None
    return _parse(data, str(path))
