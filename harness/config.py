"""Typed configs from plain dicts: every YAML mapping is validated once, at the edge.

``from_dict(Cls, data, where)`` builds dataclass ``Cls`` from a mapping, recursing into nested
dataclass fields, and fails with a :class:`HarnessError` that names ``where`` and lists the valid
keys when a key is unknown or a required one is missing.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Iterable, TypeVar

from harness.errors import HarnessError
from tidy.configdict import check_keys as _check_keys
from tidy.configdict import from_dict as _from_dict

T = TypeVar("T")


def from_dict(cls: type[T], data: Any, where: str) -> T:
    """Build ``cls`` from ``data`` (a mapping); ``where`` names the file/section for messages.

    The validator is :func:`tidy.configdict.from_dict` (shared with tidy's configs), raising
    :class:`HarnessError`.
    """
    return _from_dict(cls, data, where, error=HarnessError, typecheck=True)


def check_keys(data: Any, valid: Iterable[str], where: str) -> dict:
    """``data`` when it is a mapping whose keys are all in ``valid``; else a :class:`HarnessError`."""
    return _check_keys(data, valid, where, error=HarnessError)


def to_dict(obj: Any) -> Any:
    """Plain data (dicts, lists, scalars) from dataclasses, for saving resolved configs."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, dict):
        return {k: to_dict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_dict(v) for v in obj]
    return obj
