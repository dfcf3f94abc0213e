"""The ``rerun`` sink: ``recording.rrd`` in the run folder, streamed frame by frame (rerun-sdk 0.41).

Entities (``<v>`` is a variant name)::

    /                               AnnotationContext (static): class 0 persistent (green),
                                    1 new (red), 2 outlier (purple), as the paper's Fig. 7
    /<v>/image                      the variant's 8-bit frame ("none": the tone-mapped noisy
                                    input; others their denoised output), JPEG unless lossless
    /<v>/image/features             Points2D, class_ids = feature status
    /<v>/image/tracks               LineStrips2D: the last ``track_history`` positions of live tracks
    /<v>/depth                      DepthImage (u16 millimetres) when a ``depth`` stage ran
                                    (``fd.outputs["depth"].depth``); its AbsRel under /metrics;
                                    one colour map (Turbo) and one range for all variants
    /<v>/depth_error                |pred - gt| / gt as an Inferno image (0 .. 0.5), black where invalid
    /depth_gt                       the ground-truth DepthImage, same map and range
    /status                         TextDocument (markdown): each variant's state (not initialised,
                                    tracking since frame k, lost), its colour, the feature classes
    /world                          ViewCoordinates of the dataset's world (static)
    /world/gt                       LineStrips3D of the whole ground truth (static)
    /world/camera                   Transform3D at the ground-truth pose + Pinhole (K, W x H)
    /world/<v>/trajectory           the estimate so far, Sim(3)-aligned to the ground truth so far
                                    (every ``trajectory_every`` frames, at most ``trajectory_points``)
    /world/<v>/head                 its latest position (a point); ``head/pole`` and ``head/label``: a
                                    flag, a thin pole up to the variant's name, one label height per variant
    /world/<v>/state                while the variant has no pose: a labelled marker at the camera
    /world/gt/start                 "ground truth (start)" (one label, not one per strip)
    /world/<v>/aligned              at the end: the whole estimate aligned to the whole ground truth
                                    by the transform of its ATE (Sim(3) when it has none; static;
                                    :func:`harness.sinks.report.aligned_paths`)
    /metrics/<m>/<v>                Scalars: features, static_ratio, we, wdsi, flicker (only with
                                    clean frames, from the second frame), denoise_ms
    /metrics/flicker_note           TextDocument (static), only without clean frames: why there is no
                                    flicker plot

The estimate's own monocular frame is arbitrary, so the sink aligns it **online**: each frame it
fits a Sim(3) (Umeyama) between the positions estimated so far and the ground-truth positions of
the same frames and logs the whole estimate so far under that transform (the drawn trajectory may
therefore shift as the fit improves; frames without a ground-truth pose are left out). Without
any ground truth the raw estimate is logged instead.

Timelines: ``frame`` (the frame index) and ``sensor_time``: the frame's ``t_ns`` as a date for
real epochs, as seconds since the first frame for stamps from an arbitrary zero (synthetic data,
:data:`REAL_EPOCH_NS`). The recording carries the default layout of
:func:`harness.sinks.rerun_blueprint.build_blueprint`, sent again when what it shows changes (the
depth rows on the first depth map, the flicker note on a sequence without clean frames).

In 3D each variant's name hangs on a flag above its latest position (``/world/<v>/head``), the
flag's height a step per variant (a fixed share of the ground truth's extent: a line of text as
the 3D view's eye, framed on that path, sees it from above), so variants whose estimates coincide (they all
start at the first ground-truth pose) still have apart labels; the markers of variants without a
pose are stacked the same way above the camera.

Memory and the file. Data reaches the file as it is logged: the recording stream's batcher writes
a chunk at every ``flush_tick`` (rerun's default; flushing after every frame instead makes the file
larger, each chunk carrying its own Arrow schema), so a run stopped half-way leaves a file that
``rerun.chunk.RrdReader(path).stream()`` reads, missing at most the last tick. The file is
streamed **without** rerun's footer: with one, the file sink keeps every chunk's manifest entry in
memory for the whole run, so the sink's memory would grow with the run. ``close()`` (also called
when a run is interrupted) then adds the footer that ``store()`` and ``rerun rrd verify`` need, in
one streaming pass in a child process that also merges the chunks
(:func:`harness.sinks.rrd_compact.compact_in_child`). With ``spawn`` the live viewer's stream keeps
rerun's own footer. A file cut inside a message (a kill during a write) fails to load in rerun 0.41.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass

import numpy as np

from harness.core.results import RunResult
from harness.core.run_types import FrameData, RunContext
from harness.core.sequence import Frame
from harness.core.tracks import TrackFrame
from harness.errors import HarnessError
from harness.sinks.base import Sink
from harness.sinks.frame_stats import FrameStatsConfig, OnlineAlignment, VariantLogState, status_legend, variant_color
from harness.sinks.rerun_blueprint import DEPTH_SERIES, METRIC_SERIES, build_blueprint, entity_name
from harness.sinks.rrd_compact import QUIET_FOOTER_LOG, compact_in_child
from harness.stages.depth_stage import DepthFrame
from harness.stages.odometry_stage import PoseFrame

SUMMARY_COLUMNS = [("ate_rmse", "ATE [m]", 3), ("init_frame", "init", 0), ("n_lost", "lost", 0),
                   ("static_ratio", "static", 3), ("abs_rel", "AbsRel", 3), ("a1", "d<1.25", 3),
                   ("density", "density", 2), ("flicker", "flicker", 2)]
"""The results panel's columns (narrow enough for a third of a 1920-px screen); absent ones drop out."""
COLOR_NAMES = ("orange", "blue", "green", "red", "purple", "brown", "pink", "grey")
"""How :func:`harness.sinks.frame_stats.variant_color` reads to a person (the key in the status panel)."""
NO_FLICKER_TEXT = ("**No flicker plot.** This sequence has no clean (noise-free) frames, and the flicker "
                   "metric compares each variant's frame-to-frame change of error against them: it is "
                   "defined on synthetic data only (`harness.eval.temporal`).")
REAL_EPOCH_NS = 10**17
"""Stamps below this (before 1973) are counted from an arbitrary zero (synthetic data): the
``sensor_time`` timeline then shows durations since the first frame instead of a 1970 date."""


@dataclass
class RerunSinkConfig(FrameStatsConfig):
    """Options of the ``rerun`` sink (``sinks: [{name: rerun, params: {...}}]``)."""

    spawn: bool = False
    """Also open a Rerun viewer and stream to it live (the file is written either way)."""
    point_radius: float = 2.5
    """Feature marker radius in pixels."""
    filename: str = "recording.rrd"
    """File name inside the run folder."""
    trajectory_every: int = 10
    """Log the online-aligned trajectory every Nth frame of a variant (the head every frame). Each
    log holds the whole estimate so far, so logging it every frame makes the file (and the footer
    pass) grow with the square of the frames."""
    trajectory_points: int = 1000
    """At most this many points in a logged trajectory (evenly spaced, the latest always kept); the
    full-resolution aligned path is logged once at the end (``/world/<v>/aligned``)."""

    _POSITIVE = FrameStatsConfig._POSITIVE + ("trajectory_every", "trajectory_points")


def decimate(points: np.ndarray, most: int) -> np.ndarray:
    """At most ``most`` of ``points`` (float32), evenly spaced, the first and the latest always kept."""
    n = len(points)
    if n <= most:
        return np.asarray(points, dtype=np.float32)
    idx = np.unique(np.round(np.linspace(0, n - 1, most)).astype(int))
    return np.asarray(points, dtype=np.float32)[idx]


class RerunSink(Sink):
    name = "rerun"
    Config = RerunSinkConfig

    def __init__(self, config: RerunSinkConfig, ctx: RunContext) -> None:
        super().__init__(config, ctx)
        if "rerun" not in sys.modules and "RUST_LOG" not in os.environ:
            # rerun warns on every footer-less file sink; close() adds the footer, so say nothing
            # (read when rerun loads: a process that imported it earlier still sees the warning)
            os.environ["RUST_LOG"] = QUIET_FOOTER_LOG
        import rerun as rr

        self._rr = rr
        self.path = ctx.out_dir / config.filename
        self._ents = {v: entity_name(v) for v in ctx.variants}
        if len(set(self._ents.values())) != len(self._ents):
            raise HarnessError(f"rerun sink: variant names collide as entity paths: {', '.join(ctx.variants)}")
        seq = ctx.sequence
        self._app_id, self._rec_id = "tidy-harness", f"{ctx.pipeline}/{seq.dataset}/{seq.name}/{ctx.out_dir.name}"
        rec = rr.RecordingStream(self._app_id, recording_id=self._rec_id)
        self._spawn = bool(config.spawn)
        gt = ctx.ground_truth
        self._size = (int(seq.camera.width), int(seq.camera.height))
        self._gt_positions = None if gt is None or len(gt) < 2 else np.asarray(gt.positions)
        extent = 1.0 if self._gt_positions is None else float(np.ptp(self._gt_positions, axis=0).max())
        self._label_step = 0.12 * max(extent, 0.5)  # metres between stacked 3D labels (a text line seen from the eye)
        self._layout = {"depth": False, "flicker": True}  # what the blueprint shows (see _relayout)
        blueprint = self._blueprint()
        try:
            if config.spawn:
                rec.spawn(connect=False)
                rec.set_sinks(rr.FileSink(str(self.path)), rr.GrpcSink(), default_blueprint=blueprint)
            else:
                # no footer while streaming (its per-chunk manifest grows with the run); close() adds it
                rec.save(str(self.path), default_blueprint=blueprint, write_footer=False)
        except Exception as exc:  # noqa: BLE001 - rerun raises plain exceptions
            raise HarnessError(f"{self.path}: cannot start the Rerun recording ({exc})") from None
        self.rec = rec
        self._state = {v: VariantLogState(config.track_history, config.static_px, config.static_min_track_len)
                       for v in ctx.variants}  # fmt: skip
        self._align = {v: OnlineAlignment(config.align_every) for v in ctx.variants}
        self._raw: dict[str, list[np.ndarray]] = {v: [] for v in ctx.variants}
        self._strips = {v: 0 for v in ctx.variants}  # frames with a trajectory to draw, per variant
        self._n = 0
        self._t0_ns: int | None = None
        self._status: dict[str, str] = {v: "not initialised" for v in ctx.variants}
        self._status_text = ""
        self._depth_seen = False
        self._clean_seen: bool | None = None  # whether frames carry clean images (None: no frame yet)
        self._depth_range: list[float] | None = None  # fixed at the first depth map (see _log_depth)
        self._closed = False
        self._log_static()

    def _blueprint_args(self) -> dict:
        """The keyword arguments of :func:`build_blueprint` for the layout shown now."""
        return dict(variants=list(self.ctx.variants), depth=self._layout["depth"], size=self._size,
                    gt_positions=self._gt_positions, flicker=self._layout["flicker"])  # fmt: skip

    def _blueprint(self):
        return build_blueprint(**self._blueprint_args())

    def _relayout(self, **changes: bool) -> None:
        """Send the default blueprint again when what it shows changes (depth rows, the flicker cell)."""
        if all(self._layout[k] == v for k, v in changes.items()):
            return
        self._layout.update(changes)
        self.rec.send_blueprint(self._blueprint(), make_active=True, make_default=True)

    # -- static content -------------------------------------------------------------------------
    def _log_static(self) -> None:
        rr, rec, ctx = self._rr, self.rec, self.ctx
        rec.log("/", rr.AnnotationContext([rr.AnnotationInfo(id=k, label=lbl, color=c) for k, lbl, c in status_legend()]),
                static=True)  # fmt: skip
        rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        gt = ctx.ground_truth
        if gt is not None and len(gt) > 1:
            rec.log("/world/gt", rr.LineStrips3D([gt.positions.astype(np.float32)], colors=[(230, 230, 230)],
                                                 radii=rr.Radius.ui_points(1.5)), static=True)  # fmt: skip
            # one label, at the start of the path, instead of every strip's label at its centre
            rec.log("/world/gt/start", rr.Points3D(gt.positions[:1].astype(np.float32), colors=[(230, 230, 230)],
                                                   radii=rr.Radius.ui_points(5.0), labels=["ground truth (start)"],
                                                   show_labels=True), static=True)  # fmt: skip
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
        if self._t0_ns is None:
            self._t0_ns = int(frame.t_ns)
        if self._t0_ns >= REAL_EPOCH_NS:  # a real epoch (bags, MS2): a date
            rec.set_time("sensor_time", timestamp=np.datetime64(int(frame.t_ns), "ns"))
        else:  # stamps from an arbitrary zero (synthetic): seconds since the first frame
            rec.set_time("sensor_time", duration=(int(frame.t_ns) - self._t0_ns) * 1e-9)
        if frame.gt_pose is not None:
            q = np.asarray(frame.gt_pose.quat_wxyz, dtype=np.float64)
            rec.log("/world/camera", rr.Transform3D(translation=np.asarray(frame.gt_pose.position, dtype=np.float32),
                                                    quaternion=rr.Quaternion(xyzw=[q[1], q[2], q[3], q[0]])))  # fmt: skip
        do_metrics = self._n % cfg.metrics_every == 0
        self._check_clean(per_variant)
        for i, (v, fd) in enumerate(per_variant.items()):
            e = self._ents.get(v, entity_name(v))
            img = np.ascontiguousarray(fd.image8)
            image = rr.Image(img) if cfg.lossless or img.dtype != np.uint8 else rr.Image(img).compress(jpeg_quality=cfg.jpeg_quality)
            rec.log(f"/{e}/image", image)
            tf = fd.output("klt", TrackFrame)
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
            self._log_depth(v, e, i, fd, frame)
        self._log_status(frame)
        self._n += 1

    def _check_clean(self, per_variant: dict[str, FrameData]) -> None:
        """Without clean frames there is no flicker: the flicker cell says so instead of staying empty."""
        clean = any(fd.clean8 is not None for fd in per_variant.values())
        if clean == self._clean_seen or (self._clean_seen and not clean):
            return  # a sequence with clean frames keeps its plot (a frame without one breaks its line)
        self._clean_seen = clean
        if not clean:
            self.rec.log("/metrics/flicker_note", self._rr.TextDocument(NO_FLICKER_TEXT, media_type="text/markdown"),
                         static=True)  # fmt: skip
        self._relayout(flicker=clean)

    def _log_status(self, frame: Frame) -> None:
        """The status panel: each variant's state, its colour in the plots and 3D, the feature
        classes' colours; logged again only when something changed."""
        lines = ["| variant | colour | state |", "|---|---|---|"]
        for i, v in enumerate(self.ctx.variants):
            lines.append(f"| {v} | {COLOR_NAMES[i % len(COLOR_NAMES)]} | {self._status[v]} |")
        legend = ", ".join(f"{['green', 'red', 'purple'][k]} = {lbl}" for k, (_id, lbl, _c) in enumerate(status_legend()))
        lines += ["", f"The colours are the variants' lines in the plots and paths in 3D (the plots have no legend). "
                  f"Feature points: {legend}. Lines: the last positions of each live track."]
        text = "\n".join(lines)
        if text != self._status_text:
            self._status_text = text
            self.rec.log("/status", self._rr.TextDocument(text, media_type="text/markdown"))

    def _log_depth(self, v: str, e: str, i: int, fd: FrameData, frame: Frame) -> None:
        """Depth maps with one colour map and one range for every variant and the ground truth, and
        beside them each variant's relative error ``|pred - gt| / gt`` (0 black .. 0.5 and above white-yellow)."""
        dep = fd.output("depth", DepthFrame)
        if not self.config.log_depth or dep is None:
            return
        depth, m = dep.depth, dep.metrics
        rr = self._rr
        if not self._depth_seen:  # the layout gains rows of depth views
            self._depth_seen = True
            self._relayout(depth=True)
            for k, name in enumerate(self.ctx.variants):
                self.rec.log(f"/metrics/{DEPTH_SERIES[0]}/{self._ents[name]}",
                             rr.SeriesLines(colors=[variant_color(k)], names=[name]), static=True)  # fmt: skip
        if m is not None and np.isfinite(m.abs_rel):
            self.rec.log(f"/metrics/{DEPTH_SERIES[0]}/{e}", rr.Scalars(float(m.abs_rel)))
        if self._n % self.config.depth_every:
            return
        pred = np.nan_to_num(np.asarray(depth, dtype=np.float64))
        gt = None if frame.gt_depth is None else np.nan_to_num(np.asarray(frame.gt_depth, dtype=np.float64))
        if self._depth_range is None:  # fixed once, shared by every view and frame
            cap = dep.max_depth
            ref = gt if gt is not None and (gt > 0).any() else pred
            top = float(cap) if cap and np.isfinite(cap) else 1.1 * float(np.percentile(ref[ref > 0], 99)) if (ref > 0).any() else 10.0
            self._depth_range = [0.0, 1000.0 * top]  # in the image's units (mm)

        def mm(d: np.ndarray) -> np.ndarray:
            return np.clip(d * 1000.0, 0, 65535).astype(np.uint16)

        self.rec.log(f"/{e}/depth", rr.DepthImage(mm(pred), meter=1000.0, colormap="Turbo", depth_range=self._depth_range))
        if gt is None or gt.shape != pred.shape:
            return
        if i == 0:
            self.rec.log("/depth_gt", rr.DepthImage(mm(gt), meter=1000.0, colormap="Turbo", depth_range=self._depth_range))
        import cv2

        valid = (gt > 0) & (pred > 0)
        err = np.zeros_like(gt)
        err[valid] = np.abs(pred[valid] - gt[valid]) / gt[valid]
        u8 = np.clip(err / 0.5 * 255.0, 0, 255).astype(np.uint8)
        rgb = cv2.applyColorMap(u8, cv2.COLORMAP_INFERNO)[..., ::-1].copy()
        rgb[~valid] = 0
        self.rec.log(f"/{e}/depth_error", rr.Image(rgb))

    def _log_estimate(self, v: str, e: str, i: int, fd: FrameData, frame: Frame) -> None:
        pose = fd.output("odometry", PoseFrame)
        rr = self._rr
        if pose is None:  # no odometry stage in this pipeline (depth)
            self._status[v] = "no odometry in this pipeline"
            return
        T = pose.T_world_cam
        if T is None:  # no pose this frame: say so in the status panel and at the camera in 3D
            self._status[v] = "lost" if self._status[v].startswith("tracking") or self._status[v] == "lost" else "not initialised"
            if frame.gt_pose is not None:  # stacked above the camera, one step per variant, so labels do not overlap
                lift = np.array([0.0, 0.0, (i + 1) * self._label_step])
                self.rec.log(f"/world/{e}/state", rr.Points3D([(np.asarray(frame.gt_pose.position) + lift).astype(np.float32)],
                                                              colors=[variant_color(i)], radii=rr.Radius.ui_points(4.0),
                                                              labels=[f"{v}: {self._status[v]}"], show_labels=True))  # fmt: skip
            return
        if not self._status[v].startswith("tracking"):
            self._status[v] = f"tracking (since frame {frame.index})"
            self.rec.log(f"/world/{e}/state", rr.Clear(recursive=False))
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
            self._strips[v] += 1
            if (self._strips[v] - 1) % self.config.trajectory_every == 0:  # the first, then every Nth
                self.rec.log(f"/world/{e}/trajectory", rr.LineStrips3D([decimate(pts, self.config.trajectory_points)],
                                                                       colors=[variant_color(i)],
                                                                       radii=rr.Radius.ui_points(1.5)))  # fmt: skip
            head = pts[-1].astype(np.float32)
            flag = head + np.array([0.0, 0.0, (i + 1) * self._label_step], np.float32)
            # the point at the estimate, the name on a flag one label height per variant above it:
            # estimates that coincide (all start at the first ground-truth pose) keep apart labels
            self.rec.log(f"/world/{e}/head", rr.Points3D(head[None], colors=[variant_color(i)], radii=rr.Radius.ui_points(4.0)))
            self.rec.log(f"/world/{e}/head/pole", rr.LineStrips3D([np.stack([head, flag])], colors=[variant_color(i)],
                                                                  radii=rr.Radius.ui_points(0.75)))  # fmt: skip
            self.rec.log(f"/world/{e}/head/label", rr.Points3D(flag[None], colors=[variant_color(i)],
                                                               radii=rr.Radius.ui_points(2.0), labels=[v], show_labels=True))  # fmt: skip

    # -- end ------------------------------------------------------------------------------------
    def close(self, result: RunResult | None = None) -> None:
        if self._closed:
            return
        self._closed = True
        rr = self._rr
        try:
            if result is not None:
                from harness.core.run_table import format_table
                from harness.sinks.report import aligned_paths, has_metrics

                if has_metrics(result):  # the run's key columns (median ATE, the trials' band, the verdicts), monospaced
                    table = format_table(result, columns=SUMMARY_COLUMNS)
                    self.rec.log("/summary", rr.TextDocument("```\n" + table + "\n```\nAll columns: the run's "
                                                             "metrics.json (and the table harness prints).", media_type="text/markdown"),
                                 static=True)  # fmt: skip

                paths = aligned_paths(result, self.ctx.variants)
                for i, v in enumerate(self.ctx.variants):
                    pts = paths.get(v)
                    if pts is None:
                        continue
                    self.rec.log(f"/world/{self._ents[v]}/aligned",
                                 rr.LineStrips3D([np.asarray(pts, dtype=np.float32)], colors=[variant_color(i)],
                                                 radii=rr.Radius.ui_points(2.5)), static=True)  # fmt: skip
        finally:
            try:
                self.rec.flush(timeout_sec=10.0 if self.config.spawn else 1e38)
            except RuntimeError as exc:  # a live viewer that went away; the file sink is complete anyway
                import warnings

                warnings.warn(f"rerun sink: live viewer not reachable at the end ({str(exc).splitlines()[0]})", stacklevel=2)
            self.rec.disconnect()  # closes the file (with spawn: writes rerun's footer)
            if not self._spawn:
                problem = compact_in_child(self.path, self._blueprint_args(), self._app_id, self._rec_id)
                if problem:  # the streamed file stays, readable by stream()
                    import warnings

                    warnings.warn(f"rerun sink: {self.path}: could not add the footer ({problem}); "
                                  "the file streams but store() and `rerun rrd verify` need the footer", stacklevel=2)  # fmt: skip
