"""Dataset readers: real on-disk formats (OdomBeyondVision, ViViD++, MS2, SCaN-TIR, folders, ROS bags) and the
synthetic world, all yielding :mod:`harness.core.sequence` frames.

Each format is a subpackage (``obv``, ``vivid``, ``ms2``, ``scantir``, ``plain``, ``synthetic``)
holding its reader, its writer and its ``adapter`` to the :class:`~harness.datasets.reader.Reader`
protocol; the modules beside them are shared: the ``datasets.yaml`` schema and registry, the reader
registry, locating, sniffing and opening, bag access, calibration texts, stamps and GT poses.

The public API: :func:`open_sequence` (a name or path to a Sequence), :func:`load_registry` (the
datasets.yaml registry), :func:`present` (is a registered sequence on disk), :func:`recognise_layout`
(which reader a path is for) and :func:`clear_caches` (forget the bag scans of the roots).
"""

from harness.datasets.locate import clear_caches
from harness.datasets.opener import open_sequence, present
from harness.datasets.registry import Registry, load_registry
from harness.datasets.sniff import recognise_layout

__all__ = ["Registry", "clear_caches", "load_registry", "open_sequence", "present", "recognise_layout"]
