"""``harness denoise-bag``: ROS1 and ROS2 (sqlite3, mcap) copies with a denoised image topic.

Acceptance: on a synthetic OBV bag every message count and stamp per topic is kept, and
``harness run tio`` on the output topic gives the same metrics as the tio pipeline's ``tidy``
variant run on the input bag (with a tiny random model here; with the shipped weights it is TIDY's).
"""

from __future__ import annotations

import copy
import json
import os

import numpy as np
import pytest
from bag_helpers import (
    SMALL_TIO,
    decoded,
    messages_by_topic,
    ros2_image_bag,
    synthetic_obv_bag,
    tiny_checkpoint,
    tree_digest,
)

from harness.bagtools import denoise_bag
from harness.cli import main
from harness.errors import HarnessError
from harness.pipeline import load_pipeline
from harness.tonemapping import StreamToneMapper

TOPIC = "/flir_boson/image_raw"


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    """A synthetic OBV bag, a tiny random checkpoint, and a private ONNX cache."""
    d = tmp_path_factory.mktemp("dbag")
    old = os.environ.get("TIDY_CACHE")
    os.environ["TIDY_CACHE"] = str(d / "cache")
    bag = synthetic_obv_bag(d / "in" / "corridor.bag", frames=90)
    ckpt = tiny_checkpoint(d / "tiny.pt")
    yield {"dir": d, "bag": bag, "ckpt": ckpt}
    if old is None:
        os.environ.pop("TIDY_CACHE", None)
    else:
        os.environ["TIDY_CACHE"] = old


def _tio(variant_params=None):
    cfg = copy.deepcopy(load_pipeline("vo"))
    for s in cfg.stages:
        s.params.update(SMALL_TIO.get(s.name, {}))
    if variant_params is not None:
        cfg.variants["tidy"].params = variant_params
    return cfg


def _obv(bag, image_topic=TOPIC):
    from harness.datasets.obv.bag import ObvBagSequence
    from harness.datasets.obv.calibration import load_calibration
    from harness.datasets.obv.topics import ObvTopics

    return ObvBagSequence(bag, load_calibration(bag, None, None, None), ObvTopics(image=image_topic),
                          name="corridor", dataset="synthetic", gt_frame="camera")


_TIMING = {"denoise_ms_mean", "denoise_ms_median", "trials"}


@pytest.mark.slow
def test_obv_bag_acceptance(env, monkeypatch):
    """Counts and stamps kept; tio on the new topic == the in-harness tidy variant on IN."""
    src, ckpt = env["bag"], env["ckpt"]
    digest = tree_digest(src.parent)
    dst = env["dir"] / "out" / "corridor_tidy.bag"
    res = denoise_bag(src, dst, TOPIC, model=str(ckpt), backend="onnx")
    assert tree_digest(src.parent) == digest  # IN untouched
    assert res.frames == 90 and res.out_topic == TOPIC + "_denoised" and res.fps > 0
    assert "frames/s" in res.summary()

    before, after = messages_by_topic(src), messages_by_topic(dst)
    assert set(after) == set(before) | {TOPIC + "_denoised"}
    for topic, msgs in before.items():
        assert after[topic] == msgs, topic  # same count, bag stamps and raw bytes
    assert [t for t, _ in after[TOPIC + "_denoised"]] == [t for t, _ in before[TOPIC]]
    orig, den = decoded(src, TOPIC), decoded(dst, TOPIC + "_denoised")
    for a, b in zip(orig, den):
        assert (b.header.stamp.sec, b.header.stamp.nanosec, b.header.frame_id, b.header.seq) == \
               (a.header.stamp.sec, a.header.stamp.nanosec, a.header.frame_id, a.header.seq)
        assert b.encoding == "mono8" and b.step == b.width == a.width and b.height == a.height
    # calibration texts travel with the bag (the OBV reader looks beside it)
    assert (dst.parent / "corridor_tidy_thermal.txt").read_text() == (src.parent / "corridor_thermal.txt").read_text()
    assert sorted(p.name for p in dst.parent.iterdir()) == ["corridor_tidy.bag", "corridor_tidy_imu_cam.txt",
                                                            "corridor_tidy_thermal.txt"]

    # In the harness: the tio pipeline's tidy variant (same model) on IN.
    from harness.runner import run
    from harness.sinks.report import _jsonable

    inside = run(_tio({"model": str(ckpt), "backend": "onnx"}), _obv(src), variants=["tidy"], trials=1, sinks=False)
    a = _jsonable({k: v for k, v in inside.variants["tidy"].metrics.items() if k not in _TIMING})
    assert a["frames"] == 90 and a["ate_rmse"] is not None and not a["failed"], a.get("reason")

    # Outside: `harness run tio` (same stage parameters) on OUT's new topic, registered in a user
    # datasets.yaml as an OBV sequence whose image topic is the denoised one, variant none.
    import yaml

    from harness.config import to_dict
    from harness.datasets import clear_caches

    pipe = env["dir"] / "tio_small.yaml"
    pipe.write_text(yaml.safe_dump({k: v for k, v in to_dict(_tio()).items() if k != "source"}))
    user = env["dir"] / "user_datasets.yaml"
    user.write_text(yaml.safe_dump({"version": 1, "datasets": {"obv": {
        "roots": [str(dst.parent)],
        "sequences": {"corridor_tidy": {"file": dst.name, "topics": {"image": TOPIC + "_denoised"}}}}}}))
    monkeypatch.setenv("TIDY_DATASETS", str(user))
    clear_caches()
    rc = main(["run", str(pipe), "--seq", "corridor_tidy", "--dataset", "obv", "--variants", "none", "--trials", "1",
               "--out", str(env["dir"] / "runs"), "--no-progress", "--no-rerun", "--no-mcap"])
    assert rc == 0
    (metrics_file,) = (env["dir"] / "runs").rglob("metrics.json")
    b = json.loads(metrics_file.read_text())["variants"]["none"]
    b = {k: v for k, v in b.items() if k not in _TIMING and k != "denoiser"}
    # identical frames and seeds: identical numbers
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def test_replace_keeps_topic_and_bytes_elsewhere(env, tmp_path):
    src = env["bag"]
    dst = tmp_path / "r.bag"
    res = denoise_bag(src, dst, TOPIC, replace=True, denoiser=lambda x: 255 - x)
    assert res.replaced and res.out_topic == TOPIC
    before, after = messages_by_topic(src), messages_by_topic(dst)
    assert set(after) == set(before)
    for topic in before:
        assert [t for t, _ in after[topic]] == [t for t, _ in before[topic]]
        if topic != TOPIC:
            assert after[topic] == before[topic]
    raw = decoded(src, TOPIC)
    out = decoded(dst, TOPIC)
    from harness.datasets.rosbag import decode_image

    mapper = StreamToneMapper(load_pipeline("vo").tonemap)
    for a, b in zip(raw[:5], out[:5]):
        np.testing.assert_array_equal(decode_image(b), 255 - mapper(decode_image(a)))


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_ros2_bags(tmp_path, storage):
    src = ros2_image_bag(tmp_path / f"in_{storage}", storage, n=5)
    dst = tmp_path / f"out_{storage}"
    res = denoise_bag(src, dst, "/cam/thermal", out_topic="/tidy/image", denoiser=lambda x: 255 - x)
    assert res.frames == 5 and res.counts == {"/cam/thermal": 5, "/status": 5, "/tidy/image": 5}
    before, after = messages_by_topic(src), messages_by_topic(dst)
    assert after["/status"] == before["/status"] and after["/cam/thermal"] == before["/cam/thermal"]
    assert [t for t, _ in after["/tidy/image"]] == [t for t, _ in before["/cam/thermal"]]
    import yaml

    meta = yaml.safe_load((dst / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == storage
    assert all(not p.startswith(".") for p in meta["relative_file_paths"])
    from harness.datasets.rosbag import decode_image

    mapper = StreamToneMapper(load_pipeline("vo").tonemap)
    for a, b in zip(decoded(src, "/cam/thermal"), decoded(dst, "/tidy/image")):
        assert (b.header.stamp.sec, b.header.stamp.nanosec, b.header.frame_id) == \
               (a.header.stamp.sec, a.header.stamp.nanosec, a.header.frame_id)
        np.testing.assert_array_equal(decode_image(b), 255 - mapper(decode_image(a)))


def test_8bit_input_goes_to_the_denoiser_unchanged(tmp_path):
    src = ros2_image_bag(tmp_path / "in8", "sqlite3", n=3, encoding="mono8")
    seen = []
    denoise_bag(src, tmp_path / "out8", "/cam/thermal", denoiser=lambda x: (seen.append(x.copy()), x)[1])
    from harness.datasets.rosbag import decode_image

    for a, s in zip(decoded(src, "/cam/thermal"), seen):
        np.testing.assert_array_equal(decode_image(a), s)


@pytest.mark.parametrize("kind", ["ros1", "ros2"])
def test_failure_midway_leaves_no_output_and_input_untouched(env, tmp_path, kind):
    if kind == "ros1":
        src, dst = env["bag"], tmp_path / "o.bag"
    else:
        src, dst = ros2_image_bag(tmp_path / "in2", "mcap", n=6), tmp_path / "o2"
    digest = tree_digest(src if kind == "ros2" else src.parent)
    calls = []

    def flaky(x):
        calls.append(1)
        if len(calls) == 3:
            raise RuntimeError("injected failure at frame 2")
        return x

    with pytest.raises(RuntimeError, match="injected"):
        denoise_bag(src, dst, TOPIC if kind == "ros1" else "/cam/thermal", denoiser=flaky)
    assert not dst.exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # temporary removed
    assert tree_digest(src if kind == "ros2" else src.parent) == digest


def test_existing_output_needs_force(tmp_path):
    src = ros2_image_bag(tmp_path / "in", "sqlite3", n=2)
    dst = tmp_path / "out"
    denoise_bag(src, dst, "/cam/thermal", denoiser=lambda x: x)
    with pytest.raises(HarnessError, match=r"out: exists; pass --force"):
        denoise_bag(src, dst, "/cam/thermal", denoiser=lambda x: x)
    denoise_bag(src, dst, "/cam/thermal", denoiser=lambda x: 255 - x, force=True)
    from harness.datasets.rosbag import decode_image

    first = decode_image(decoded(dst, "/cam/thermal_denoised")[0])
    assert first.dtype == np.uint8 and sorted(p.name for p in tmp_path.iterdir()) == ["in", "out"]
    with pytest.raises(HarnessError, match="OUT is IN"):
        denoise_bag(src, src, "/cam/thermal", denoiser=lambda x: x, force=True)


def test_argument_errors(tmp_path):
    src = ros2_image_bag(tmp_path / "in", "sqlite3", n=2)
    with pytest.raises(HarnessError, match=r"topic '/nope' not in bag; topics there: /cam/thermal, /status"):
        denoise_bag(src, tmp_path / "o", "/nope", denoiser=lambda x: x)
    with pytest.raises(HarnessError, match=r"holds std_msgs/msg/String, not sensor_msgs/msg/Image"):
        denoise_bag(src, tmp_path / "o", "/status", denoiser=lambda x: x)
    with pytest.raises(HarnessError, match="output topic /status already exists"):
        denoise_bag(src, tmp_path / "o", "/cam/thermal", out_topic="/status", denoiser=lambda x: x)
    with pytest.raises(HarnessError, match="do not give --out-topic"):
        denoise_bag(src, tmp_path / "o", "/cam/thermal", out_topic="/x", replace=True, denoiser=lambda x: x)
    with pytest.raises(HarnessError, match="denoiser returned float32"):
        denoise_bag(src, tmp_path / "o", "/cam/thermal", denoiser=lambda x: x.astype(np.float32))
    assert not (tmp_path / "o").exists()


def test_cli(env, tmp_path, capsys):
    src = ros2_image_bag(tmp_path / "in", "mcap", n=4)
    rc = main(["denoise-bag", str(src), str(tmp_path / "out"), "--topic", "/cam/thermal", "--model",
               str(env["ckpt"]), "--backend", "onnx", "--no-progress"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert "4 frames of /cam/thermal denoised (added as /cam/thermal_denoised)" in out and "frames/s" in out
    rc = main(["denoise-bag", str(src), str(tmp_path / "out"), "--topic", "/cam/thermal", "--model", str(env["ckpt"])])
    out, err = capsys.readouterr()
    assert rc == 1 and err.count("\n") == 1 and "exists; pass --force" in err


@pytest.mark.slow
def test_temporal_denoises_in_time_order_with_the_pattern_removed(env, tmp_path, capsys):
    """--temporal: the VideoDenoiser's output over the bag's tone-mapped frames, in order."""
    from harness.datasets.rosbag import decode_image
    from tidy.video import VideoDenoiser

    src = env["bag"]
    seen = []
    denoise_bag(src, tmp_path / "plain.bag", TOPIC, denoiser=lambda x: (seen.append(x.copy()), x)[1])
    denoise_bag(src, tmp_path / "temporal.bag", TOPIC, denoiser=lambda x: x, temporal=True)
    out = [decode_image(m) for m in decoded(tmp_path / "temporal.bag", TOPIC + "_denoised")]
    ref = VideoDenoiser(None)
    expected = [ref(x) for x in seen]
    assert len(out) == len(seen) == 90
    for a, b in zip(out, expected):
        np.testing.assert_array_equal(a, b)
    assert ref.fpn.converged and not np.array_equal(out[-1], seen[-1])  # the pattern came off
    assert main(["denoise-bag", str(src), str(tmp_path / "cli.bag"), "--topic", TOPIC, "--model", str(env["ckpt"]),
                 "--temporal", "--no-progress"]) == 0
    assert "cli.bag" in capsys.readouterr().out
