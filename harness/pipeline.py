"""Pipeline definitions (``harness/pipelines/*.yaml``, shipped in the package) loaded into typed dataclasses.

A pipeline names its branch stages (run per variant, per trial, in order), its sinks (see every
variant of a frame), the tone mapping applied to 16-bit input, and the *variants* it can compare;
a variant is a denoiser choice (``none``, ``tidy``, ``median``, ...). Unknown keys, stages or
variant names fail with the list of valid ones.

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
class PipelineConfig:
    name: str
    description: str = ""
    stages: list[StageSpec] = field(default_factory=list)
    sinks: list[StageSpec] = field(default_factory=list)
    variants: dict[str, VariantSpec] = field(default_factory=dict)
    default_variants: list[str] = field(default_factory=lambda: ["none", "tidy"])
    tonemap: TonemapSpec = field(default_factory=TonemapSpec)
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
    variants = {
        str(k): from_dict(VariantSpec, v, f"{where}: variants.{k}") for k, v in (data.pop("variants", {}) or {}).items()
    }
    tonemap = from_dict(TonemapSpec, data.pop("tonemap", {}), f"{where}: tonemap")
    cfg = from_dict(PipelineConfig, data, where)
    cfg.stages, cfg.sinks, cfg.variants, cfg.tonemap = stages, sinks, variants, tonemap
    cfg.source = where
    validate(cfg)
    return cfg


def validate(cfg: PipelineConfig) -> None:
    """Check stage names, stage params, variant denoisers and defaults; raise HarnessError."""
    from harness.config import from_dict as _fd
    from harness.stages.denoiser_registry import check_denoiser_name
    from harness.stages.registry import get_stage_class

    where = cfg.source or f"pipeline {cfg.name!r}"
    for kind, specs in (("stages", cfg.stages), ("sinks", cfg.sinks)):
        for spec in specs:
            cls = get_stage_class(spec.name, where)
            _fd(cls.Config, spec.params, f"{where}: {kind}.{spec.name}.params")
    for name, v in cfg.variants.items():
        check_denoiser_name(v.denoiser, f"{where}: variant {name!r}")
    for name in cfg.default_variants:
        cfg.variant(name)
    if cfg.tonemap.method not in ("fieldscale_video", "fixed_sequence"):
        raise HarnessError(f"{where}: tonemap.method must be fieldscale_video or fixed_sequence, got {cfg.tonemap.method!r}")
    if cfg.trials < 1:
        raise HarnessError(f"{where}: trials must be >= 1")


def available_pipelines() -> list[str]:
    return sorted(p.stem for p in PIPELINE_DIR.glob("*.yaml"))


def load_pipeline(name_or_path: str | Path) -> PipelineConfig:
    """A pipeline by preset name (``tio``, ``depth``, ...) or by YAML path."""
    import yaml

    path = Path(name_or_path)
    if not (path.suffix in (".yaml", ".yml") and path.exists()):
        path = PIPELINE_DIR / f"{name_or_path}.yaml"
        if not path.exists():
            raise HarnessError(
                f"unknown pipeline {str(name_or_path)!r}; presets: {', '.join(available_pipelines()) or '(none)'}"
                f" (or pass a path to a .yaml file)"
            )
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise HarnessError(f"{path}: cannot read pipeline ({str(exc).splitlines()[0]})") from None
    return _parse(data, str(path))
