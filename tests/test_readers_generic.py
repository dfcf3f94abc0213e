"""Generic ROS2 bags (sqlite3, mcap), image folders and SCaN-TIR pairs, built here directly."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from fixtures_formats import DT, H, T0, W, TinySequence, header, pattern

from harness.datasets.plain.folder import FolderSequence
from harness.datasets.rosbag import BagSequence
from harness.datasets.scantir.pairs import PairDataset
from harness.datasets.scantir.raw import ScanTirRawSequence
from harness.datasets.scantir.writer import to_8bit_pair, write_pairs
from harness.errors import HarnessError


def ros2_bag(path, storage: str, n=3, topic="/cam/thermal"):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    Image = ts.types["sensor_msgs/msg/Image"]
    with Writer(path, version=9, storage_plugin=plugin) as w:
        c = w.add_connection(topic, "sensor_msgs/msg/Image", typestore=ts)
        for i in range(n):
            img = pattern(i)
            msg = Image(header=header(ts, T0 + i * DT), height=H, width=W, encoding="16UC1", is_bigendian=0,
                        step=2 * W, data=img.astype("<u2").view(np.uint8).reshape(-1))
            w.write(c, T0 + i * DT + 1000, ts.serialize_cdr(msg, "sensor_msgs/msg/Image"))
    return path


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_ros2_bag(tmp_path, storage):
    bag = ros2_bag(tmp_path / f"b_{storage}", storage)
    seq = BagSequence(bag, "/cam/thermal")
    assert len(seq) == 3 and seq.camera.width == W and seq.bit_depth == 16
    fr = list(seq.frames())
    assert [f.t_ns - T0 for f in fr] == [0, DT, 2 * DT]
    np.testing.assert_array_equal(fr[2].image, pattern(2))
    bagtime = BagSequence(bag, "/cam/thermal", use_header_stamps=False)
    assert next(iter(bagtime.frames())).t_ns == T0 + 1000
    with pytest.raises(HarnessError, match=r"topic '/x' not in bag; topics there: /cam/thermal"):
        BagSequence(bag, "/x")


def test_image_folder(tmp_path):
    for i in (10, 2, 1):
        cv2.imwrite(str(tmp_path / f"{i}.png"), pattern(i))
    (tmp_path / "notes.txt").write_text("x")
    seq = FolderSequence(tmp_path, fps=20.0)
    fr = list(seq.frames())
    assert [f.image[0, 0] for f in fr] == [1000, 2000, 10000]  # numeric name order
    assert [f.t_ns for f in fr] == [0, 50_000_000, 100_000_000]
    ts = tmp_path / "t.txt"
    ts.write_text("1581095516.000000001\n1581095516.5\n1581095517\n")
    fr = list(FolderSequence(tmp_path, timestamps=ts).frames())
    assert [f.t_ns for f in fr] == [1581095516_000000001, 1581095516_500000000, 1581095517_000000000]
    ts.write_text("1\n")
    with pytest.raises(HarnessError, match=r"t\.txt: 1 timestamps for 3 images"):
        FolderSequence(tmp_path, timestamps=ts)
    cv2.imwrite(str(tmp_path / "11.png"), pattern(0, w=8))
    with pytest.raises(HarnessError, match=r"11\.png: frame 3 is 8x48"):
        list(FolderSequence(tmp_path).frames())
    with pytest.raises(HarnessError, match="image folder not found"):
        FolderSequence(tmp_path / "none")


def test_ns_named_folder_and_scantir_raw(tmp_path):
    for i in range(2):
        cv2.imwrite(str(tmp_path / f"{T0 + i * DT}.png"), (pattern(i) % 16384).astype(np.uint16))
    seq = ScanTirRawSequence(tmp_path)
    assert seq.bit_depth == 14 and seq.dataset == "scantir"
    assert [f.t_ns for f in seq.frames()] == [T0, T0 + DT]


def test_pair_dataset(tmp_path):
    (tmp_path / "left_clean").mkdir()
    (tmp_path / "right_noisy").mkdir()
    for n in ("a.png", "b.png"):
        cv2.imwrite(str(tmp_path / "left_clean" / n), pattern(1, np.uint8))
        cv2.imwrite(str(tmp_path / "right_noisy" / n), pattern(2, np.uint8))
    ds = PairDataset(tmp_path)
    assert len(ds) == 2
    c, z, name = ds[1]
    assert name == "b.png" and c.dtype == np.uint8
    np.testing.assert_array_equal(c, pattern(1, np.uint8))
    np.testing.assert_array_equal(z, pattern(2, np.uint8))
    cv2.imwrite(str(tmp_path / "right_noisy" / "c.png"), pattern(2, np.uint8))
    with pytest.raises(HarnessError, match=r"unpaired images: 0 only in left_clean/.*1 only in right_noisy/ \(e\.g\. \['c\.png'\]\)"):
        PairDataset(tmp_path)
    with pytest.raises(HarnessError, match="pair folder not found"):
        PairDataset(tmp_path / "x")


def test_write_pairs(tmp_path):
    write_pairs(TinySequence(2), tmp_path / "p")
    ds = PairDataset(tmp_path / "p")
    c, z, name = ds[1]
    assert name == "000001.png" and c.dtype == np.uint8 and c.shape == (H, W)
    # one range for both: the noisy frame (clean - 1) maps at or below the clean one
    exp_c, exp_z = to_8bit_pair(pattern(1) + 1, pattern(1))
    np.testing.assert_array_equal(c, exp_c)
    np.testing.assert_array_equal(z, exp_z)
    assert (z.astype(int) <= c.astype(int)).all() and c.max() == 255 and c.min() == 0


def test_write_pairs_needs_clean(tmp_path):
    class NoClean(TinySequence):
        def frames(self, max_frames=None):
            for f in super().frames(max_frames):
                f.clean = None
                yield f

    with pytest.raises(HarnessError, match="no clean image"):
        write_pairs(NoClean(2), tmp_path / "p")
    assert not (tmp_path / "p").exists() and not list(tmp_path.iterdir())
