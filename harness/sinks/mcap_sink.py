"""The ``mcap`` sink: ``recording.mcap`` in the run folder with Foxglove protobuf schemas.

Topics (``<v>`` is a variant name; schemas from ``foxglove_schemas_protobuf``)::

    /<v>/image         foxglove.CompressedImage (JPEG, default) or foxglove.RawImage (mono8,
                       ``lossless``): the variant's 8-bit frame ("none": the noisy input)
    /<v>/features      foxglove.ImageAnnotations: one POINTS annotation per feature status
                       (green persistent, red new, purple outlier, as the paper's Fig. 7) and one
                       LINE_LIST of the recent track segments
    /<v>/depth         foxglove.RawImage 16UC1 (millimetres, 0 = invalid) when a ``depth``
                       stage ran (``fd.outputs["depth"].depth``); its AbsRel joins /metrics
    /<v>/calibration   foxglove.CameraCalibration of the sequence's camera (frame ``camera``)
    /<v>/pose          foxglove.PoseInFrame in ``world``: the estimate, Sim(3)-aligned online to
                       the ground truth known so far (raw estimate in frame ``<v>_odom`` when
                       there is no ground truth); absent until the estimate has initialised
    /<v>/path_aligned  foxglove.PosesInFrame, once at the end: the whole estimate aligned to the
                       whole ground truth by the transform of its ATE (Sim(3) when it has none;
                       :func:`harness.sinks.report.aligned_paths`)
    /gt/pose           foxglove.PoseInFrame in ``world``: the ground-truth camera pose
    /gt/path           foxglove.PosesInFrame, once with the first frame: the whole ground truth
    /tf                foxglove.FrameTransform ``world -> camera`` (ground truth) and
                       ``world -> <v>/camera`` (aligned estimate)
    /metrics           JSON (jsonschema): per frame and variant features, persistent, new,
                       outliers, static_ratio, we, wdsi, flicker (null without clean frames and
                       on the first frame), denoise_ms

Every message's ``log_time`` and ``publish_time`` is the frame's sensor stamp ``t_ns`` and
nothing depends on the wall clock, so two runs with the same input give byte-identical files
(denoiser latency is the one measured number: ``log_timing: false`` leaves it out).

A crash must not lose the recording: the writer closes a chunk after every message by default
(``chunk_size: 1``, at the price of a chunk index per message) and the file is flushed after
every frame, so a run stopped half-way leaves every completed frame on disk, readable with
mcap's streaming reader (:func:`read_messages`). ``close()`` writes the summary and index.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from harness.core.results import RunResult
from harness.core.sequence import Frame
from harness.errors import HarnessError
from harness.sinks.frame_stats import FrameStatsConfig, STATUS_COLORS, OnlineAlignment, VariantLogState
from harness.core.run_types import FrameData, RunContext
from harness.sinks.base import Sink
from harness.core.tracks import NEW, OUTLIER, PERSISTENT, TrackFrame
from harness.stages.depth_stage import DepthFrame
from harness.stages.odometry_stage import PoseFrame

COMPRESSIONS = ("zstd", "lz4", "none")

METRICS_SCHEMA = {
    "title": "tidy-harness per-frame metrics",
    "type": "object",
    "properties": {
        "frame": {"type": "integer"},
        "t_ns": {"type": "integer"},
        "variants": {
            "type": "object",
            "additionalProperties": {
                "type": "object",
                "properties": {
                    k: {"type": ["number", "null"]}
                    for k in ("features", "persistent", "new", "outliers", "static_ratio", "we", "wdsi", "flicker",
                              "denoise_ms", "abs_rel")
                },
            },
        },
    },
}


SUMMARY_SCHEMA = {
    "title": "tidy-harness run summary: per variant, the median ATE over trials and the trials' band",
    "type": "object",
    "properties": {
        "gt_length_m": {"type": ["number", "null"]},
        "table": {"type": "string"},
        "variants": {"type": "object", "additionalProperties": {"type": "object", "properties": {
            "ate_rmse": {"type": ["number", "null"]}, "ate_lo": {"type": ["number", "null"]},
            "ate_hi": {"type": ["number", "null"]}, "ate_band": {"type": "string"},
            "ate_alignment": {"type": "string"}, "ate_unaligned_rmse": {"type": ["number", "null"]},
            "ate_se3_rmse": {"type": ["number", "null"]}, "gt_gravity_tilt_deg": {"type": ["number", "null"]},
            "rpe_t_rel_pct": {"type": ["number", "null"]}, "rpe_r_rel_deg_per_m": {"type": ["number", "null"]},
            "success_rate": {"type": ["number", "null"]},
            "ate_trials": {"type": "array", "items": {"type": ["number", "null"]}},
            "failed": {"type": "boolean"},
        }}},
        "comparisons": {"type": "array", "items": {"type": "object", "properties": {
            "a": {"type": "string"}, "b": {"type": "string"}, "p": {"type": "number"},
            "p_holm": {"type": ["number", "null"]}, "ratio": {"type": ["number", "null"]},
            "ratio_lo": {"type": ["number", "null"]}, "ratio_hi": {"type": ["number", "null"]},
            "verdict": {"type": "string"},
        }}},
    },
}


@dataclass
class McapSinkConfig(FrameStatsConfig):
    """Options of the ``mcap`` sink (``sinks: [{name: mcap, params: {...}}]``)."""

    compression: str = "zstd"
    """Chunk compression: zstd, lz4 or none."""
    chunk_size: int = 1
    """A chunk closes once it holds more than this many bytes; 1 closes one after every message,
    so a crash loses nothing already flushed."""
    log_timing: bool = True
    """Include the measured denoiser latency in /metrics (off: byte-reproducible files)."""
    point_size: float = 5.0
    """Feature marker diameter in px."""
    filename: str = "recording.mcap"
    """File name inside the run folder."""

    _POSITIVE = FrameStatsConfig._POSITIVE + ("chunk_size",)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.compression not in COMPRESSIONS:
            raise ValueError(f"compression must be one of {', '.join(COMPRESSIONS)}, got {self.compression!r}")


def topic_name(name: str) -> str:
    """A variant name as one topic level."""
    return re.sub(r"[^A-Za-z0-9_\-]", "_", str(name)) or "_"


class _Topics:
    """Channels of one MCAP writer: protobuf schemas registered on first use, plus JSON channels."""

    def __init__(self, writer) -> None:
        self.w = writer
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, tuple[int, str]] = {}

    def _proto_channel(self, topic: str, msg) -> int:
        full = type(msg).DESCRIPTOR.full_name
        ch = self._channels.get(topic)
        if ch is not None:
            if ch[1] != full:
                raise HarnessError(f"mcap sink: topic {topic} has type {ch[1]}, cannot write {full}")
            return ch[0]
        sid = self._schemas.get(full)
        if sid is None:
            from mcap_protobuf.schema import register_schema

            sid = self._schemas[full] = register_schema(self.w, type(msg))
        cid = self.w.register_channel(topic=topic, message_encoding="protobuf", schema_id=sid)
        self._channels[topic] = (cid, full)
        return cid

    def json_channel(self, topic: str, schema: dict) -> None:
        sid = self.w.register_schema(name=topic.strip("/") or "json", encoding="jsonschema",
                                     data=json.dumps(schema, sort_keys=True).encode())  # fmt: skip
        cid = self.w.register_channel(topic=topic, message_encoding="json", schema_id=sid)
        self._channels[topic] = (cid, "json")

    def write(self, topic: str, msg, t_ns: int, seq: int = 0) -> None:
        cid = self._proto_channel(topic, msg)
        self.w.add_message(channel_id=cid, log_time=t_ns, publish_time=t_ns, data=msg.SerializeToString(), sequence=seq)

    def write_json(self, topic: str, obj: dict, t_ns: int, seq: int = 0) -> None:
        cid = self._channels[topic][0]
        data = json.dumps(obj, sort_keys=True, allow_nan=False).encode()
        self.w.add_message(channel_id=cid, log_time=t_ns, publish_time=t_ns, data=data, sequence=seq)


def _stamp(t_ns: int):
    from google.protobuf.timestamp_pb2 import Timestamp

    ts = Timestamp()
    ts.FromNanoseconds(int(t_ns))
    return ts


def _color(rgb: tuple[int, int, int], a: float = 1.0):
    from foxglove_schemas_protobuf.Color_pb2 import Color

    return Color(r=rgb[0] / 255.0, g=rgb[1] / 255.0, b=rgb[2] / 255.0, a=a)


def _pose_msg(position: np.ndarray, quat_wxyz: np.ndarray):
    from foxglove_schemas_protobuf.Pose_pb2 import Pose as PbPose
    from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
    from foxglove_schemas_protobuf.Vector3_pb2 import Vector3

    p = [float(x) for x in position]
    w, x, y, z = (float(c) for c in quat_wxyz)
    return PbPose(position=Vector3(x=p[0], y=p[1], z=p[2]), orientation=Quaternion(x=x, y=y, z=z, w=w))


def _quat_wxyz(R: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return np.array([w, x, y, z])


class McapSink(Sink):
    name = "mcap"
    Config = McapSinkConfig

    def __init__(self, config: McapSinkConfig, ctx: RunContext) -> None:
        super().__init__(config, ctx)
        from mcap.writer import CompressionType, Writer

        self.path = Path(ctx.out_dir) / config.filename
        self._topics_of = {v: topic_name(v) for v in ctx.variants}
        if len(set(self._topics_of.values())) != len(self._topics_of) or "gt" in self._topics_of.values():
            raise HarnessError(f"mcap sink: variant names collide as topics: {', '.join(ctx.variants)}")
        try:
            self._f = open(self.path, "wb")
        except OSError as exc:
            raise HarnessError(f"{self.path}: cannot create the MCAP file ({exc.strerror or exc})") from None
        comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}[config.compression]
        self._w = Writer(self._f, chunk_size=int(config.chunk_size), compression=comp)
        self._w.start(profile="", library="tidy-harness")
        self._t = _Topics(self._w)
        self._t.json_channel("/metrics", METRICS_SCHEMA)
        seq = ctx.sequence
        self._w.add_metadata("run", {"pipeline": ctx.pipeline, "dataset": str(seq.dataset), "sequence": str(seq.name),
                                     "variants": ",".join(ctx.variants)})  # fmt: skip
        self._state = {v: VariantLogState(config.track_history, config.static_px, config.static_min_track_len)
                       for v in ctx.variants}  # fmt: skip
        self._align = {v: OnlineAlignment(config.align_every) for v in ctx.variants}
        self._n = 0
        self._last_t: int | None = None
        self._closed = False
        self._calib = self._calibration()

    def _calibration(self):
        from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration

        cam = self.ctx.sequence.camera
        K = np.asarray(cam.K, dtype=np.float64)
        P = np.zeros((3, 4))
        P[:, :3] = K
        d = [float(x) for x in np.asarray(cam.dist).reshape(-1)]
        model = "plumb_bob" if len(d) == 5 else "rational_polynomial"
        return CameraCalibration(frame_id="camera", width=int(cam.width), height=int(cam.height), distortion_model=model,
                                 D=d, K=K.reshape(-1).tolist(), R=np.eye(3).reshape(-1).tolist(),
                                 P=P.reshape(-1).tolist())  # fmt: skip

    # -- per frame ------------------------------------------------------------------------------
    def observe(self, frame: Frame, per_variant: dict[str, FrameData]) -> None:
        cfg, t = self.config, int(frame.t_ns)
        if self._n == 0:
            self._write_gt_path(t)
        self._last_t = t
        seq = int(frame.index)
        if frame.gt_pose is not None:
            self._write_pose("/gt/pose", "world", frame.gt_pose.position, frame.gt_pose.quat_wxyz, t, seq)
            self._write_tf("world", "camera", frame.gt_pose.position, frame.gt_pose.quat_wxyz, t, seq)
        do_metrics = self._n % cfg.metrics_every == 0
        metrics: dict[str, Any] = {}
        for v, fd in per_variant.items():
            tv = self._topics_of.get(v, topic_name(v))
            self._write_image(f"/{tv}/image", fd.image8, t, seq)
            self._calib.timestamp.CopyFrom(_stamp(t))
            self._t.write(f"/{tv}/calibration", self._calib, t, seq)
            tf = fd.output("klt", TrackFrame)
            st = self._state[v].update(tf, fd, do_metrics, cfg.wavelet_levels)
            if tf is not None:
                self._write_features(f"/{tv}/features", tf, self._state[v].strips(), t, seq)
            self._write_estimate(v, tv, fd, frame, t, seq)
            metrics[v] = st.as_dict(timing=cfg.log_timing)
            self._write_depth(f"/{tv}/depth", fd, metrics[v], t, seq)
        self._t.write_json("/metrics", {"frame": seq, "t_ns": t, "variants": metrics}, t, seq)
        self._n += 1
        self._f.flush()

    def _write_gt_path(self, t: int) -> None:
        gt = self.ctx.ground_truth
        if gt is None or len(gt) == 0:
            return
        from foxglove_schemas_protobuf.PosesInFrame_pb2 import PosesInFrame

        msg = PosesInFrame(timestamp=_stamp(t), frame_id="world",
                           poses=[_pose_msg(p, q) for p, q in zip(gt.positions, gt.quats_wxyz)])  # fmt: skip
        self._t.write("/gt/path", msg, t)

    def _write_image(self, topic: str, img: np.ndarray, t: int, seq: int) -> None:
        img = np.ascontiguousarray(img)
        if img.ndim != 2 or img.dtype != np.uint8:
            raise HarnessError(f"mcap sink: {topic} expects an [H, W] uint8 image, got {img.dtype} {img.shape}")
        if self.config.lossless:
            from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

            msg = RawImage(timestamp=_stamp(t), frame_id="camera", width=img.shape[1], height=img.shape[0],
                           encoding="mono8", step=img.shape[1], data=img.tobytes())  # fmt: skip
        else:
            import cv2
            from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage

            ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, int(self.config.jpeg_quality)])
            if not ok:
                raise HarnessError(f"mcap sink: JPEG encoding failed for {topic}")
            msg = CompressedImage(timestamp=_stamp(t), frame_id="camera", data=buf.tobytes(), format="jpeg")
        self._t.write(topic, msg, t, seq)

    def _write_depth(self, topic: str, fd: FrameData, metrics: dict, t: int, seq: int) -> None:
        dep = fd.output("depth", DepthFrame)
        if not self.config.log_depth or dep is None:
            return
        depth, m = dep.depth, dep.metrics
        if m is not None and np.isfinite(m.abs_rel):
            metrics["abs_rel"] = float(m.abs_rel)
        if self._n % self.config.depth_every:
            return
        from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

        mm = np.clip(np.nan_to_num(np.asarray(depth, dtype=np.float64)) * 1000.0, 0, 65535).astype("<u2")
        msg = RawImage(timestamp=_stamp(t), frame_id="camera", width=mm.shape[1], height=mm.shape[0], encoding="16UC1",
                       step=2 * mm.shape[1], data=mm.tobytes())  # fmt: skip
        self._t.write(topic, msg, t, seq)

    def _write_features(self, topic: str, tf: TrackFrame, strips: list[np.ndarray], t: int, seq: int) -> None:
        from foxglove_schemas_protobuf.ImageAnnotations_pb2 import ImageAnnotations
        from foxglove_schemas_protobuf.PointsAnnotation_pb2 import PointsAnnotation

        ts = _stamp(t)
        pts = np.asarray(tf.pts, dtype=np.float64)
        status = np.asarray(tf.status)
        msg = ImageAnnotations()
        # repeated-field add() with plain floats: faster than building Point2 lists
        for k in (PERSISTENT, NEW, OUTLIER):
            c = _color(STATUS_COLORS[k])
            ann = msg.points.add(timestamp=ts, type=PointsAnnotation.Type.POINTS, outline_color=c, fill_color=c,
                                 thickness=float(self.config.point_size))  # fmt: skip
            for x, y in pts[status == k].tolist():
                ann.points.add(x=x, y=y)
        # LINE_LIST: consecutive pairs of points are segments
        ann = msg.points.add(timestamp=ts, type=PointsAnnotation.Type.LINE_LIST,
                             outline_color=_color(STATUS_COLORS[PERSISTENT], 0.7), thickness=1.0)  # fmt: skip
        add = ann.points.add
        for s in strips:
            q = s.tolist()
            for a, b in zip(q[:-1], q[1:]):
                add(x=a[0], y=a[1])
                add(x=b[0], y=b[1])
        self._t.write(topic, msg, t, seq)

    def _write_pose(self, topic: str, frame_id: str, position, quat_wxyz, t: int, seq: int) -> None:
        from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame

        self._t.write(topic, PoseInFrame(timestamp=_stamp(t), frame_id=frame_id, pose=_pose_msg(position, quat_wxyz)), t, seq)

    def _write_tf(self, parent: str, child: str, position, quat_wxyz, t: int, seq: int) -> None:
        from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform

        pm = _pose_msg(position, quat_wxyz)
        msg = FrameTransform(timestamp=_stamp(t), parent_frame_id=parent, child_frame_id=child,
                             translation=pm.position, rotation=pm.orientation)  # fmt: skip
        self._t.write("/tf", msg, t, seq)

    def _write_estimate(self, v: str, tv: str, fd: FrameData, frame: Frame, t: int, seq: int) -> None:
        pose = fd.output("odometry", PoseFrame)
        if pose is None or pose.T_world_cam is None:
            return
        T = np.asarray(pose.T_world_cam, dtype=np.float64)
        if self.ctx.ground_truth is None:
            self._write_pose(f"/{tv}/pose", f"{tv}_odom", T[:3, 3], _quat_wxyz(T[:3, :3]), t, seq)
            return
        if frame.gt_pose is None:  # no ground truth at this instant: nothing to pair it with
            return
        al = self._align[v]
        al.add(T[:3, 3], frame.gt_pose.position)
        sRt = al.transform()
        if sRt is None:
            return
        s, R, tr = sRt
        p = s * R @ T[:3, 3] + tr
        q = _quat_wxyz(R @ T[:3, :3])
        self._write_pose(f"/{tv}/pose", "world", p, q, t, seq)
        self._write_tf("world", f"{tv}/camera", p, q, t, seq)

    # -- end ------------------------------------------------------------------------------------
    def close(self, result: RunResult | None = None) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            if result is not None and result.ground_truth is not None and self._last_t is not None:
                self._write_aligned_paths(result)
            from harness.sinks.report import has_metrics

            if result is not None and has_metrics(result):
                self._write_summary(result)
            self._w.finish()
        finally:
            self._f.close()

    def _write_summary(self, result: RunResult) -> None:
        """``/summary``: per variant the headline metrics, the trials' ATE band, and the comparisons' verdicts."""
        from harness.sinks.report import run_summary

        self._t.json_channel("/summary", SUMMARY_SCHEMA)
        t = int(self._last_t) if self._last_t is not None else 0
        self._t.write_json("/summary", run_summary(result, timing=self.config.log_timing), t)

    def _write_aligned_paths(self, result: RunResult) -> None:
        from foxglove_schemas_protobuf.PosesInFrame_pb2 import PosesInFrame

        from harness.sinks.report import aligned_paths

        t = int(self._last_t)
        for v, pts in aligned_paths(result, self.ctx.variants).items():
            ident = np.array([1.0, 0.0, 0.0, 0.0])
            msg = PosesInFrame(timestamp=_stamp(t), frame_id="world", poses=[_pose_msg(p, ident) for p in pts])
            self._t.write(f"/{self._topics_of[v]}/path_aligned", msg, t)


# ------------------------------------------------------------------------------------ reading back
def json_decoder_factory():
    """A decoder factory for ``message_encoding: json`` channels (mcap ships none)."""
    from mcap.decoder import DecoderFactory

    class JsonDecoderFactory(DecoderFactory):
        def decoder_for(self, message_encoding, schema):
            return json.loads if message_encoding == "json" else None

    return JsonDecoderFactory()


def read_messages(path: str | Path, tolerate_truncation: bool = True) -> Iterator[tuple[str, str, int, Any]]:
    """Yield ``(topic, schema name, log_time ns, decoded message)`` in file order.

    Reads with mcap's streaming (non-seeking) reader, so it needs no summary and works on a file
    whose writer died mid-run; with ``tolerate_truncation`` a record cut off at the end ends the
    iteration instead of raising :class:`HarnessError`.
    """
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader
    from mcap_protobuf.decoder import DecoderFactory

    with open(path, "rb") as f:
        reader = NonSeekingReader(f, decoder_factories=[DecoderFactory(), json_decoder_factory()])
        it = reader.iter_decoded_messages(log_time_order=False)
        while True:
            try:
                schema, channel, message, decoded = next(it)
            except StopIteration:
                return
            except (McapError, EOFError, ValueError) as exc:
                if tolerate_truncation:
                    return
                raise HarnessError(f"{path}: unreadable MCAP ({exc})") from None
            yield channel.topic, (schema.name if schema is not None else ""), int(message.log_time), decoded
