"""The one shape of every component registry (readers, denoisers, stages, sinks, depth estimators).

A registry is a plain dict of built-ins, name -> ``"module:attr"`` (so nothing heavy is imported
until a component is used), merged with an entry-point group that other packages declare
(:func:`registered`; a plug-in cannot take a built-in's name). :func:`load_registered` imports the
component named in a config file; an unknown name is one line naming the file and listing the
valid names.
"""

from __future__ import annotations

import importlib
from importlib.metadata import entry_points
from typing import Any

from harness.errors import HarnessError


def registered(builtins: dict[str, str], group: str) -> dict[str, str]:
    """Name -> ``module:attr``: ``builtins``, then the entry points of ``group`` whose names no
    built-in takes (in the order installed)."""
    found = dict(builtins)
    for ep in entry_points(group=group):
        found.setdefault(ep.name, ep.value)
    return found


def check_registered(registry: dict[str, str], name: str, what: str, where: str) -> None:
    """A one-line :class:`HarnessError` naming ``where`` (the config file), ``what`` (the kind:
    "stage", "sink", ...) and the valid names when ``name`` is not in ``registry``."""
    if name not in registry:
        raise HarnessError(f"{where}: unknown {what} {name!r}; valid {what}s: {', '.join(sorted(registry))}")


def load_registered(registry: dict[str, str], name: str, what: str, where: str) -> Any:
    """The object registered as ``name`` in ``registry`` (:func:`check_registered`, then imported)."""
    check_registered(registry, name, what, where)
    return load_object(registry[name], what, name, where)


def load_object(spec: str, what: str, name: str, where: str) -> Any:
    """Import ``module:attr``; a missing module or attribute is a one-line :class:`HarnessError`
    naming ``where`` (the config file), ``what`` (e.g. "stage") and the registered ``name``."""
    modname, _, attr = spec.partition(":")
    try:
        module = importlib.import_module(modname)
    except ModuleNotFoundError as exc:
        raise HarnessError(f"{where}: {what} {name!r} cannot be loaded ({exc})") from None
    obj = getattr(module, attr, None)
    if obj is None:
        raise HarnessError(f"{where}: {what} {name!r} points at missing {spec}")
    return obj
