"""A pose CSV (the ViViD++ Vicon GT, or any TUM-like file) as a :class:`~harness.core.sequence.Trajectory`.

The GT CSV columns are not documented (third-party code assumes ``t,x,y,z,qx,qy,qz,qw``:
*unverified*); :func:`read_pose_csv` reads named columns when the file has a header and that order
when it has none.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from harness.core.sequence import Trajectory
from harness.errors import HarnessError


#: Column names :func:`read_pose_csv` accepts, best first. A header cell matches a name exactly or
#: ends with ``.name``/``_name``/``/name`` (so ``field.pose.position.x`` is ``x``); two cells matching
#: the same name at the same rank are an ambiguity error, not a guess.
POSE_COLUMNS: dict[str, tuple[str, ...]] = {
    "t": ("field.header.stamp", "header.stamp", "t", "time", "timestamp", "stamp", "time_s", "time_ns", "timestamp_ns", "sec"),
    "x": ("position.x", "x", "px", "tx", "pos_x", "p_x"),
    "y": ("position.y", "y", "py", "ty", "pos_y", "p_y"),
    "z": ("position.z", "z", "pz", "tz", "pos_z", "p_z"),
    "qx": ("orientation.x", "qx", "q_x", "ox", "rx", "x.1"),
    "qy": ("orientation.y", "qy", "q_y", "oy", "ry", "y.1"),
    "qz": ("orientation.z", "qz", "q_z", "oz", "rz", "z.1"),
    "qw": ("orientation.w", "qw", "q_w", "ow", "rw", "w"),
}


#: Column order of a header-less pose file (TUM; what third-party ViViD++ code assumes, unverified).
HEADERLESS_COLUMNS = ("t", "x", "y", "z", "qx", "qy", "qz", "qw")


def _is_number(v: str) -> bool:
    try:
        float(v)
        return True
    except ValueError:
        return False


def _find_column(names: list[str], key: str, path: Path) -> int:
    """Index of the header cell holding ``key`` (see :data:`POSE_COLUMNS`), or a HarnessError."""
    cands = POSE_COLUMNS[key]
    for c in cands:  # exact names first, over every candidate ...
        if c in names:
            return names.index(c)
    for c in cands:  # ... then suffixes, in candidate order
        hits = [j for j, n in enumerate(names) if any(n.endswith(sep + c) for sep in "._/")]
        if len(hits) > 1:
            raise HarnessError(
                f"{path}: column for {key} is ambiguous ({', '.join(names[j] for j in hits)}); "
                f"name the columns {','.join(HEADERLESS_COLUMNS)}"
            )
        if hits:
            return hits[0]
    raise HarnessError(f"{path}: no {key} column (looked for {', '.join(cands)}; columns: {', '.join(names)})")


def read_pose_csv(path: str | Path) -> Trajectory:
    """A pose CSV -> :class:`Trajectory` of the poses as stored (``T_world_<whatever the file holds>``).

    Comma- or whitespace-separated. A first line with any non-numeric cell is a header (a leading
    ``#`` or ``%`` is dropped) and columns are found by name (:data:`POSE_COLUMNS`; other columns are
    ignored); without a header the columns are :data:`HEADERLESS_COLUMNS`. Later ``#`` lines are
    comments. Times >= 1e12 are ns, else seconds. Quaternions must be unit (within 10 %: a wrong
    column order shows there) and are normalised; times must not decrease. Every problem is one
    :class:`HarnessError` naming the file (and the line and column where there is one).
    """
    from harness.datasets.stamps import stamp_to_ns

    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise HarnessError(f"{path}: cannot read: {getattr(exc, 'strerror', None) or exc}") from None
    lines = [(k + 1, ln) for k, ln in enumerate(text.splitlines()) if ln.strip()]
    if not lines:
        raise HarnessError(f"{path}: empty pose file")
    comma = "," in lines[0][1]

    def cells(ln: str) -> list[str]:
        return [c.strip() for c in (next(csv.reader([ln])) if comma else ln.split())]

    first = cells(lines[0][1])
    if all(_is_number(c) for c in first):
        names, body = list(HEADERLESS_COLUMNS), lines
        if len(first) < len(names):
            raise HarnessError(f"{path}: {len(first)} columns and no header; expected {' '.join(names)}")
    else:
        names = [c.lstrip("#%").strip().lower() for c in first]
        body = lines[1:]
    body = [(k, cells(ln)) for k, ln in body if not ln.lstrip().startswith("#")]
    if not body:
        raise HarnessError(f"{path}: no poses (only a header)")
    cols = {key: _find_column(names, key, path) for key in POSE_COLUMNS}

    def cell(k: int, row: list[str], key: str) -> str:
        j = cols[key]
        if j >= len(row):
            raise HarnessError(f"{path}: line {k}: {len(row)} fields, no column {names[j]!r} (column {j + 1})")
        return row[j]

    def numbers(key: str) -> np.ndarray:
        out = np.empty(len(body), dtype=np.float64)
        for i, (k, row) in enumerate(body):
            v = cell(k, row, key)
            try:
                out[i] = float(v)
            except ValueError:
                raise HarnessError(f"{path}: column {names[cols[key]]!r} is not numeric (line {k}: {v!r})") from None
        return out

    t_ns = np.empty(len(body), dtype=np.int64)
    for i, (k, row) in enumerate(body):
        v = cell(k, row, "t")
        try:
            t_ns[i] = stamp_to_ns(v)
        except ValueError:
            raise HarnessError(f"{path}: column {names[cols['t']]!r} is not numeric (line {k}: {v!r})") from None
    xyz = np.column_stack([numbers(c) for c in ("x", "y", "z")])
    q = np.column_stack([numbers(c) for c in ("qw", "qx", "qy", "qz")])
    norm = np.linalg.norm(q, axis=1)
    bad = np.flatnonzero(~(np.abs(norm - 1.0) < 0.1))
    if len(bad):
        k = body[bad[0]][0]
        raise HarnessError(f"{path}: line {k}: quaternion norm {norm[bad[0]]:.3g} is not 1; "
                           f"columns used: {', '.join(f'{c}={names[cols[c]]}' for c in POSE_COLUMNS)}")
    back = np.flatnonzero(np.diff(t_ns) < 0)
    if len(back):
        raise HarnessError(f"{path}: line {body[back[0] + 1][0]}: time goes backwards")
    return Trajectory(t_ns, xyz, q / norm[:, None])
