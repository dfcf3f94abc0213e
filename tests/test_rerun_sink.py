"""The ``rerun`` sink: entity paths, blueprint, frame counts and logged values read back from the .rrd."""

from __future__ import annotations

import math
import shutil
from types import SimpleNamespace

import numpy as np
import pytest
from rerun.chunk import RrdReader  # noqa: E402

from harness.core.sequence import Trajectory  # noqa: E402
from harness.sinks.frame_stats import OnlineAlignment  # noqa: E402
from harness.sinks.rerun_sink import RerunSink, RerunSinkConfig  # noqa: E402
from sink_fakes import (  # noqa: E402
    corridor,
    EXPECTED_FEATURES, EXPECTED_STATIC, INIT_FRAME, SIM3, fake_context, fake_depth, fake_estimate, fake_frames,
)

VARIANTS = ["none", "destripe"]
N_FRAMES = 8


def columns(store, entity: str, column: str) -> list:
    """Values of ``column`` over every row of ``entity``, in frame order (never whole image rows)."""
    rows = []
    for chunk in store.stream().to_chunks():
        if chunk.entity_path != entity:
            continue
        rb = chunk.to_record_batch()
        if column not in rb.schema.names:
            continue
        frames = rb.column("frame").to_pylist() if "frame" in rb.schema.names else [None] * rb.num_rows
        rows += list(zip(frames, rb.column(column).to_pylist()))
    rows.sort(key=lambda r: -1 if r[0] is None else r[0])
    return rows


def frames_of(store, entity: str, column: str) -> list[int]:
    return [f for f, _ in columns(store, entity, column)]


@pytest.fixture(scope="module")
def tio_run(tmp_path_factory):
    from harness.runner import run

    seq = corridor(N_FRAMES)
    res = run("tio", seq, variants=VARIANTS, trials=1, out=tmp_path_factory.mktemp("rr"), sinks=["rerun"])
    reader = RrdReader(str(res.out_dir / "recording.rrd"))
    return res, reader, reader.store()


def test_rrd_entities_blueprint_and_frames(tio_run):
    res, reader, store = tio_run
    paths = set(store.schema().entity_paths())
    for v in VARIANTS:
        assert {f"/{v}/image", f"/{v}/image/features", f"/{v}/image/tracks"} <= paths
        for m in ("features", "static_ratio", "we", "wdsi", "flicker", "denoise_ms"):
            assert f"/metrics/{m}/{v}" in paths
    assert {"/", "/world", "/world/gt", "/world/camera"} <= paths
    assert len(reader.recordings()) == 1
    assert len(reader.blueprints()) == 1
    arch = set(store.schema().archetypes())
    assert {"rerun.archetypes.EncodedImage", "rerun.archetypes.Points2D", "rerun.archetypes.LineStrips2D",
            "rerun.archetypes.Pinhole", "rerun.archetypes.Transform3D", "rerun.archetypes.Scalars",
            "rerun.archetypes.AnnotationContext", "rerun.archetypes.LineStrips3D"} <= arch  # fmt: skip
    assert "rerun.archetypes.Image" not in arch  # JPEG by default
    assert "/summary" in paths and "rerun.archetypes.TextDocument" in arch  # the run's table at the end
    text = columns(store, "/summary", "TextDocument:text")
    assert len(text) == 1 and str(text[0][1][0]).splitlines()[1] == res.table().splitlines()[0]  # after the ``` fence
    for v in VARIANTS:
        assert frames_of(store, f"/{v}/image", "EncodedImage:media_type") == list(range(N_FRAMES))
    assert frames_of(store, "/world/camera", "Transform3D:translation") == list(range(N_FRAMES))
    # the 3D ground truth is the whole sequence, logged once (static)
    gt = columns(store, "/world/gt", "LineStrips3D:strips")
    assert len(gt) == 1 and gt[0][0] is None
    np.testing.assert_allclose(np.asarray(gt[0][1][0]), res.ground_truth.positions, atol=1e-5)


def test_rrd_series_match_the_klt_stage(tio_run):
    res, _, store = tio_run
    for v in VARIANTS:
        art = res.variants[v].artifacts
        feats = columns(store, f"/metrics/features/{v}", "Scalars:scalars")
        assert [f for f, _ in feats] == list(range(N_FRAMES))
        assert [x[0] for _, x in feats] == [float(n) for n in art["features_per_frame"]]
        static = dict((f, x[0]) for f, x in columns(store, f"/metrics/static_ratio/{v}", "Scalars:scalars"))
        for i, s in enumerate(art["static_ratio_per_frame"]):
            assert (i not in static) if math.isnan(s) else static[i] == pytest.approx(s)
        # flicker against the clean frames, as the klt stage computes it: from frame 1 on
        flicker = columns(store, f"/metrics/flicker/{v}", "Scalars:scalars")
        assert [f for f, _ in flicker] == list(range(1, N_FRAMES))
        assert [x[0] for _, x in flicker] == pytest.approx(art["flicker_per_frame"][1:].tolist())
        # Fig. 7 colours as class ids: frame 0 has only new features, later frames mostly persistent
        ids = columns(store, f"/{v}/image/features", "Points2D:class_ids")
        assert set(ids[0][1]) == {1}
        assert set(ids[-1][1]) <= {0, 1, 2} and 0 in ids[-1][1]


def test_rrd_annotation_context_colours(tio_run):
    _, _, store = tio_run
    ctx = columns(store, "/", "AnnotationContext:context")
    assert len(ctx) == 1
    infos = {c["class_id"]: (c["class_description"]["info"]["label"], c["class_description"]["info"]["color"])
             for c in ctx[0][1][0]}  # fmt: skip
    rgba = lambda c: ((c >> 24) & 255, (c >> 16) & 255, (c >> 8) & 255)  # noqa: E731
    assert infos[0][0] == "persistent" and rgba(infos[0][1]) == (0, 200, 0)
    assert infos[1][0] == "new" and rgba(infos[1][1]) == (230, 20, 20)
    assert infos[2][0] == "outlier" and rgba(infos[2][1]) == (160, 32, 240)


def _feed(tmp_path, n, **cfg):
    ctx = fake_context(tmp_path, n, ["none", "tidy"])
    sink = RerunSink(RerunSinkConfig(**cfg), ctx)
    frames = fake_frames(n, ctx.variants)
    for fr, per in frames:
        sink.observe(fr, per)
    return sink, ctx, frames


def test_fake_frames_values_tracks_and_online_alignment(tmp_path):
    from tidy.metrics import wavelet_entropy, wdsi

    n = 8
    sink, ctx, frames = _feed(tmp_path, n, track_history=3, metrics_every=2)
    sink.close(None)
    store = RrdReader(str(tmp_path / "recording.rrd")).store()
    feats = columns(store, "/metrics/features/tidy", "Scalars:scalars")
    assert [x[0] for _, x in feats] == [EXPECTED_FEATURES] * n
    static = columns(store, "/metrics/static_ratio/none", "Scalars:scalars")
    assert [f for f, _ in static] == [i for i in range(n) if not math.isnan(EXPECTED_STATIC[i])]
    assert all(x[0] == pytest.approx(0.4) for _, x in static)
    lat = columns(store, "/metrics/denoise_ms/tidy", "Scalars:scalars")
    assert [x[0] for _, x in lat] == [2.5] * n
    # WE/WDSI every 2nd frame, of the variant's own image
    we = columns(store, "/metrics/we/tidy", "Scalars:scalars")
    assert [f for f, _ in we] == [0, 2, 4, 6]
    for f, x in we:
        assert x[0] == pytest.approx(wavelet_entropy(frames[f][1]["tidy"].image8))
    wd = columns(store, "/metrics/wdsi/none", "Scalars:scalars")
    assert wd[1][1][0] == pytest.approx(wdsi(frames[2][1]["none"].image8))
    # tracks: at most 3 positions, only for features seen twice; moving ids shift 1 px a frame
    strips = columns(store, "/none/image/tracks", "LineStrips2D:strips")
    assert strips[0][1] == []  # frame 0: nothing seen twice
    last = [np.asarray(s) for s in strips[-1][1]]
    assert len(last) == 5 and all(len(s) == 3 for s in last)
    np.testing.assert_allclose(last[2], [[30 + n - 3, 20], [30 + n - 2, 20], [30 + n - 1, 20]])
    # the online Sim(3) alignment brings the estimate back onto the ground truth
    traj = columns(store, "/world/tidy/trajectory", "LineStrips3D:strips")
    assert traj[0][0] == INIT_FRAME + 2  # three pairs are needed for a Sim(3) fit
    gt = ctx.ground_truth.positions
    for f, s in traj:
        np.testing.assert_allclose(np.asarray(s[0]), gt[INIT_FRAME:f + 1], atol=1e-4)


def test_trajectory_is_logged_every_nth_frame_and_decimated(tmp_path):
    n = 8
    sink, ctx, _ = _feed(tmp_path, n, trajectory_every=2, trajectory_points=3)
    sink.close(None)
    store = RrdReader(str(tmp_path / "recording.rrd")).store()
    traj = columns(store, "/world/tidy/trajectory", "LineStrips3D:strips")
    first = INIT_FRAME + 2
    assert [f for f, _ in traj] == list(range(first, n, 2))
    gt = ctx.ground_truth.positions
    for f, s in traj:  # at most 3 points: the first, the latest and one between, on the ground truth
        pts = np.asarray(s[0])
        assert len(pts) == min(3, f - INIT_FRAME + 1)
        np.testing.assert_allclose(pts[0], gt[INIT_FRAME], atol=1e-4)
        np.testing.assert_allclose(pts[-1], gt[f], atol=1e-4)
    heads = columns(store, "/world/tidy/head", "Points3D:positions")
    assert [f for f, _ in heads] == list(range(first, n))  # the head moves every frame


def test_close_with_result_logs_the_aligned_trajectory(tmp_path):
    n = 10
    sink, ctx, frames = _feed(tmp_path, n, lossless=True)
    gt = ctx.ground_truth
    est_T = np.array([fake_estimate(fr.gt_pose.matrix()) for fr, _ in frames[INIT_FRAME:]])
    est = Trajectory.from_matrices(gt.t_ns[INIT_FRAME:], est_T)
    result = SimpleNamespace(ground_truth=gt, variants={"tidy": SimpleNamespace(artifacts={"trajectory": est}),
                                                        "none": SimpleNamespace(artifacts={})})  # fmt: skip
    sink.close(result)
    sink.close(result)  # idempotent
    store = RrdReader(str(tmp_path / "recording.rrd")).store()
    paths = set(store.schema().entity_paths())
    assert "/world/tidy/aligned" in paths and "/world/none/aligned" not in paths
    al = columns(store, "/world/tidy/aligned", "LineStrips3D:strips")
    assert len(al) == 1 and al[0][0] is None  # static
    np.testing.assert_allclose(np.asarray(al[0][1][0]), gt.positions[INIT_FRAME:], atol=1e-4)
    arch = set(store.schema().archetypes())
    assert "rerun.archetypes.Image" in arch and "rerun.archetypes.EncodedImage" not in arch  # lossless
    assert frames_of(store, "/tidy/image", "Image:buffer") == list(range(n))


@pytest.mark.filterwarnings("ignore:RRD file has no footer")
def test_unfinished_file_streams(tmp_path):
    """A run killed before close(): the file has no footer but every flushed frame is readable."""
    sink, _, _ = _feed(tmp_path, 3)
    sink.rec.flush()  # what the batcher does by itself within 200 ms
    cut = tmp_path / "killed.rrd"
    shutil.copy(tmp_path / "recording.rrd", cut)
    sink.close(None)
    store = RrdReader(str(cut)).stream().collect()
    assert frames_of(store, "/tidy/image", "EncodedImage:media_type") == [0, 1, 2]


def test_config_validation():
    with pytest.raises(ValueError, match="jpeg_quality"):
        RerunSinkConfig(jpeg_quality=0)
    with pytest.raises(ValueError, match="metrics_every"):
        RerunSinkConfig(metrics_every=0)


def test_online_alignment_recovers_a_known_sim3():
    s, R, t = SIM3
    rng = np.random.default_rng(3)
    gt = rng.normal(size=(12, 3))
    est = (gt - t) @ R / s  # R^T (gt - t) / s, row-wise
    al = OnlineAlignment()
    for k in range(2):
        al.add(est[k], gt[k])
    assert al.aligned() is None  # two pairs do not fix a Sim(3)
    for k in range(2, 12):
        al.add(est[k], gt[k])
    np.testing.assert_allclose(al.aligned(), gt, atol=1e-9)
    s_fit, R_fit, t_fit = al.transform()
    assert s_fit == pytest.approx(s) and np.allclose(R_fit, R) and np.allclose(t_fit, t)
    still = OnlineAlignment()
    for k in range(5):
        still.add(np.zeros(3), gt[k])
    assert still.aligned() is None  # an estimate that does not move


def test_depth_maps_get_their_own_views(tmp_path):
    n = 3
    ctx = fake_context(tmp_path, n, ["none", "tidy"])
    sink = RerunSink(RerunSinkConfig(), ctx)
    for fr, per in fake_frames(n, ctx.variants):
        for k, fd in enumerate(per.values()):
            depth = np.full(fd.image8.shape, 2.0 + k, np.float32)
            depth[0, 0] = 0.0  # invalid
            fd.outputs["depth"] = fake_depth(depth, abs_rel=0.1 * (k + 1))
        sink.observe(fr, per)
    sink.close(None)
    reader = RrdReader(str(tmp_path / "recording.rrd"))
    store = reader.store()
    assert "rerun.archetypes.DepthImage" in set(store.schema().archetypes())
    assert frames_of(store, "/tidy/depth", "DepthImage:buffer") == [0, 1, 2]
    meter = columns(store, "/tidy/depth", "DepthImage:meter")
    assert meter[0][1] == [1000.0]  # u16 millimetres
    buf = np.frombuffer(bytes(columns(store, "/tidy/depth", "DepthImage:buffer")[0][1][0]), np.uint16)
    assert buf[0] == 0 and set(buf[1:].tolist()) == {3000}
    assert [x[0] for _, x in columns(store, "/metrics/abs_rel/none", "Scalars:scalars")] == [pytest.approx(0.1)] * 3


def test_depth_views_share_one_range_with_the_ground_truth_and_show_the_error(tmp_path):
    import dataclasses

    n = 2
    ctx = fake_context(tmp_path, n, ["none", "tidy"])
    sink = RerunSink(RerunSinkConfig(), ctx)
    for fr, per in fake_frames(n, ctx.variants):
        gt = np.full(next(iter(per.values())).image8.shape, 2.0, np.float32)
        fr2 = dataclasses.replace(fr, gt_depth=gt)
        for k, fd in enumerate(per.values()):
            fd.frame = fr2
            # no evaluation cap: the range comes from the ground truth
            fd.outputs["depth"] = fake_depth(np.full(gt.shape, 2.0 + k, np.float32), abs_rel=0.5 * k, max_depth=math.nan)
        sink.observe(fr2, per)
    sink.close(None)
    store = RrdReader(str(tmp_path / "recording.rrd")).store()
    ranges = {e: columns(store, e, "DepthImage:depth_range")[0][1] for e in ("/none/depth", "/tidy/depth", "/depth_gt")}
    assert len({str(r) for r in ranges.values()}) == 1  # one range for every view
    err = columns(store, "/tidy/depth_error", "Image:buffer")
    assert frames_of(store, "/none/depth_error", "Image:buffer") == [0, 1]
    px = np.frombuffer(bytes(err[0][1][0]), np.uint8).reshape(-1, 3)
    assert (px == px[0]).all() and px[0].sum() > 300  # |3 - 2| / 2 = 0.5: the top of the colour map
    zero = np.frombuffer(bytes(columns(store, "/none/depth_error", "Image:buffer")[0][1][0]), np.uint8).reshape(-1, 3)
    assert (zero == zero[0]).all() and zero[0].sum() < 100  # no error: the bottom of the map
    views = blueprint_views(RrdReader(str(tmp_path / "recording.rrd")))
    assert {"none depth", "tidy depth", "ground-truth depth", "tidy |error|/depth", "depth AbsRel"} <= set(views)
    assert "features [count]" not in views  # a depth run tracks nothing


def test_tio_preset_records_rerun_and_mcap():
    from harness.config import from_dict
    from harness.pipeline import load_pipeline

    sinks = {s.name: s.params for s in load_pipeline("tio").sinks}
    assert list(sinks) == ["rerun", "mcap"]
    cfg = from_dict(RerunSinkConfig, {**sinks["rerun"], "spawn": False, "lossless": True}, "tio")  # what `harness run` adds
    assert cfg.lossless and not cfg.spawn and cfg.jpeg_quality == 75


# ------------------------------------------------------------------ the blueprint, read back


def blueprint_views(reader) -> dict[str, dict]:
    """``view name -> {component column: value}`` of the recording's blueprint with the most views.

    A depth run sends a second blueprint (with the depth rows) when its first depth map arrives; the
    file then holds two blueprint stores, in no fixed order, and the depth one is the larger."""
    found = [_views_of(reader.store(store=b)) for b in reader.blueprints()]
    return max(found, key=len)


def _views_of(store) -> dict[str, dict]:
    by_id: dict[str, dict] = {}
    for chunk in store.stream().to_chunks():
        path = str(chunk.entity_path)
        if not path.startswith("/view/"):
            continue
        vid = path.split("/")[2]
        rb = chunk.to_record_batch()
        for n in rb.schema.names:
            if ":" in n:
                by_id.setdefault(vid, {})[n] = rb.column(n).to_pylist()[-1]
    return {str(d["ViewBlueprint:display_name"][0]): d for d in by_id.values() if "ViewBlueprint:display_name" in d}


def test_blueprint_frames_every_image_view_identically(tio_run):
    """Fixed 2D bounds (the image size) on every variant's view, so noisy and denoised are
    pixel-comparable; the 3D eye looks at the ground-truth path's centre; short plot titles."""
    res, reader, _ = tio_run
    views = blueprint_views(reader)
    w, h = res.image_size
    for v in VARIANTS:
        rng = views[v]["VisualBounds2D:range"][0]
        assert rng == {"x_range": [0.0, float(w)], "y_range": [0.0, float(h)]}, v
    eye = views["trajectories"]
    gt = res.ground_truth.positions
    np.testing.assert_allclose(eye["EyeControls3D:look_target"][0], 0.5 * (gt.min(0) + gt.max(0)), atol=1e-5)
    assert {"features [count]", "static ratio", "WE (random noise)", "WDSI (stripes)", "flicker [grey]",
            "denoise [ms]", "status", "results"} <= set(views)  # fmt: skip
    assert all(len(n) <= 18 for n in views)  # titles that fit a 1920-px grid of three plots


def test_status_panel_says_when_a_variant_has_no_pose(tmp_path):
    """Before the estimate initialises the status reads "not initialised" and a labelled marker
    sits at the camera; after, "tracking (since frame k)"; the synthetic clock is seconds from 0."""
    n = 8
    sink, ctx, frames = _feed(tmp_path, n)
    sink.close(None)
    store = RrdReader(str(tmp_path / "recording.rrd")).store()
    status = columns(store, "/status", "TextDocument:text")
    first, last = str(status[0][1][0]), str(status[-1][1][0])
    assert "| tidy | blue | not initialised |" in first
    assert f"| tidy | blue | tracking (since frame {INIT_FRAME}) |" in last
    assert "green = persistent, red = new, purple = outlier" in last
    marks = columns(store, "/world/tidy/state", "Points3D:labels")
    assert marks and all(str(m[1][0]) == "tidy: not initialised" for m in marks) and marks[-1][0] < INIT_FRAME
    heads = columns(store, "/world/tidy/head/label", "Points3D:labels")
    assert heads and str(heads[0][1][0]) == "tidy"
    # stamps from 1 s (no real epoch): the sensor_time timeline holds durations from the first frame
    import pyarrow as pa

    rb = next(c.to_record_batch() for c in store.stream().to_chunks() if str(c.entity_path) == "/tidy/image")
    assert pa.types.is_duration(rb.schema.field("sensor_time").type)
    t = sorted(x.total_seconds() for x in rb.column("sensor_time").to_pylist() if x is not None)
    assert t[0] == 0.0 and t[-1] > 0


# ------------------------------------------------------------------ what a person meets in the viewer


def test_without_clean_frames_the_flicker_cell_says_why(tmp_path, tio_run):
    """The fake frames carry no clean image (a real recording): no flicker series, and the flicker
    cell of the grid is a text naming the reason; the synthetic run keeps its flicker plot."""
    sink, _, _ = _feed(tmp_path, 4)
    sink.close(None)
    reader = RrdReader(str(tmp_path / "recording.rrd"))
    store = reader.store()
    paths = set(store.schema().entity_paths())
    assert not any(p.startswith("/metrics/flicker/") and columns(store, p, "Scalars:scalars") for p in paths)
    note = columns(store, "/metrics/flicker_note", "TextDocument:text")
    assert len(note) == 1 and note[0][0] is None and "no clean" in str(note[0][1][0])
    views = blueprint_views(reader)
    assert views["flicker [grey]"]["ViewBlueprint:class_identifier"] == ["TextDocument"]
    assert views["flicker [grey]"]["ViewBlueprint:space_origin"] == ["/metrics/flicker_note"]
    _, synthetic, _ = tio_run
    assert blueprint_views(synthetic)["flicker [grey]"]["ViewBlueprint:class_identifier"] == ["TimeSeries"]


def test_no_plot_shows_a_legend_over_its_data(tio_run, tmp_path):
    """A legend sits inside its plot and covers lines (features [count] runs along the top); the
    plots have none, and the status panel says which colour is which variant."""
    _, reader, store = tio_run
    for views in (blueprint_views(reader), _views_of(reader.store(store=reader.blueprints()[0]))):
        plots = {n: d for n, d in views.items() if d["ViewBlueprint:class_identifier"] == ["TimeSeries"]}
        assert len(plots) >= 5
        assert all(d.get("PlotLegend:visible") == [False] for d in plots.values()), plots
    status = str(columns(store, "/status", "TextDocument:text")[-1][1][0])
    assert "| none | orange |" in status and "| destripe | blue |" in status and "no legend" in status


def test_labels_of_coinciding_estimates_are_apart(tmp_path):
    """Both variants get the same estimate (their heads coincide): each name hangs on its own
    flag, one label step per variant above the head, with a pole from the head up to it."""
    sink, _, _ = _feed(tmp_path, 6)
    step = sink._label_step
    sink.close(None)
    store = RrdReader(str(tmp_path / "recording.rrd")).store()
    last = {v: np.asarray(columns(store, f"/world/{v}/head", "Points3D:positions")[-1][1][0]) for v in ("none", "tidy")}
    np.testing.assert_allclose(last["none"], last["tidy"], atol=1e-6)  # the same point
    labels = {}
    for k, v in enumerate(("none", "tidy")):
        f, pos = columns(store, f"/world/{v}/head/label", "Points3D:positions")[-1]
        assert columns(store, f"/world/{v}/head/label", "Points3D:labels")[-1][1] == [v]
        labels[v] = np.asarray(pos[0])
        np.testing.assert_allclose(labels[v] - last[v], [0.0, 0.0, (k + 1) * step], atol=1e-5)
        pole = np.asarray(columns(store, f"/world/{v}/head/pole", "LineStrips3D:strips")[-1][1][0])
        np.testing.assert_allclose(pole, [last[v], labels[v]], atol=1e-5)
        assert not columns(store, f"/world/{v}/head", "Points3D:labels")  # the point itself carries no text
    assert np.linalg.norm(labels["none"] - labels["tidy"]) >= step - 1e-6


@pytest.mark.filterwarnings("ignore:RRD file has no footer")
def test_the_file_streams_without_a_footer_and_close_adds_it_compacted(tmp_path):
    """While the run goes on the file has no footer (rerun's footer keeps a manifest entry per
    chunk in memory for the whole run); close() rewrites it with the footer, every row kept and
    consecutive chunks of an entity merged."""
    n = 30
    ctx = fake_context(tmp_path, n, ["none", "tidy"])
    sink = RerunSink(RerunSinkConfig(), ctx)
    for fr, per in fake_frames(n, ctx.variants):
        sink.observe(fr, per)
        sink.rec.flush()  # a chunk per entity and frame, as on a slow run (one per 200 ms tick)
    live = tmp_path / "live.rrd"
    shutil.copy(sink.path, live)
    with pytest.raises(Exception, match="footer"):
        RrdReader(str(live)).store()

    def rows(reader):
        out: dict = {}
        for c in reader.stream():
            out.setdefault(c.entity_path, [0, 0])
            out[c.entity_path][0] += c.num_rows
            out[c.entity_path][1] += 1
        return out

    before = rows(RrdReader(str(live)))
    sink.close(None)
    after = rows(RrdReader(str(sink.path)))
    assert {e: r for e, (r, _) in after.items()} == {e: r for e, (r, _) in before.items()}  # no row lost
    assert before["/tidy/image"][1] >= n and after["/tidy/image"][1] == 1  # one chunk per frame -> one
    assert sum(c for _, c in after.values()) < sum(c for _, c in before.values()) / 5
    store = RrdReader(str(sink.path)).store()  # the footer is there
    assert frames_of(store, "/tidy/image", "EncodedImage:media_type") == list(range(n))
    assert not list(tmp_path.glob(".recording.rrd.*"))  # no temporary left
    import os

    mask = os.umask(0o022)
    os.umask(mask)
    assert sink.path.stat().st_mode & 0o777 == live.stat().st_mode & 0o777 == 0o666 & ~mask  # not mkstemp's 0600
    import subprocess
    import sys
    from pathlib import Path

    cli = Path(sys.executable).parent / "rerun"
    if cli.is_file():
        assert subprocess.run([str(cli), "rrd", "verify", str(sink.path)], env={"CI": "1", "PATH": ""},
                              capture_output=True).returncode == 0  # fmt: skip
