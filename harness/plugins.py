"""Loading a registered component from its ``"module:attr"`` path (built-ins and entry points)."""

from __future__ import annotations

import importlib
from typing import Any

from harness.errors import HarnessError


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
