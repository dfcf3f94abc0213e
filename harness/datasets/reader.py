"""What a dataset reader is: the :class:`Reader` protocol every on-disk format implements.

A reader turns one format's files into a :class:`harness.core.sequence.Sequence`. It is asked
three things, by three callers:

* :meth:`Reader.recognise` - is this file or folder in my format? Asked by layout sniffing
  (:func:`harness.datasets.sniff.recognise_layout`) when a user passes a path.
* :meth:`Reader.locate` - where under the dataset's roots is this registered sequence? Asked by
  ``harness list`` (is it on disk?) and by :meth:`Reader.open`.
* :meth:`Reader.open` / :meth:`Reader.open_path` - the sequence itself, from its ``datasets.yaml``
  entry or from a bare path.

Readers are registered by name in :mod:`harness.datasets.reader_registry` (built-ins) or through
the ``harness.readers`` entry-point group (plug-ins), and named by ``reader:`` in ``datasets.yaml``.
A reader class is built with no arguments; :class:`ReaderBase` supplies the answers of a reader
that reads registered sequences only.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Protocol, runtime_checkable

from harness.errors import HarnessError

if TYPE_CHECKING:
    from harness.core.sequence import Sequence
    from harness.datasets.schema import DatasetConfig, SequenceConfig


@dataclass
class OpenOptions:
    """Choices the caller of :func:`harness.datasets.open_sequence` may make; None means the reader's default."""

    image_topic: str | None = None  #: image topic of a generic bag or a ViViD++ bag
    fps: float | None = None  #: frame rate of folders without stamps (Hz)
    timestamps: str | Path | None = None  #: stamp file of an image folder
    progress: Callable[[int, int], None] | None = None  #: ``(done, total)`` while a synthetic sequence is rendered


@runtime_checkable
class Reader(Protocol):
    """One on-disk format, as the dataset registry and path sniffing use it."""

    def recognise(self, path: Path) -> bool:
        """Whether ``path`` (a file or folder the user named) is in this format."""

    def locate(self, ds: DatasetConfig, seq: SequenceConfig, root: str | Path | None = None) -> Path:
        """The file or folder holding ``seq`` under ``ds``'s roots (``root`` replaces them); a
        :class:`HarnessError` saying where it looked when it is not there."""

    def open(self, ds: DatasetConfig, seq: SequenceConfig, root: str | Path | None, options: OpenOptions) -> Sequence:
        """The registered sequence ``seq`` of ``ds`` (its calibration, topics and GT as configured)."""

    def open_path(self, path: Path, options: OpenOptions, ds: DatasetConfig | None) -> Sequence:
        """The sequence at ``path``, given by the user; ``ds`` is a registered dataset read by this
        reader (the one named by ``--dataset``, else the first), for defaults such as inline calibration."""


class ReaderBase:
    """Defaults for a reader of registered sequences only: it recognises no path and opens none."""

    def recognise(self, path: Path) -> bool:
        return False

    def open_path(self, path: Path, options: OpenOptions, ds: DatasetConfig | None) -> Sequence:
        raise PathNotReadable(path)


class PathNotReadable(HarnessError):
    """Raised by :meth:`Reader.open_path` of a reader that reads registered sequences only."""

    def __init__(self, path: Path):
        super().__init__(str(path))
        self.path = path
