"""Typed configs from plain dicts: the one validator of every YAML mapping in tidy and the harness.

:func:`from_dict` builds a dataclass from a mapping, recursing into nested dataclass fields. An
unknown key, a missing required key or (with ``typecheck``) a value of the wrong type fails with
one line naming ``where`` (the file and section) and, for keys, listing the valid ones. ints are
accepted (as floats) where floats are declared, and a float written as ``1e-3`` (which PyYAML
reads as a string) is read as a float. The error class is the caller's (``TidyError`` here,
``HarnessError`` in the harness), so each package keeps its own error type.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Any, Iterable, TypeVar

from tidy.errors import TidyError

T = TypeVar("T")


def check_keys(data: Any, valid: Iterable[str], where: str, error: type[Exception] = TidyError) -> dict:
    """``data`` itself when it is a mapping whose keys are all in ``valid``; else ``error``."""
    valid = list(valid)
    if not isinstance(data, dict):
        raise error(f"{where}: expected a mapping, got {type(data).__name__}")
    unknown = [k for k in data if k not in valid]
    if unknown:
        raise error(f"{where}: unknown key{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))}; "
                    f"valid keys: {', '.join(valid)}")
    return data


def type_ok(value: Any, tp: Any) -> bool:
    """Whether ``value`` fits the annotation ``tp`` (unions, None, int/float, list[...], dict[...],
    classes; anything else is accepted)."""
    origin = typing.get_origin(tp)
    if tp is Any:
        return True
    if origin in (typing.Union, types.UnionType):
        return any(type_ok(value, a) for a in typing.get_args(tp))
    if tp is type(None):
        return value is None
    if tp is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if tp is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if origin is list:
        (arg,) = typing.get_args(tp) or (Any,)
        return isinstance(value, (list, tuple)) and all(type_ok(v, arg) for v in value)
    if origin is dict:
        k, v = typing.get_args(tp) or (Any, Any)
        return isinstance(value, dict) and all(type_ok(a, k) and type_ok(b, v) for a, b in value.items())
    if isinstance(tp, type):
        return isinstance(value, tp)
    return True


def coerce(value: Any, tp: Any) -> Any:
    """ints where floats are declared become floats; ``"1e-3"`` strings there become floats;
    tuples become lists."""
    args = typing.get_args(tp)
    wants_float = tp is float or float in args
    if wants_float and isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    if isinstance(value, int) and not isinstance(value, bool) and (tp is float or (float in args and int not in args)):
        return float(value)
    if isinstance(value, (list, tuple)):
        inner = args[0] if typing.get_origin(tp) is list and args else Any
        return [coerce(v, inner) for v in value]
    return value


def from_dict(cls: type[T], data: Any, where: str, error: type[Exception] = TidyError,
              typecheck: bool = True) -> T:
    """Build dataclass ``cls`` from the mapping ``data`` (``None``: all defaults)."""
    if data is None:
        data = {}
    if isinstance(data, cls):
        return data
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    check_keys(data, list(fields), where, error)
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for name, value in data.items():
        tp = hints.get(name, Any)
        key = f"{where}.{name}" if where else name
        if isinstance(tp, type) and dataclasses.is_dataclass(tp) and (isinstance(value, dict) or value is None):
            kwargs[name] = from_dict(tp, value, key, error, typecheck)
            continue
        if typecheck:
            value = coerce(value, tp)
            if not type_ok(value, tp):
                raise error(f"{key}: expected {getattr(tp, '__name__', str(tp))}, got {value!r}")
        kwargs[name] = value
    missing = [n for n, f in fields.items()
               if n not in kwargs and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    if missing:
        raise error(f"{where}: missing required key{'s' if len(missing) > 1 else ''} {', '.join(missing)}")
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        raise error(f"{where}: {exc}") from None
