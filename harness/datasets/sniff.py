"""Opening a bag or folder the user gave by path: which reader's layout it has, and that reader's sequence.

:func:`recognise_layout` asks every registered reader (built-ins first, in
:data:`~harness.datasets.reader_registry.BUILTIN_READERS` order, then plug-ins) whether the path is
in its format. :func:`open_path` opens it with the first that says yes (or with the reader
the given ``--dataset`` reads), else with the plain bag or image-folder reader.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from harness.datasets.reader import OpenOptions, PathNotReadable
from harness.datasets.reader_registry import available_readers, get_reader, plain_readers
from harness.errors import HarnessError

if TYPE_CHECKING:
    from harness.core.sequence import Sequence
    from harness.datasets.registry import Registry


def recognise_layout(path: Path) -> str | None:
    """The name of the first registered reader that recognises ``path`` (``"obv"`` for a bag with
    the OBV thermal topic or a folder with ``thermal/<ns>.png``, ``"ms2"`` for ``sync_data/<seq>``
    with ``thr/img_left``, ``"vivid_folder"`` for ``Thermal/`` and ``poses_T.txt``,
    ``"scantir_raw"`` for ``thermal_14bit_left_image_raw/``, or a plug-in's name); None for
    anything else (a generic bag or image folder)."""
    path = Path(path)
    readers = available_readers()
    for name in readers:
        if get_reader(name, "harness", readers).recognise(path):
            return name
    return None


def open_path(path: Path, options: OpenOptions, dataset: str | None = None, registry: Registry | None = None) -> Sequence:
    """The sequence at ``path``, read by the reader its layout calls for, or by the reader of the
    registered ``dataset`` (``--dataset`` forces it). The reader gets that dataset (else the first
    registered one it reads) for its defaults, such as the OBV inline calibration."""
    from harness.datasets.registry import load_registry

    if dataset is not None:
        reg = registry or load_registry()
        ds = reg.dataset(dataset)
        name = ds.reader
    else:
        name = recognise_layout(path)
        if name is None:
            return _open_plain(path, options)
        reg = registry or load_registry()
        ds = next((d for d in reg.datasets.values() if d.reader == name), None)
    try:
        return get_reader(name, str(path)).open_path(path, options, ds)
    except PathNotReadable:
        raise HarnessError(f"{path}: --dataset with reader {name!r} cannot read a path; give a registered sequence name") from None


def _open_plain(path: Path, options: OpenOptions) -> Sequence:
    for r in plain_readers():
        if r.recognise(path):
            return r.open_path(path, options, None)
    raise HarnessError(f"{path}: not a bag file, ROS2 bag folder or image folder")
