"""Raw microbolometer counts <-> degrees Celsius (FLIR Planck-style calibration).

The FLIR radiometric model used by the A65 / Boson TLinear-less streams is::

    T_C = B / ln(R / (raw - O) + F) - 273.15            (forward,  raw -> Celsius)
    raw = R / (exp(B / (T_C + 273.15)) - F) + O         (inverse,  Celsius -> raw)

with the FLIR A65 defaults ``R = 380747``, ``B = 1428``, ``F = 1``, ``O = -88.539``. Near 27 C
this is about 52.6 counts per kelvin, so a 50 mK NETD is about 2.6 counts.

Domain: the forward formula needs ``raw > O`` (and ``R / (raw - O) + F > 1`` so that the
logarithm is positive, which holds for every ``raw > O`` when ``F >= 0``). The inverse needs
``T_C > -273.15`` and ``exp(B / T_K) > F``. Out-of-domain values either raise :class:`TidyError`
(``invalid="raise"``, the default) or become NaN (``invalid="nan"``).

Example:
    >>> import numpy as np
    >>> raw = celsius_to_raw(np.array([20.0, 27.0]))
    >>> np.allclose(raw_to_celsius(raw), [20.0, 27.0])
    True
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from tidy.errors import TidyError

KELVIN_OFFSET = 273.15

Invalid = Literal["raise", "nan"]


@dataclass(frozen=True)
class PlanckConstants:
    """FLIR calibration constants (defaults: FLIR A65)."""

    R: float = 380747.0
    """Planck R (counts * ...); scales the count range."""
    B: float = 1428.0
    """Planck B (kelvin)."""
    F: float = 1.0
    """Planck F (dimensionless)."""
    O: float = -88.539
    """Offset (counts)."""


FLIR_A65 = PlanckConstants()


def _check_invalid(invalid: str) -> None:
    if invalid not in ("raise", "nan"):
        raise TidyError(f"radiometry: invalid={invalid!r}; choose 'raise' or 'nan'")


def raw_to_celsius(
    raw,
    R: float = FLIR_A65.R,
    B: float = FLIR_A65.B,
    F: float = FLIR_A65.F,
    O: float = FLIR_A65.O,
    invalid: Invalid = "raise",
) -> np.ndarray:
    """Raw counts (any shape, any numeric dtype) -> degrees Celsius, float64, same shape.

    Values with ``raw <= O`` (or a non-positive logarithm) are out of domain: they raise
    :class:`TidyError` with ``invalid="raise"`` or become NaN with ``invalid="nan"``.
    """
    _check_invalid(invalid)
    x = np.asarray(raw, dtype=np.float64)
    d = x - O
    ok = d > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        arg = np.where(ok, R / np.where(ok, d, 1.0) + F, np.nan)
        ok &= arg > 1.0
        out = np.where(ok, B / np.log(np.where(ok, arg, np.e)) - KELVIN_OFFSET, np.nan)
    if invalid == "raise" and not np.all(ok):
        bad = x[~ok] if x.ndim else x
        raise TidyError(
            f"radiometry: {int(np.size(bad))} raw value(s) outside the domain raw > O={O} "
            f"(e.g. {float(np.ravel(bad)[0])!r}); pass invalid='nan' to get NaN instead"
        )
    return out


def celsius_to_raw(
    celsius,
    R: float = FLIR_A65.R,
    B: float = FLIR_A65.B,
    F: float = FLIR_A65.F,
    O: float = FLIR_A65.O,
    invalid: Invalid = "raise",
) -> np.ndarray:
    """Degrees Celsius (any shape) -> raw counts, float64 (not rounded), same shape.

    Round and cast yourself (``np.round(...).astype(np.uint16)``) when you need sensor counts.
    Temperatures at or below absolute zero, or so hot that ``exp(B / T_K) <= F``, are out of
    domain (raise or NaN as for :func:`raw_to_celsius`).
    """
    _check_invalid(invalid)
    t = np.asarray(celsius, dtype=np.float64) + KELVIN_OFFSET
    ok = t > 0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        e = np.exp(B / np.where(ok, t, 1.0)) - F
        ok &= e > 0
        out = np.where(ok, R / np.where(ok, e, 1.0) + O, np.nan)
    if invalid == "raise" and not np.all(ok):
        bad = (t - KELVIN_OFFSET)[~ok] if t.ndim else t - KELVIN_OFFSET
        raise TidyError(
            f"radiometry: {int(np.size(bad))} temperature(s) outside the invertible range "
            f"(e.g. {float(np.ravel(bad)[0])!r} C); pass invalid='nan' to get NaN instead"
        )
    return out


def counts_per_kelvin(
    celsius,
    R: float = FLIR_A65.R,
    B: float = FLIR_A65.B,
    F: float = FLIR_A65.F,
    O: float = FLIR_A65.O,
) -> np.ndarray:
    """Local sensitivity d(raw)/dT in counts per kelvin at temperature ``celsius`` (float64).

    Derivative of :func:`celsius_to_raw`: ``R * B * exp(B/T) / (T^2 * (exp(B/T) - F)^2)``.
    About 52.6 counts/K at 27 C with the A65 defaults. ``O`` does not enter (kept for a
    uniform signature).
    """
    t = np.asarray(celsius, dtype=np.float64) + KELVIN_OFFSET
    if np.any(t <= 0):
        raise TidyError("radiometry: counts_per_kelvin needs temperatures above -273.15 C")
    e = np.exp(B / t)
    return R * B * e / (t * t * (e - F) ** 2)


def counts_per_kelvin_at_raw(raw, **constants) -> np.ndarray:
    """Local sensitivity in counts per kelvin at raw count level ``raw`` (NaN out of domain)."""
    return counts_per_kelvin(raw_to_celsius(raw, invalid="nan", **constants), **constants)
