"""The one entry point from a name to frames: :func:`open_sequence`, and whether a sequence is on disk.

A name is resolved by the dataset registry (:meth:`harness.datasets.registry.Registry.resolve`)
and opened by the reader its dataset names (``reader:`` in ``datasets.yaml``); a name that is an
existing path goes to :func:`harness.datasets.sniff.open_path`.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING

from harness.datasets.reader import OpenOptions
from harness.datasets.reader_registry import get_reader
from harness.datasets.registry import load_registry
from harness.datasets.schema import expand
from harness.errors import HarnessError

if TYPE_CHECKING:
    from harness.core.sequence import Sequence
    from harness.datasets.schema import DatasetConfig, SequenceConfig

OPEN_OPTIONS = (*(f.name for f in dataclasses.fields(OpenOptions)), "registry")


def open_sequence(name: str, dataset: str | None = None, root: str | Path | None = None, **opts) -> Sequence:
    """A registered sequence (or alias, or a bag/folder path) as a Sequence.

    ``opts``: ``image_topic`` (generic bags, ViViD++), ``fps`` (folders without stamps),
    ``timestamps`` (image folders), ``progress`` (synthetic generation), ``registry`` (a loaded
    :class:`~harness.datasets.registry.Registry`, default :func:`~harness.datasets.registry.load_registry`).
    """
    bad = [k for k in opts if k not in OPEN_OPTIONS]
    if bad:
        raise HarnessError(f"open_sequence: unknown option(s) {bad}; valid: {', '.join(OPEN_OPTIONS)}")
    reg = opts.pop("registry", None)
    options = OpenOptions(**opts)
    p = Path(expand(name))
    if ("/" in name or name.endswith(".bag")) and p.exists():
        from harness.datasets.sniff import open_path

        return open_path(p, options, dataset=dataset, registry=reg)
    reg = reg or load_registry()
    ds, seq = reg.resolve(name, dataset)
    return _reader(ds).open(ds, seq, root, options)


def locate(ds: DatasetConfig, seq: SequenceConfig, root: str | Path | None = None) -> Path:
    """The file or folder holding ``seq``; a clear error says where it looked."""
    return _reader(ds).locate(ds, seq, root)


def present(ds: DatasetConfig, seq: SequenceConfig, root: str | Path | None = None) -> bool:
    """Whether the sequence is on disk (synthetic: whether it is in the cache)."""
    try:
        locate(ds, seq, root)
        return True
    except HarnessError:
        return False


def _reader(ds: DatasetConfig):
    return get_reader(ds.reader, f"dataset {ds.name}")
