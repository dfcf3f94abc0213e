"""The stage registry: a plain dict of built-in stages plus the ``harness.stages`` entry points.

A third party adds a stage by declaring, in its own package::

    [project.entry-points."harness.stages"]
    my_stage = "my_pkg.stages:MyStage"

where ``MyStage`` subclasses :class:`harness.stages.base.Stage` and has a ``Config`` dataclass.
Sinks have their own registry one layer up (:mod:`harness.sinks.registry`). Built-ins are listed by
import path so nothing heavy loads at start-up.
"""

from __future__ import annotations

from importlib.metadata import entry_points

from harness.errors import HarnessError

BUILTIN_STAGES: dict[str, str] = {
    "klt": "harness.stages.klt_stage:KLTStage",
    "odometry": "harness.stages.odometry_stage:OdometryStage",
    "depth": "harness.stages.depth_stage:DepthStage",
}

ENTRY_POINT_GROUP = "harness.stages"


def available_stages() -> dict[str, str]:
    """Name -> ``module:attr`` for built-ins and installed plug-ins (plug-ins cannot shadow built-ins)."""
    stages = dict(BUILTIN_STAGES)
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        stages.setdefault(ep.name, ep.value)
    return stages


def get_stage_class(name: str, where: str = "pipeline"):
    """The stage class registered as ``name``; an unknown name is a one-line :class:`HarnessError`
    naming ``where`` and listing the valid stages."""
    stages = available_stages()
    if name not in stages:
        raise HarnessError(f"{where}: unknown stage {name!r}; valid stages: {', '.join(sorted(stages))}")
    from harness.plugins import load_object

    return load_object(stages[name], "stage", name, where)
