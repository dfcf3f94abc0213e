"""Writes that never leave a half-written file, and the checkout's git revision.

Every writer of a result file (reports, baselines, checkpoints, caches, exported models) goes
through :func:`atomic_write`: the content goes to a temporary file in the destination's folder,
which is renamed over the destination only once it is complete, so an interrupted write leaves
the old file (or none), never a truncated one. The argument order is always ``(path, content)``.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on a clean exit rename it over ``path``.

    On an exception the temporary file is removed and ``path`` is left as it was. The parent
    folder is created if missing. The file gets the permissions a plain ``open(path, "w")`` gives
    (``0666`` less the umask), not ``mkstemp``'s private ``0600``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it 0600; the result gets what open() would give
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _umask() -> int:
    """The process's umask, read without changing it where the OS tells it (Linux), else set and restored."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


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
