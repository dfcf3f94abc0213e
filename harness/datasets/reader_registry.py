"""The reader registry: a plain dict of built-in readers plus the ``harness.readers`` entry points.

A third party adds a dataset format by declaring, in its own package::

    [project.entry-points."harness.readers"]
    my_format = "my_pkg.reader:MyReader"

where ``MyReader`` implements :class:`harness.datasets.reader.Reader` and is built with no
arguments; a dataset in ``datasets.yaml`` (the package's or the user's) then says
``reader: my_format``. Built-ins are listed by import path so nothing heavy loads at start-up, and
a plug-in cannot take a built-in's name.

:data:`PLAIN_READERS` read what no registered format recognises (a generic ROS bag, an image
folder); they open paths only and cannot be named by ``reader:``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from harness.plugins import load_object, load_registered, registered

if TYPE_CHECKING:
    from harness.datasets.reader import Reader

#: Path sniffing asks the readers in this order, then the plug-ins in the order installed.
BUILTIN_READERS: dict[str, str] = {
    "obv": "harness.datasets.obv.adapter:ObvReader",
    "ms2": "harness.datasets.ms2.adapter:MS2Reader",
    "vivid_folder": "harness.datasets.vivid.adapter:VividFolderReader",
    "scantir_raw": "harness.datasets.scantir.adapter:ScanTirRawReader",
    "vivid_bag": "harness.datasets.vivid.adapter:VividBagReader",
    "synthetic": "harness.datasets.synthetic.adapter:SyntheticReader",
}

#: Tried in this order after every registered reader declined a path.
PLAIN_READERS: dict[str, str] = {
    "rosbag": "harness.datasets.plain.adapter:BagReader",
    "folder": "harness.datasets.plain.adapter:FolderReader",
}

ENTRY_POINT_GROUP = "harness.readers"


def available_readers() -> dict[str, str]:
    """Name -> ``module:attr`` for built-ins and installed plug-ins (plug-ins cannot shadow built-ins)."""
    return registered(BUILTIN_READERS, ENTRY_POINT_GROUP)


def get_reader(name: str, where: str = "datasets.yaml", readers: dict[str, str] | None = None) -> Reader:
    """A new instance of the reader registered as ``name`` (``readers``: a dict from :func:`available_readers`)."""
    readers = available_readers() if readers is None else readers
    return load_registered(readers, name, "reader", where)()


def plain_readers() -> list[Reader]:
    """The path-only fallbacks, in the order they are tried."""
    return [load_object(spec, "reader", name, "harness")() for name, spec in PLAIN_READERS.items()]
