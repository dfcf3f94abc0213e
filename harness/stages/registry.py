"""The stage registry: a plain dict of built-in stages plus the ``harness.stages`` entry points.

A third party adds a stage by declaring, in its own package::

    [project.entry-points."harness.stages"]
    my_stage = "my_pkg.stages:MyStage"

where ``MyStage`` subclasses :class:`harness.stages.base.Stage` and has a ``Config`` dataclass.
Sinks have their own registry one layer up (:mod:`harness.sinks.registry`). Built-ins are listed by
import path so nothing heavy loads at start-up.
"""

from __future__ import annotations

from harness.plugins import load_registered, registered

BUILTIN_STAGES: dict[str, str] = {
    "klt": "harness.stages.klt_stage:KLTStage",
    "odometry": "harness.stages.odometry_stage:OdometryStage",
    "vio": "harness.stages.vio_stage:VioStage",
    "depth": "harness.stages.depth_stage:DepthStage",
}

ENTRY_POINT_GROUP = "harness.stages"


def available_stages() -> dict[str, str]:
    """Name -> ``module:attr`` for built-ins and installed plug-ins (plug-ins cannot shadow built-ins)."""
    return registered(BUILTIN_STAGES, ENTRY_POINT_GROUP)


def get_stage_class(name: str, where: str = "pipeline"):
    """The stage class registered as ``name``; an unknown name is a one-line :class:`HarnessError`
    naming ``where`` and listing the valid stages."""
    return load_registered(available_stages(), name, "stage", where)
