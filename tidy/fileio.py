"""Writes that never leave a half-written file, and the checkout's git revision.

Every writer of a result file (reports, baselines, checkpoints, caches, exported models) goes
through :func:`atomic_write`: the content goes to a temporary file in the destination's folder,
which is renamed over the destination only once it is complete, so an interrupted write leaves
the old file (or none), never a truncated one. The argument order is always ``(path, content)``.
A folder of many files (a dataset tree, a cache entry) is built with :func:`atomic_folder` the
same way: in a temporary folder beside it, renamed into place once complete.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import uuid
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (not yet created); on a clean exit rename it over ``path``.

    The writer creates the temporary file itself, so it gets the usual permissions (the umask's),
    not a private temporary file's. On an exception the temporary file is removed and ``path`` is
    left as it was. The parent folder is created if missing.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.part")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def save_state_npz(path: str | Path, state: dict) -> Path:
    """Write a state dict atomically as .npz: its numpy arrays as arrays, everything else as one
    JSON string ``meta`` (so it loads with ``allow_pickle=False``)."""
    import json

    import numpy as np

    arrays = {k: v for k, v in state.items() if isinstance(v, np.ndarray)}
    meta = {k: v for k, v in state.items() if not isinstance(v, np.ndarray)}

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as f:  # a file object: np.savez adds no ".npz" to it
            np.savez(f, meta=np.array(json.dumps(meta)), **arrays)

    return atomic_write(path, write)


def atomic_write(path: str | Path, content: str | bytes | Callable[[Path], None]) -> Path:
    """Write ``content`` to ``path`` atomically and return ``path``.

    ``content`` is text, bytes, or a callable that writes the file it is given (for writers that
    take a path, such as ``torch.save`` or ``cv2.imwrite``).
    """
    path = Path(path)
    with atomic_path(path) as tmp:
        if isinstance(content, str):
            tmp.write_text(content)
        elif isinstance(content, (bytes, bytearray, memoryview)):
            tmp.write_bytes(bytes(content))
        else:
            content(tmp)
    return path


@contextmanager
def atomic_folder(path: str | Path, exist_ok: bool = False) -> Iterator[Path]:
    """Yield an empty temporary folder beside ``path``; on a clean exit rename it to ``path``.

    On an exception the temporary folder is removed and ``path`` is left as it was. The parent
    folder is created if missing. When ``path`` exists by the time of the rename (another process
    built it first), ``exist_ok`` keeps that folder; otherwise the ``OSError`` is raised.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # mkdir, not mkdtemp: the folder gets the umask's permissions, as a folder made in place would
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.part")
    tmp.mkdir()
    try:
        yield tmp
        try:
            os.rename(tmp, path)
        except OSError:
            if not (exist_ok and path.is_dir()):
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux, else what :mod:`platform` says), for
    provenance beside :func:`git_revision`."""
    import platform

    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def git_revision(short: bool = False, where: str | Path | None = None) -> str | None:
    """The git revision of the checkout holding ``where`` (default: this package), ``-dirty``
    appended when tracked files differ from it; ``None`` outside a git checkout (an installed wheel)."""
    cwd = Path(where) if where is not None else Path(__file__).resolve().parent
    try:
        cmd = ["git", "rev-parse", "--short", "HEAD"] if short else ["git", "rev-parse", "HEAD"]
        sha = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=10).stdout.strip()
        if not sha:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=cwd,
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return sha + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return None
