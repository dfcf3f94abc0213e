"""A reader added through the ``harness.readers`` entry points, with no edit to the harness.

The plug-in is :class:`NpyStackReader` below: a made-up format, one ``<name>.npystack`` file per
sequence holding a uint16 ``[N, H, W]`` stack (``np.save``). Each test installs it by writing a
throw-away ``*.dist-info`` folder onto ``sys.path`` (``importlib.metadata`` finds it there) and
registers a dataset in a user ``datasets.yaml`` with ``reader: npystack``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from harness.core.sequence import CameraModel, Frame, Sequence
from harness.datasets import load_registry, open_sequence, present, recognise_layout
from harness.datasets.locate import locate_under_roots
from harness.datasets.reader import Reader
from harness.datasets.reader_registry import BUILTIN_READERS, available_readers, get_reader
from harness.errors import HarnessError

pytestmark = pytest.mark.usefixtures("isolated_registry")  # tests/conftest.py

T0, DT = 1_000_000_000, 50_000_000  # ns


class NpyStackSequence(Sequence):
    def __init__(self, path: Path, name: str, dataset: str):
        self.path, self.name, self.dataset, self.source = path, name, dataset, str(path)
        self.stack = np.load(path)
        self.n_frames, h, w = self.stack.shape
        self.camera = CameraModel(w, h, np.array([[100.0, 0, w / 2], [0, 100.0, h / 2], [0, 0, 1]]))

    def frames(self, max_frames=None):
        for i, img in enumerate(self.stack[:max_frames]):
            yield Frame(index=i, t_ns=T0 + i * DT, image=img)

    def ground_truth(self):
        return None


class NpyStackReader:
    def recognise(self, path: Path) -> bool:
        return path.is_file() and path.suffix == ".npystack"

    def locate(self, ds, seq, root=None) -> Path:
        def stack(r: Path):
            p = r / f"{seq.folder or seq.name}.npystack"
            return (p if p.is_file() else None), str(p)

        return locate_under_roots(ds, seq, root, stack)

    def open(self, ds, seq, root, options) -> Sequence:
        return NpyStackSequence(self.locate(ds, seq, root), seq.name, ds.name)

    def open_path(self, path: Path, options, ds) -> Sequence:
        return NpyStackSequence(path, path.stem, ds.name if ds is not None else "npystack")


def install_plugin(tmp_path: Path, monkeypatch, name: str = "npystack") -> None:
    """A distribution ``fake_readers`` declaring ``name = test_reader_plugins:NpyStackReader``."""
    site = tmp_path / "site"
    info = site / "fake_readers-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: fake-readers\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[harness.readers]\n{name} = {__name__}:NpyStackReader\n")
    monkeypatch.syspath_prepend(str(site))


def write_stack(path: Path, n: int = 3) -> np.ndarray:
    stack = (np.arange(n * 4 * 6, dtype=np.uint16).reshape(n, 4, 6) * 100)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as f:
        np.save(f, stack)
    return stack


def user_file(tmp_path: Path) -> Path:
    p = tmp_path / "user.yaml"
    p.write_text(f"""version: 1
datasets:
  stacks:
    reader: npystack
    root: {tmp_path / "data"}
    url: https://example.org/stacks
    sequences:
      three: {{}}
      renamed: {{folder: other}}
""")
    return p


def test_plugin_reader_opens_registered_sequences_and_recognises_its_files(tmp_path, monkeypatch):
    install_plugin(tmp_path, monkeypatch)
    stack = write_stack(tmp_path / "data" / "three.npystack")
    reg = load_registry(user_path=user_file(tmp_path))
    assert reg.datasets["stacks"].reader == "npystack"

    seq = open_sequence("three", registry=reg)
    assert type(seq) is NpyStackSequence and (seq.name, seq.dataset) == ("three", "stacks")
    frames = list(seq.frames())
    assert [f.t_ns for f in frames] == [T0, T0 + DT, T0 + 2 * DT]
    for f, img in zip(frames, stack):
        np.testing.assert_array_equal(f.image, img)
    ds = reg.datasets["stacks"]
    assert present(ds, ds.sequences["three"]) and not present(ds, ds.sequences["renamed"])
    with pytest.raises(HarnessError, match=r"stacks/renamed: not found \(looked for .*other\.npystack\); "
                                           r"get it from https://example.org/stacks"):
        open_sequence("renamed", registry=reg)

    # a path in the plug-in's format is recognised and opened by it
    loose = tmp_path / "elsewhere" / "loose.npystack"
    write_stack(loose, n=2)
    assert recognise_layout(loose) == "npystack"
    seq = open_sequence(str(loose), registry=reg)
    assert type(seq) is NpyStackSequence and seq.name == "loose" and seq.dataset == "stacks" and len(seq) == 2
    assert recognise_layout(tmp_path / "elsewhere") is None  # the folder holding it is no stack


def test_unknown_reader_names_the_file_and_the_valid_readers(tmp_path):
    user = user_file(tmp_path)  # the plug-in is not installed
    with pytest.raises(HarnessError) as exc:
        load_registry(user_path=user)
    msg = str(exc.value)
    assert msg == (f"{user}: datasets.stacks: unknown reader 'npystack'; valid readers: "
                   "ms2, obv, scantir_raw, synthetic, vivid_bag, vivid_folder")


def test_plugin_cannot_shadow_a_builtin_reader(tmp_path, monkeypatch):
    install_plugin(tmp_path, monkeypatch, name="obv")
    assert available_readers()["obv"] == BUILTIN_READERS["obv"]
    assert type(get_reader("obv")).__name__ == "ObvReader"
    loose = tmp_path / "loose.npystack"
    write_stack(loose)
    assert recognise_layout(loose) is None  # the plug-in is not asked under a built-in's name


def test_builtin_readers_implement_the_protocol():
    for name in BUILTIN_READERS:
        assert isinstance(get_reader(name), Reader), name
