"""Frame stamps written as text, to exact integer nanoseconds: one stamp, or a file of one per line.

Shared by the image-folder, MS2 and pose-CSV readers. A value of at least 1e12 is nanoseconds,
a smaller one decimal seconds.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.errors import HarnessError


def stamp_to_ns(text: str) -> int:
    """A stamp string -> int ns, exactly: values >= 1e12 are ns, smaller ones decimal seconds.

    Parsed with :class:`decimal.Decimal`: float64 seconds since the epoch do not resolve nanoseconds.
    """
    from decimal import Decimal, InvalidOperation

    try:
        v = Decimal(text.strip().replace(",", ""))
    except InvalidOperation:
        raise ValueError(f"not a number: {text!r}") from None
    return int(v) if abs(v) >= Decimal(10) ** 12 else int((v * 1_000_000_000).to_integral_value())


def read_timestamps(path: Path, n: int) -> np.ndarray:
    """``[n]`` int64 ns from a text file with one stamp per line (last column; see :func:`stamp_to_ns`).

    A file of integers only whose steps are more than 1000 holds nanoseconds even when the values
    are small (stamps counted from 0, as our writers write synthetic ones): integer seconds would
    step by 0 or 1 per frame.
    """
    try:
        lines = [ln.split() for ln in Path(path).read_text().splitlines() if ln.strip() and not ln.startswith("#")]
        raw = [ln[-1] for ln in lines]
        if raw and all(r.lstrip("-").isdigit() for r in raw):
            v = np.array([int(r) for r in raw], dtype=np.int64)
            steps = np.diff(v)
            if v.max() >= 10**12 or (len(steps) and float(np.median(steps)) > 1000):
                t = v
            else:
                t = np.array([stamp_to_ns(r) for r in raw], dtype=np.int64)
        else:
            t = np.array([stamp_to_ns(r) for r in raw], dtype=np.int64)
    except (OSError, ValueError) as exc:
        raise HarnessError(f"{path}: cannot read timestamps: {exc}") from None
    if len(t) != n:
        raise HarnessError(f"{path}: {len(t)} timestamps for {n} images")
    return t
