"""The ``mcap`` sink: schemas, topics, message counts and values read back; reproducible bytes; truncation."""

from __future__ import annotations

import math
from collections import Counter
from types import SimpleNamespace

import numpy as np
import pytest
from mcap.reader import make_reader  # noqa: E402
from mcap_protobuf.decoder import DecoderFactory  # noqa: E402

from harness.core.sequence import Trajectory  # noqa: E402
from harness.errors import HarnessError  # noqa: E402
from harness.sinks.mcap_sink import McapSink, McapSinkConfig, json_decoder_factory, read_messages  # noqa: E402
from sink_fakes import (  # noqa: E402
    corridor,
    EXPECTED_FEATURES, EXPECTED_STATIC, INIT_FRAME, fake_context, fake_depth, fake_estimate, fake_frames, fake_image,
)

VARIANTS = ["none", "destripe"]
N_FRAMES = 8


def seeking_messages(path):
    """All decoded messages through the summary/index (the normal, seeking reader)."""
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory(), json_decoder_factory()])
        summary = reader.get_summary()
        msgs = [(c.topic, s.name, m.log_time, d) for s, c, m, d in reader.iter_decoded_messages()]
    return summary, msgs


@pytest.fixture(scope="module")
def tio_runs(tmp_path_factory):
    from harness.runner import run

    seq = corridor(N_FRAMES)
    out = tmp_path_factory.mktemp("mcap")
    kw = dict(variants=VARIANTS, trials=1, out=out, sinks=["mcap"], sink_params={"mcap": {"log_timing": False}})
    return run("tio", seq, **kw), run("tio", seq, **kw)


def test_mcap_schemas_topics_counts(tio_runs):
    res = tio_runs[0]
    summary, msgs = seeking_messages(res.out_dir / "recording.mcap")
    schemas = {s.name for s in summary.schemas.values()}
    assert {"foxglove.CompressedImage", "foxglove.ImageAnnotations", "foxglove.CameraCalibration",
            "foxglove.PoseInFrame", "foxglove.FrameTransform", "foxglove.PosesInFrame"} <= schemas  # fmt: skip
    assert "foxglove.RawImage" not in schemas
    counts = Counter((t, s) for t, s, _, _ in msgs)
    for v in VARIANTS:
        assert counts[(f"/{v}/image", "foxglove.CompressedImage")] == N_FRAMES
        assert counts[(f"/{v}/features", "foxglove.ImageAnnotations")] == N_FRAMES
        assert counts[(f"/{v}/calibration", "foxglove.CameraCalibration")] == N_FRAMES
    assert counts[("/gt/pose", "foxglove.PoseInFrame")] == N_FRAMES
    assert counts[("/tf", "foxglove.FrameTransform")] == N_FRAMES  # no estimate in 8 frames: ground truth only
    assert counts[("/gt/path", "foxglove.PosesInFrame")] == 1
    assert counts[("/metrics", "metrics")] == N_FRAMES
    assert counts[("/summary", "summary")] == 1
    summ = next(d for t, _, _, d in msgs if t == "/summary")
    assert set(summ["variants"]) == set(VARIANTS) and "denoise ms" not in summ["table"]  # log_timing off
    assert summ["table"].splitlines()[0] == res.table().splitlines()[0]
    for v in VARIANTS:
        assert summ["variants"][v]["failed"] == bool(res.variants[v].metrics["failed"])
        assert summ["variants"][v]["ate_trials"] == [None if not math.isfinite(a) else a for a in
                                                     [float(t.get("ate_rmse", math.nan)) for t in res.variants[v].trials]]
    assert summary.statistics.message_count == len(msgs)
    # log times are the sensor stamps
    stamps = sorted({t for _, _, t, _ in msgs})
    assert stamps == res.ground_truth.t_ns.tolist()
    img = next(d for t, _, _, d in msgs if t == "/none/image")
    assert img.format == "jpeg" and img.data[:2] == b"\xff\xd8" and img.frame_id == "camera"
    cal = next(d for t, _, _, d in msgs if t == "/none/calibration")
    from harness.datasets.synthetic.sequence import synthetic_camera

    assert (cal.width, cal.height) == (160, 128) and cal.distortion_model == "plumb_bob"
    np.testing.assert_allclose(np.reshape(cal.K, (3, 3)), synthetic_camera(160, 128).K)


def test_mcap_metrics_match_the_klt_stage(tio_runs):
    res = tio_runs[0]
    metrics = [d for t, _, _, d in read_messages(res.out_dir / "recording.mcap") if t == "/metrics"]
    assert [m["frame"] for m in metrics] == list(range(N_FRAMES))
    for v in VARIANTS:
        art = res.variants[v].artifacts
        assert [m["variants"][v]["features"] for m in metrics] == art["features_per_frame"].tolist()
        for m, s in zip(metrics, art["static_ratio_per_frame"]):
            got = m["variants"][v]["static_ratio"]
            assert got is None if math.isnan(s) else got == pytest.approx(s)
        # flicker against the clean frames, as the klt stage computes it (none on the first frame)
        assert [m["variants"][v]["flicker"] for m in metrics] == [
            None if math.isnan(f) else pytest.approx(f) for f in art["flicker_per_frame"]]
        assert metrics[0]["variants"][v]["flicker"] is None and metrics[1]["variants"][v]["flicker"] > 0
        assert all("denoise_ms" not in m["variants"][v] for m in metrics)  # log_timing off
        assert all(0.0 < m["variants"][v]["we"] <= 1.0 for m in metrics)
    feats = [d for t, _, _, d in read_messages(res.out_dir / "recording.mcap") if t == "/destripe/features"]
    kinds = [(p.type, round(p.outline_color.r, 3), round(p.outline_color.g, 3)) for p in feats[-1].points]
    assert kinds[:3] == [(1, 0.0, round(200 / 255, 3)), (1, round(230 / 255, 3), round(20 / 255, 3)),
                         (1, round(160 / 255, 3), round(32 / 255, 3))]  # POINTS: persistent, new, outlier  # fmt: skip
    assert kinds[3][0] == 4  # LINE_LIST of the track segments
    live = metrics[-1]["variants"]["destripe"]["features"]
    assert len(feats[-1].points[0].points) + len(feats[-1].points[1].points) == live


def test_two_runs_give_identical_files(tio_runs):
    a, b = (r.out_dir / "recording.mcap" for r in tio_runs)
    assert a != b
    assert a.read_bytes() == b.read_bytes()


def _feed(tmp_path, n, **cfg):
    ctx = fake_context(tmp_path, n, ["none", "tidy"])
    sink = McapSink(McapSinkConfig(**cfg), ctx)
    frames = fake_frames(n, ctx.variants)
    for fr, per in frames:
        sink.observe(fr, per)
    return sink, ctx, frames


def test_fake_frames_lossless_poses_and_aligned_path(tmp_path):
    n = 10
    sink, ctx, frames = _feed(tmp_path, n, lossless=True, metrics_every=3)
    gt = ctx.ground_truth
    est = Trajectory.from_matrices(gt.t_ns[INIT_FRAME:],
                                   np.array([fake_estimate(fr.gt_pose.matrix()) for fr, _ in frames[INIT_FRAME:]]))  # fmt: skip
    sink.close(SimpleNamespace(ground_truth=gt, variants={"tidy": SimpleNamespace(artifacts={"trajectory": est}),
                                                          "none": SimpleNamespace(artifacts={})}))  # fmt: skip
    summary, msgs = seeking_messages(tmp_path / "recording.mcap")
    assert "foxglove.RawImage" in {s.name for s in summary.schemas.values()}
    imgs = [d for t, _, _, d in msgs if t == "/tidy/image"]
    assert len(imgs) == n and imgs[4].encoding == "mono8" and imgs[4].step == imgs[4].width
    np.testing.assert_array_equal(np.frombuffer(imgs[4].data, np.uint8).reshape(imgs[4].height, -1), fake_image(4, 1))
    # online-aligned estimate: from the third pair on, equal to the ground truth
    poses = [d for t, _, _, d in msgs if t == "/tidy/pose"]
    assert len(poses) == n - INIT_FRAME - 2
    for d, i in zip(poses, range(INIT_FRAME + 2, n)):
        p = d.pose.position
        np.testing.assert_allclose([p.x, p.y, p.z], gt.positions[i], atol=1e-6)
        q = d.pose.orientation
        assert abs(np.dot([q.w, q.x, q.y, q.z], gt.quats_wxyz[i])) == pytest.approx(1.0, abs=1e-9)
        assert d.frame_id == "world"
    tf_children = Counter(d.child_frame_id for t, _, _, d in msgs if t == "/tf")
    assert tf_children == {"camera": n, "none/camera": n - INIT_FRAME - 2, "tidy/camera": n - INIT_FRAME - 2}
    path = [d for t, _, _, d in msgs if t == "/tidy/path_aligned"]
    assert len(path) == 1 and not any(t == "/none/path_aligned" for t, _, _, _ in msgs)
    got = np.array([[p.position.x, p.position.y, p.position.z] for p in path[0].poses])
    np.testing.assert_allclose(got, gt.positions[INIT_FRAME:], atol=1e-6)
    metrics = [d for t, _, _, d in msgs if t == "/metrics"]
    assert [m["variants"]["tidy"]["features"] for m in metrics] == [EXPECTED_FEATURES] * n
    st = [m["variants"]["none"]["static_ratio"] for m in metrics]
    assert st == [None if math.isnan(e) else pytest.approx(e) for e in EXPECTED_STATIC[:n]]
    assert [m["variants"]["tidy"]["denoise_ms"] for m in metrics] == [2.5] * n
    assert [m["variants"]["tidy"]["we"] is not None for m in metrics] == [i % 3 == 0 for i in range(n)]


def test_truncated_file_reads_in_streaming_mode(tmp_path):
    """A writer that died after 3 frames: no summary, yet every flushed frame is there."""
    sink, _, _ = _feed(tmp_path, 3)
    data = (tmp_path / "recording.mcap").read_bytes()
    sink.close(None)
    killed = tmp_path / "killed.mcap"
    killed.write_bytes(data)
    counts = Counter(t for t, _, _, _ in read_messages(killed))
    assert counts["/none/image"] == counts["/tidy/image"] == counts["/metrics"] == 3
    # cut inside the last record too: the complete records before it still read
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:-100])
    counts = Counter(t for t, _, _, _ in read_messages(cut))
    assert counts["/none/image"] == 3 and counts["/metrics"] == 2
    with pytest.raises(HarnessError, match="unreadable MCAP"):
        list(read_messages(cut, tolerate_truncation=False))
    # the closed file has its summary
    summary, msgs = seeking_messages(tmp_path / "recording.mcap")
    assert summary is not None and summary.statistics.message_count == len(msgs)


def test_config_validation(tmp_path):
    with pytest.raises(ValueError, match="compression"):
        McapSinkConfig(compression="gzip")
    with pytest.raises(ValueError, match="chunk_size"):
        McapSinkConfig(chunk_size=0)


def test_depth_maps(tmp_path):
    n = 2
    ctx = fake_context(tmp_path, n, ["none", "tidy"])
    sink = McapSink(McapSinkConfig(), ctx)
    for fr, per in fake_frames(n, ctx.variants):
        for k, fd in enumerate(per.values()):
            depth = np.full(fd.image8.shape, 1.25 + k, np.float32)
            depth[1, 2] = 0.0
            fd.outputs["depth"] = fake_depth(depth, abs_rel=0.2)
        sink.observe(fr, per)
    sink.close(None)
    _, msgs = seeking_messages(tmp_path / "recording.mcap")
    dm = [d for t, s, _, d in msgs if t == "/none/depth"]
    assert len(dm) == n and dm[0].encoding == "16UC1" and dm[0].step == 2 * dm[0].width
    mm = np.frombuffer(dm[0].data, "<u2").reshape(dm[0].height, dm[0].width)
    assert mm[1, 2] == 0 and mm[0, 0] == 1250
    metrics = [d for t, _, _, d in msgs if t == "/metrics"]
    assert [m["variants"]["tidy"]["abs_rel"] for m in metrics] == [0.2] * n
