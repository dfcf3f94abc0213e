"""The sink registry: a plain dict of built-in sinks plus the ``harness.sinks`` entry points.

A third party adds a sink by declaring, in its own package::

    [project.entry-points."harness.sinks"]
    my_sink = "my_pkg.sinks:MySink"

where ``MySink`` subclasses :class:`harness.sinks.base.Sink` and has a ``Config`` dataclass. A
pipeline names sinks under ``sinks:``, stages (:mod:`harness.stages.registry`) under ``stages:``.
Built-ins are listed by import path so nothing heavy (Rerun, MCAP) loads at start-up.
"""

from __future__ import annotations

from harness.plugins import load_registered, registered

BUILTIN_SINKS: dict[str, str] = {
    "rerun": "harness.sinks.rerun_sink:RerunSink",
    "mcap": "harness.sinks.mcap_sink:McapSink",
}

ENTRY_POINT_GROUP = "harness.sinks"


def available_sinks() -> dict[str, str]:
    """Name -> ``module:attr`` for built-ins and installed plug-ins (plug-ins cannot shadow built-ins)."""
    return registered(BUILTIN_SINKS, ENTRY_POINT_GROUP)


def get_sink_class(name: str, where: str = "pipeline"):
    """The sink class registered as ``name``; an unknown name is a one-line :class:`HarnessError`
    naming ``where`` and listing the valid sinks."""
    return load_registered(available_sinks(), name, "sink", where)
