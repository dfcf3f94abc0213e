"""The ``rerun`` sink: ``recording.rrd`` in the run folder, streamed frame by frame (rerun-sdk 0.41).

Entities (``<v>`` is a variant name)::

    /                               AnnotationContext (static): class 0 persistent (green),
                                    1 new (red), 2 outlier (purple), as the paper's Fig. 7
    /<v>/image                      the variant's 8-bit frame ("none": the tone-mapped noisy
                                    input; others their denoised output), JPEG unless lossless
    /<v>/image/features             Points2D, class_ids = feature status
    /<v>/image/tracks               LineStrips2D: the last ``track_history`` positions of live tracks
    /<v>/depth                      DepthImage (u16 millimetres) when a ``depth`` stage ran
                                    (``fd.outputs["depth"].depth``); its AbsRel under /metrics
    /world                          ViewCoordinates of the dataset's world (static)
    /world/gt                       LineStrips3D of the whole ground truth (static)
    /world/camera                   Transform3D at the ground-truth pose + Pinhole (K, W x H)
    /world/<v>/trajectory           the estimate so far, Sim(3)-aligned to the ground truth so far
    /world/<v>/aligned              at the end: the whole estimate Sim(3)-aligned to the whole
                                    ground truth (static; :func:`harness.sinks.report.aligned`)
    /metrics/<m>/<v>                Scalars: features, static_ratio, we, wdsi, flicker (only with
                                    clean frames, from the second frame), denoise_ms

The estimate's own monocular frame is arbitrary, so the sink aligns it **online**: each frame it
fits a Sim(3) (Umeyama) between the positions estimated so far and the ground-truth positions of
the same frames and logs the whole estimate so far under that transform (the drawn trajectory may
therefore shift as the fit improves; frames without a ground-truth pose are left out). Without
any ground truth the raw estimate is logged instead.

Timelines: ``frame`` (the frame index) and ``sensor_time`` (the frame's ``t_ns``). The default
blueprint puts the variants' 2D views side by side in one row, the 3D view and the time series
below. Data reaches the file as it is logged: the recording stream's batcher writes a chunk at
least every 200 ms (rerun's default ``flush_tick``; flushing after every frame instead made files
about 1.7x larger, each chunk carries its own Arrow schema), so a run stopped half-way leaves a
file that ``rerun.chunk.RrdReader(path).stream()`` reads, missing at most the last 200 ms.
``close()`` (also called when a run is interrupted) flushes and adds the footer that ``store()``
needs. A file cut inside a message (a kill during a write) fails to load in rerun 0.41.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from harness.core.sequence import Frame
from harness.errors import HarnessError
from harness.sinks.frame_stats import FrameStatsConfig, OnlineAlignment, VariantLogState, status_legend, variant_color
from harness.core.run_types import FrameData, RunContext
from harness.sinks.base import Sink

METRIC_SERIES: tuple[tuple[str, str], ...] = (
    ("features", "features per frame"),
    ("static_ratio", "static-feature ratio"),
    ("we", "wavelet entropy (WE)"),
    ("wdsi", "stripe index (WDSI)"),
    ("flicker", "flicker [grey levels]"),
    ("denoise_ms", "denoiser latency [ms]"),
)
DEPTH_SERIES = ("abs_rel", "depth AbsRel")


@dataclass
class RerunSinkConfig(FrameStatsConfig):
    """Options of the ``rerun`` sink (``sinks: [{name: rerun, params: {...}}]``)."""

    spawn: bool = False
    """Also open a Rerun viewer and stream to it live (the file is written either way)."""
    point_radius: float = 2.5
    """Feature marker radius in pixels."""
    filename: str = "recording.rrd"
    """File name inside the run folder."""


def entity_name(name: str) -> str:
    """A variant name as one entity-path part (letters, digits, ``_ - .``)."""
    return re.sub(r"[^A-Za-z0-9_.\-]", "_", str(name)) or "_"


def build_blueprint(variants: list[str], depth: bool = False):
    """The default layout: 2D views in one row (depth maps in a second row); the 3D view and the
    time series below."""
    import rerun.blueprint as rrb

    views2d = [rrb.Spatial2DView(origin=f"/{entity_name(v)}/image", name=v) for v in variants]
    keyed = list(METRIC_SERIES) + ([DEPTH_SERIES] if depth else [])
    series = [rrb.TimeSeriesView(origin=f"/metrics/{key}", name=title) for key, title in keyed]
    rows = [rrb.Horizontal(*views2d, name="frames")]
    if depth:
        rows.append(rrb.Horizontal(*[rrb.Spatial2DView(origin=f"/{entity_name(v)}/depth", name=f"{v} depth")
                                     for v in variants], name="depth"))  # fmt: skip
    return rrb.Blueprint(
        rrb.Vertical(
            *rows,
            rrb.Horizontal(
                rrb.Spatial3DView(origin="/world", name="trajectories"),
                rrb.Grid(*series, name="metrics"),
                rrb.TextDocumentView(origin="/summary", name="results"),
                column_shares=[2, 3, 2],
            ),
            row_shares=[3] * len(rows) + [2],
        ),
        collapse_panels=True,
    )


class RerunSink(Sink):
    name = "rerun"
    Config = RerunSinkConfig

    def __init__(self, config: RerunSinkConfig, ctx: RunContext) -> None:
        super().__init__(config, ctx)
        import rerun as rr

        self._rr = rr
        self.path = ctx.out_dir / config.filename
        self._ents = {v: entity_name(v) for v in ctx.variants}
        if len(set(self._ents.values())) != len(self._ents):
            raise HarnessError(f"rerun sink: variant names collide as entity paths: {', '.join(ctx.variants)}")
        seq = ctx.sequence
        rec = rr.RecordingStream("tidy-harness", recording_id=f"{ctx.pipeline}/{seq.dataset}/{seq.name}/{ctx.out_dir.name}")
        blueprint = build_blueprint(ctx.variants)
        try:
            if config.spawn:
                rec.spawn(connect=False)
                rec.set_sinks(rr.FileSink(str(self.path)), rr.GrpcSink(), default_blueprint=blueprint)
            else:
                rec.save(str(self.path), default_blueprint=blueprint)
        except Exception as exc:  # noqa: BLE001 - rerun raises plain exceptions
            raise HarnessError(f"{self.path}: cannot start the Rerun recording ({exc})") from None
        self.rec = rec
        self._state = {v: VariantLogState(config.track_history, config.static_px, config.static_min_track_len)
                       for v in ctx.variants}  # fmt: skip
        self._align = {v: OnlineAlignment(config.align_every) for v in ctx.variants}
        self._raw: dict[str, list[np.ndarray]] = {v: [] for v in ctx.variants}
        self._n = 0
        self._depth_seen = False
        self._closed = False
        self._log_static()

    # -- static content -------------------------------------------------------------------------
    def _log_static(self) -> None:
        rr, rec, ctx = self._rr, self.rec, self.ctx
        rec.log("/", rr.AnnotationContext([rr.AnnotationInfo(id=k, label=lbl, color=c) for k, lbl, c in status_legend()]),
                static=True)  # fmt: skip
        rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        gt = ctx.ground_truth
        if gt is not None and len(gt) > 1:
            rec.log("/world/gt", rr.LineStrips3D([gt.positions.astype(np.float32)], colors=[(230, 230, 230)],
                                                 radii=rr.Radius.ui_points(1.5), labels=["ground truth"]), static=True)  # fmt: skip
        cam = ctx.sequence.camera
        rec.log("/world/camera", rr.Pinhole(image_from_camera=cam.K, resolution=[cam.width, cam.height],
                                            camera_xyz=rr.ViewCoordinates.RDF, image_plane_distance=0.3), static=True)  # fmt: skip
        for i, v in enumerate(ctx.variants):
            e = self._ents[v]
            for key, _title in METRIC_SERIES:
                rec.log(f"/metrics/{key}/{e}", rr.SeriesLines(colors=[variant_color(i)], names=[v]), static=True)

    # -- per frame ------------------------------------------------------------------------------
    def observe(self, frame: Frame, per_variant: dict[str, FrameData]) -> None:
        rr, rec, cfg = self._rr, self.rec, self.config
        rec.set_time("frame", sequence=int(frame.index))
        rec.set_time("sensor_time", timestamp=np.datetime64(int(frame.t_ns), "ns"))
        if frame.gt_pose is not None:
            q = np.asarray(frame.gt_pose.quat_wxyz, dtype=np.float64)
            rec.log("/world/camera", rr.Transform3D(translation=np.asarray(frame.gt_pose.position, dtype=np.float32),
                                                    quaternion=rr.Quaternion(xyzw=[q[1], q[2], q[3], q[0]])))  # fmt: skip
        do_metrics = self._n % cfg.metrics_every == 0
        for i, (v, fd) in enumerate(per_variant.items()):
            e = self._ents.get(v, entity_name(v))
            img = np.ascontiguousarray(fd.image8)
            image = rr.Image(img) if cfg.lossless or img.dtype != np.uint8 else rr.Image(img).compress(jpeg_quality=cfg.jpeg_quality)
            rec.log(f"/{e}/image", image)
            tf = fd.outputs.get("klt")
            st = self._state[v].update(tf, fd, do_metrics, cfg.wavelet_levels)
            if tf is not None:
                rec.log(f"/{e}/image/features", rr.Points2D(np.asarray(tf.pts, dtype=np.float32),
                                                            class_ids=np.asarray(tf.status, dtype=np.uint16),
                                                            radii=cfg.point_radius))  # fmt: skip
                strips = self._state[v].strips()
                rec.log(f"/{e}/image/tracks", rr.LineStrips2D([s.astype(np.float32) for s in strips], class_ids=0,
                                                              radii=rr.Radius.ui_points(1.0)))  # fmt: skip
            for key, _title in METRIC_SERIES:
                val = getattr(st, key)
                if val is None or not np.isfinite(val):
                    continue
                rec.log(f"/metrics/{key}/{e}", rr.Scalars(float(val)))
            self._log_estimate(v, e, i, fd, frame)
            self._log_depth(v, e, i, fd)
        self._n += 1

    def _log_depth(self, v: str, e: str, i: int, fd: FrameData) -> None:
        dep = fd.outputs.get("depth")
        depth = getattr(dep, "depth", None)
        if not self.config.log_depth or depth is None:
            return
        rr = self._rr
        if not self._depth_seen:  # the layout gains a row of depth views
            self._depth_seen = True
            self.rec.send_blueprint(build_blueprint(self.ctx.variants, depth=True), make_active=True, make_default=True)
            for k, name in enumerate(self.ctx.variants):
                self.rec.log(f"/metrics/{DEPTH_SERIES[0]}/{self._ents[name]}",
                             rr.SeriesLines(colors=[variant_color(k)], names=[name]), static=True)  # fmt: skip
        m = getattr(dep, "metrics", None)
        if m is not None and np.isfinite(getattr(m, "abs_rel", np.nan)):
            self.rec.log(f"/metrics/{DEPTH_SERIES[0]}/{e}", rr.Scalars(float(m.abs_rel)))
        if self._n % self.config.depth_every:
            return
        mm = np.clip(np.nan_to_num(np.asarray(depth, dtype=np.float64)) * 1000.0, 0, 65535).astype(np.uint16)
        cap = getattr(dep, "max_depth", None)
        rng = [0.0, 1000.0 * float(cap)] if cap and np.isfinite(cap) else None  # in the image's units (mm)
        self.rec.log(f"/{e}/depth", rr.DepthImage(mm, meter=1000.0, colormap="Turbo", depth_range=rng))

    def _log_estimate(self, v: str, e: str, i: int, fd: FrameData, frame: Frame) -> None:
        T = fd.outputs.get("odometry")
        if T is None:
            return
        rr = self._rr
        p = np.asarray(T, dtype=np.float64)[:3, 3]
        if self.ctx.ground_truth is None:
            self._raw[v].append(p)
            pts = np.asarray(self._raw[v])
        elif frame.gt_pose is None:  # no ground truth at this instant: nothing to pair it with
            return
        else:
            self._align[v].add(p, frame.gt_pose.position)
            pts = self._align[v].aligned()
            if pts is None:
                return
        if len(pts) > 1:
            self.rec.log(f"/world/{e}/trajectory", rr.LineStrips3D([pts.astype(np.float32)], colors=[variant_color(i)],
                                                                   radii=rr.Radius.ui_points(1.5), labels=[v]))  # fmt: skip

    # -- end ------------------------------------------------------------------------------------
    def close(self, result: Any | None = None) -> None:
        if self._closed:
            return
        self._closed = True
        rr = self._rr
        try:
            if result is not None:
                from harness.sinks.report import aligned_paths, format_table, has_metrics

                if has_metrics(result):  # the run's table (median ATE, the trials' band, overlap marks)
                    self.rec.log("/summary", rr.TextDocument(format_table(result)), static=True)

                paths = aligned_paths(result, self.ctx.variants)
                for i, v in enumerate(self.ctx.variants):
                    pts = paths.get(v)
                    if pts is None:
                        continue
                    label = f"{v} (Sim(3)-aligned)"
                    self.rec.log(f"/world/{self._ents[v]}/aligned",
                                 rr.LineStrips3D([np.asarray(pts, dtype=np.float32)], colors=[variant_color(i)],
                                                 radii=rr.Radius.ui_points(2.5), labels=[label]), static=True)  # fmt: skip
        finally:
            try:
                self.rec.flush(timeout_sec=10.0 if self.config.spawn else 1e38)
            except RuntimeError as exc:  # a live viewer that went away; the file sink is complete anyway
                import warnings

                warnings.warn(f"rerun sink: live viewer not reachable at the end ({str(exc).splitlines()[0]})", stacklevel=2)
            self.rec.disconnect()  # writes the footer (``RrdReader.store()`` needs it)
