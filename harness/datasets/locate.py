"""Finding a registered sequence's files under its dataset's roots, shared by the readers.

:func:`locate_under_roots` is the search every reader of real files does: the roots must exist;
in each root, a bag named by the sequence's ``file:`` is found anywhere below it (one recursive
scan per root and process, :func:`bag_index`), else the reader's own folder rule is asked; when
nothing is found the error lists every place looked and where to get the data.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Callable

from harness.datasets.schema import USER_FILE, expand
from harness.errors import HarnessError

if TYPE_CHECKING:
    from harness.datasets.schema import DatasetConfig, SequenceConfig

#: ``(root) -> (the sequence's folder under it or None, what was looked for or None)``
FolderRule = Callable[[Path], "tuple[Path | None, str | None]"]

_BAG_INDEX: dict[str, dict[str, list[Path]]] = {}


def bag_index(root: Path) -> dict[str, list[Path]]:
    """``file name -> paths`` of every ``*.bag`` under ``root`` (one recursive scan per root and process)."""
    key = str(Path(root).resolve())
    if key not in _BAG_INDEX:
        idx: dict[str, list[Path]] = {}
        for p in sorted(Path(root).rglob("*.bag")):
            if not p.name.startswith("."):
                idx.setdefault(p.name, []).append(p)
        _BAG_INDEX[key] = idx
    return _BAG_INDEX[key]


def clear_caches() -> None:
    """Forget the bag scans (after files were added or removed under a root)."""
    _BAG_INDEX.clear()


def existing_roots(ds: DatasetConfig, root: str | Path | None = None) -> list[Path]:
    """The dataset's search roots that exist; an error naming them all (and how to fix it) when none does."""
    roots = ds.search_roots(root)
    existing = [r for r in roots if r.is_dir()]
    if not existing:
        raise HarnessError(
            f"dataset {ds.name}: root not found (looked at {', '.join(map(str, roots))}); set TIDY_DATA, pass "
            f"--root DIR, or add a root in {expand(USER_FILE)}; {where_to_get(ds)}"
        )
    return existing


def where_to_get(ds: DatasetConfig) -> str:
    return f"get it from {ds.url}" if ds.url else "see datasets.yaml"


def locate_under_roots(ds: DatasetConfig, seq: SequenceConfig, root: str | Path | None = None,
                       folder: FolderRule | None = None) -> Path:
    """The bag (by ``seq.file``, anywhere under a root) or folder (by the reader's ``folder`` rule) holding ``seq``."""
    looked = []
    for r in existing_roots(ds, root):
        if seq.file:
            idx = bag_index(r)
            for f in seq.file:
                hits = idx.get(f, [])
                if len(hits) > 1:
                    raise HarnessError(f"{ds.name}/{seq.name}: {f} found more than once: {', '.join(map(str, hits))}")
                if hits:
                    return hits[0]
            looked.append(f"{' or '.join(seq.file)} anywhere under {r}")
        if folder is not None:
            hit, what = folder(r)
            if hit is not None:
                return hit
            if what:
                looked.append(what)
    raise HarnessError(f"{ds.name}/{seq.name}: not found (looked for {'; '.join(looked)}); {where_to_get(ds)}")


def sequence_folder(seq: SequenceConfig) -> FolderRule:
    """The folder rule of a format whose sequence is a folder named ``seq.folder`` (else the
    sequence's name) directly under a root."""

    def rule(r: Path):
        sub = r / (seq.folder or seq.name)
        return (sub if sub.is_dir() else None), str(sub)

    return rule


def root_of(ds: DatasetConfig, path: Path, root: str | Path | None = None) -> Path:
    """The search root ``path`` lies under (calibration files are relative to it); else ``path``'s folder."""
    for r in ds.search_roots(root):
        try:
            path.relative_to(r)
            return r
        except ValueError:
            continue
    return path.parent
