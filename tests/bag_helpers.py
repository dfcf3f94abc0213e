"""Helpers for the bag-to-bag and robustness tests: a tiny random TIDY checkpoint, small ROS2 bags,
a synthetic OdomBeyondVision bag, and per-topic message listings."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

SMALL_TIO = {"odometry": {"init_min_points": 20}}
"""tio stage parameters for small frames (the pixel thresholds scale with the width by themselves)."""


def tiny_checkpoint(path: Path, seed: int = 0, residual_scale: float = 0.05) -> Path:
    """A randomly initialised ``tiny`` TIDY in the ``tidy-weights-v1`` format.

    ``global_residual=True`` and the last convolution scaled by ``residual_scale``: the output is
    the input plus a small random correction, so downstream odometry still has something to track
    (the numbers are not TIDY's, only deterministic).
    """
    import torch

    from tidy.model import build_model
    from tidy.weights import save_weights

    torch.manual_seed(seed)
    model = build_model("tiny", global_residual=True)
    with torch.no_grad():
        model.ending.weight.mul_(residual_scale)
        model.ending.bias.mul_(residual_scale)
    return save_weights(model, path, preset="tiny", meta={"note": "random test weights"})


def ros2_image_bag(path: Path, storage: str = "sqlite3", n: int = 5, w: int = 40, h: int = 32,
                   topic: str = "/cam/thermal", encoding: str = "mono16", t0: int = 1_700_000_000_000_000_000,
                   dt: int = 50_000_000) -> Path:
    """A ROS2 bag: ``n`` images on ``topic`` plus a ``std_msgs/String`` topic between them."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    Image = ts.types["sensor_msgs/msg/Image"]
    String = ts.types["std_msgs/msg/String"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    rng = np.random.default_rng(7)
    with Writer(path, version=9, storage_plugin=plugin) as wr:
        ci = wr.add_connection(topic, "sensor_msgs/msg/Image", typestore=ts)
        cs = wr.add_connection("/status", "std_msgs/msg/String", typestore=ts)
        for i in range(n):
            t = t0 + i * dt
            if encoding == "mono16":
                img = (20000 + 30 * np.arange(w)[None, :] + 50 * np.arange(h)[:, None]
                       + rng.integers(0, 200, (h, w))).astype(np.uint16)
                data = img.astype("<u2").view(np.uint8).reshape(-1)
                step = 2 * w
            else:
                img = rng.integers(0, 256, (h, w), dtype=np.uint8)
                data, step = img.reshape(-1), w
            stamp = Time(sec=(t + 7) // 10**9, nanosec=(t + 7) % 10**9)  # header stamp != bag time
            msg = Image(header=Header(stamp=stamp, frame_id="thermal"), height=h, width=w, encoding=encoding,
                        is_bigendian=0, step=step, data=data)
            wr.write(ci, t + 1000, ts.serialize_cdr(msg, "sensor_msgs/msg/Image"))
            wr.write(cs, t + 2000, ts.serialize_cdr(String(data=f"status {i}"), "std_msgs/msg/String"))
    return path


def synthetic_obv_bag(path: Path, frames: int = 90, width: int = 320, height: int = 256, seed: int = 0,
                      noise: str = "indoor_severe") -> Path:
    """A synthetic corridor written as an OdomBeyondVision bag (with calibration text beside it)."""
    from harness.datasets.obv.writer import write_obv_bag
    from harness.datasets.synthetic.sequence import SyntheticSequence

    seq = SyntheticSequence("corridor", "circle", frames=frames, width=width, height=height, seed=seed, noise=noise)
    return write_obv_bag(seq, path, compression="lz4")


def messages_by_topic(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    """``topic -> [(bag time ns, raw bytes)]`` of any bag."""
    from rosbags.highlevel import AnyReader

    out: dict[str, list[tuple[int, bytes]]] = {}
    with AnyReader([Path(path)]) as r:
        for conn, t, raw in r.messages():
            out.setdefault(conn.topic, []).append((int(t), bytes(raw)))
    return out


def decoded(path: Path, topic: str) -> list:
    """Deserialized messages of one topic."""
    from rosbags.highlevel import AnyReader

    with AnyReader([Path(path)]) as r:
        conns = [c for c in r.connections if c.topic == topic]
        return [r.deserialize(raw, c.msgtype) for c, _t, raw in r.messages(connections=conns)]


def tree_digest(path: Path) -> str:
    """SHA-256 over a file's bytes, or over every file of a folder (names and bytes)."""
    h = hashlib.sha256()
    path = Path(path)
    files = [path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file())
    for f in files:
        h.update(str(f.relative_to(path.parent)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()
