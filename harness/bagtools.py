"""Bag-to-bag denoising (``harness denoise-bag``): a copy of a ROS bag with a denoised image topic.

:func:`denoise_bag` streams a ROS1 ``.bag`` file or a ROS2 bag folder (sqlite3 or mcap storage)
message by message:

* every message of every other topic is copied **unchanged**: the serialized bytes as read
  (no re-serialisation) under a connection with the same topic, type, message definition and
  hash (ROS1: md5, caller id, latching; ROS2: RIHS01, serialization format, offered QoS), with the
  same bag timestamp;
* each message of the image topic (``sensor_msgs/Image``, mono8/mono16/8UC1/16UC1) is decoded
  with :func:`harness.datasets.rosbag.decode_image`, tone-mapped when 16-bit, denoised, and
  written as a ``mono8`` image with the **original header** (stamp, frame id, ROS1 seq) at the
  original bag time: on a new topic (default ``<topic>_denoised``), or in place of the original
  (``replace=True``).

**Tone mapping of 16-bit input** is temporally stable, exactly as in the harness runner: a
:class:`harness.tonemapping.StreamToneMapper` with the ``tonemap`` section of a pipeline
(``pipeline="tio"`` by default: one range for the whole bag from the first frame's 0.5/99.5
percentiles, widened by 5 %), so ``harness run tio`` on the output topic (variant ``none``) sees
bit-for-bit the frames its ``tidy`` variant feeds the tracker when run on the input bag.
8-bit input is passed to the denoiser unchanged.

**Atomic output**: the bag is written under a temporary name in OUT's folder
(``.<name>.part<pid>/<name>``) and renamed to OUT only when complete; on any failure (a broken
frame, Ctrl-C) the temporary folder is removed, so OUT never exists half-written, and IN is only
ever opened for reading. An existing OUT is an error unless ``force=True``. For ROS1 bags the
OdomBeyondVision calibration texts beside IN (``<stem>_thermal.txt``, ``<stem>_imu_cam.txt``) are
copied beside OUT under OUT's stem, so the OBV reader finds them.

Container settings are kept: ROS1 chunk compression (none/lz4/bz2, from the first chunk) and
ROS2 storage plugin (sqlite3/mcap) and zstd compression mode.

Example:
    >>> res = denoise_bag("in.bag", "out.bag", "/flir_boson/image_raw", model="lite2")  # doctest: +SKIP
    >>> print(res.summary())                                                          # doctest: +SKIP
"""

from __future__ import annotations

import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from harness.errors import HarnessError
from tidy.fileio import atomic_write

IMAGE_TYPE = "sensor_msgs/msg/Image"
DenoiseFn = Callable[[np.ndarray], np.ndarray]


@dataclass
class DenoiseBagResult:
    """What :func:`denoise_bag` wrote."""

    src: Path
    dst: Path
    topic: str
    out_topic: str
    replaced: bool
    frames: int
    """Image messages denoised."""
    copied: int
    """Messages copied unchanged (all topics but the replaced image topic)."""
    counts: dict[str, int] = field(default_factory=dict)
    """Messages per topic in OUT."""
    wall_s: float = 0.0
    denoise_s: float = 0.0
    tonemap: str = ""

    @property
    def fps(self) -> float:
        """Frames per second end to end (read, decode, tone map, denoise, write)."""
        return self.frames / self.wall_s if self.wall_s > 0 else float("nan")

    def summary(self) -> str:
        how = "replaced" if self.replaced else f"added as {self.out_topic}"
        return (f"{self.dst}: {self.frames} frames of {self.topic} denoised ({how}), {self.copied} other messages "
                f"copied, {len(self.counts)} topics; {self.wall_s:.1f} s, {self.fps:.1f} frames/s "
                f"(denoiser {1e3 * self.denoise_s / max(self.frames, 1):.1f} ms/frame)")


def bag_kind(path: Path) -> str:
    """``"ros1"`` for a ``.bag`` file, ``"ros2"`` for a folder with ``metadata.yaml``."""
    if path.is_file() and path.suffix == ".bag":
        return "ros1"
    if path.is_dir() and (path / "metadata.yaml").is_file():
        return "ros2"
    if not path.exists():
        raise HarnessError(f"{path}: bag not found")
    raise HarnessError(f"{path}: not a ROS1 .bag file or a ROS2 bag folder (with metadata.yaml)")


def default_out_topic(topic: str) -> str:
    return topic.rstrip("/") + "_denoised"


def _open_reader(path: Path, kind: str):
    if kind == "ros1":
        from rosbags.rosbag1 import Reader
    else:
        from rosbags.rosbag2 import Reader
    try:
        reader = Reader(path)
        reader.open()
    except Exception as exc:  # rosbags raises several unrelated types for broken files
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise HarnessError(f"{path}: cannot open bag (truncated or corrupt?): {first}") from None
    return reader


def _ros1_compression(reader) -> str:
    """Chunk compression of a ROS1 bag's first chunk: none, lz4 or bz2 (none when unknown)."""
    try:
        from rosbags.rosbag1.reader import decompressors

        names = {id(v): k for k, v in decompressors.items()}
        chunk = next(iter(reader.chunks.values()))
        return names.get(id(chunk.decompressor), "none")
    except Exception:  # noqa: BLE001 - internals of rosbags: fall back to no compression
        return "none"


def _ros2_storage(path: Path) -> tuple[str, str | None, str | None]:
    """``(storage_identifier, compression_mode, compression_format)`` from ``metadata.yaml``."""
    import yaml

    try:
        meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    except Exception as exc:  # noqa: BLE001
        raise HarnessError(f"{path}/metadata.yaml: cannot read ({exc})") from None
    mode = str(meta.get("compression_mode") or "").lower() or None
    return str(meta.get("storage_identifier", "sqlite3")), (None if mode in (None, "none") else mode), \
        (meta.get("compression_format") or None)


class _Output:
    """The writer side: ROS1 or ROS2, connections mirrored from the reader."""

    def __init__(self, kind: str, path: Path, reader, src: Path):
        self.kind = kind
        self.path = path
        if kind == "ros1":
            from rosbags.rosbag1 import Writer

            self.writer = Writer(path)
            comp = _ros1_compression(reader)
            if comp in ("lz4", "bz2"):
                self.writer.set_compression(getattr(Writer.CompressionFormat, comp.upper()))
        else:
            from rosbags.rosbag2 import StoragePlugin, Writer

            storage, mode, fmt = _ros2_storage(src)
            plugin = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}.get(storage)
            if plugin is None:
                raise HarnessError(f"{src}: storage {storage!r} not supported; valid: sqlite3, mcap")
            self.writer = Writer(path, version=9, storage_plugin=plugin)
            if mode and fmt:
                self.writer.set_compression(getattr(Writer.CompressionMode, mode.upper()),
                                            getattr(Writer.CompressionFormat, str(fmt).upper()))
        self.writer.open()
        self._conns: dict[tuple, Any] = {}

    def connection_like(self, conn, topic: str | None = None):
        """A writer connection mirroring reader connection ``conn`` (optionally under another topic)."""
        from harness.datasets.rosbag import typestore_for

        topic = topic or conn.topic
        msgdef = conn.msgdef.data if conn.msgdef is not None else None
        if self.kind == "ros1":
            key = (topic, conn.msgtype, msgdef, conn.digest, conn.ext.callerid, conn.ext.latching)
            if key not in self._conns:
                kw: dict[str, Any] = dict(callerid=conn.ext.callerid, latching=conn.ext.latching)
                if msgdef and conn.digest:
                    kw.update(msgdef=msgdef, md5sum=conn.digest)
                else:
                    kw.update(typestore=typestore_for(False))
                self._conns[key] = self._add(topic, conn.msgtype, kw)
        else:
            qos = tuple(conn.ext.offered_qos_profiles or ())
            key = (topic, conn.msgtype, msgdef, conn.digest, conn.ext.serialization_format, repr(qos))
            if key not in self._conns:
                kw = dict(serialization_format=conn.ext.serialization_format, offered_qos_profiles=list(qos))
                if msgdef and conn.digest:
                    kw.update(msgdef=msgdef, rihs01=conn.digest)
                else:
                    kw.update(typestore=typestore_for(True))
                self._conns[key] = self._add(topic, conn.msgtype, kw)
        return self._conns[key]

    def _add(self, topic: str, msgtype: str, kw: dict[str, Any]):
        try:
            return self.writer.add_connection(topic, msgtype, **kw)
        except Exception as exc:  # noqa: BLE001 - unknown type without a definition, duplicate topic
            raise HarnessError(f"{self.path}: cannot add topic {topic} ({msgtype}): {exc}") from None

    def write(self, wconn, t: int, data) -> None:
        self.writer.write(wconn, t, data)

    def close(self) -> None:
        self.writer.close()


def _make_denoiser(model: str | None, backend: str) -> DenoiseFn:
    """A TIDY model built exactly as the pipelines' ``tidy`` variant builds it (same frames, bit for bit)."""
    from tidy.errors import TidyError

    try:
        from tidy.denoiser import Denoiser

        return Denoiser.from_pretrained(model, backend=backend, device="cpu")
    except TidyError as exc:
        raise HarnessError(f"--model {model or '(default)'}: {exc}") from None
    except ImportError as exc:
        raise HarnessError(f"the TIDY denoiser is not available in this build ({exc})") from None


def _place(src_inner: Path, dst: Path, force: bool, trash: Path) -> None:
    """Move the finished bag at ``src_inner`` to ``dst`` (replacing it when ``force``)."""
    if dst.exists() or dst.is_symlink():
        if not force:
            raise HarnessError(f"{dst}: exists (it appeared while writing); pass --force to overwrite")
        if dst.is_dir() and not dst.is_symlink():
            os.replace(dst, trash)  # a folder cannot be replaced atomically: move it aside first
        elif src_inner.is_dir():
            dst.unlink()
    os.replace(src_inner, dst)


def denoise_bag(
    src: str | Path,
    dst: str | Path,
    topic: str = "/flir_boson/image_raw",
    *,
    out_topic: str | None = None,
    replace: bool = False,
    model: str | None = None,
    backend: str = "onnx",
    denoiser: DenoiseFn | None = None,
    temporal: bool = False,
    pipeline: str = "tio",
    tonemap=None,
    force: bool = False,
    progress: bool | Callable[[int, int], None] = False,
) -> DenoiseBagResult:
    """Write a copy of bag ``src`` to ``dst`` with ``topic`` denoised (see the module docstring).

    Args:
        src: ROS1 ``.bag`` file or ROS2 bag folder; only read.
        dst: output path (same kind as ``src``: a ``.bag`` file or a folder).
        topic: the ``sensor_msgs/Image`` topic to denoise.
        out_topic: topic of the denoised images (default ``<topic>_denoised``; ignored with ``replace``).
        replace: write the denoised images in place of the original topic.
        model: TIDY weights: a shipped name (``lite2``, ``lite``) or a checkpoint path; None: ``tidy.weights.DEFAULT_MODEL``.
        backend: ``onnx`` or ``torch``.
        denoiser: any ``uint8 [H, W] -> uint8 [H, W]`` callable instead of a TIDY model.
        temporal: remove the fixed pattern estimated over the bag's frames first (temporal TIDY,
            :class:`tidy.video.VideoDenoiser`, as the pipelines' ``tidy_video`` variant); the frames
            are denoised in the bag's time order.
        pipeline: the pipeline whose ``tonemap`` section maps 16-bit frames to 8 bits.
        tonemap: a :class:`harness.pipeline.TonemapSpec` overriding the pipeline's.
        force: overwrite an existing ``dst``.
        progress: True for a tqdm bar, or a callable ``(frames_done, total)``.
    """
    from harness.datasets.rosbag import typestore_for
    from harness.tonemapping import StreamToneMapper

    t_start = time.perf_counter()
    src, dst, kind, out_topic, tonemap = _check_request(src, dst, topic, out_topic, replace, force, pipeline, tonemap)
    reader = _open_reader(src, kind)
    tmpdir = dst.parent / f".{dst.name}.part{os.getpid()}"
    out = None
    bar = None
    try:  # everything from here on is undone by the finally clause when it fails
        conns, img_conns, total = _image_connections(reader, src, topic, out_topic, replace)
        ts = typestore_for(kind == "ros2")
        deser = ts.deserialize_ros1 if kind == "ros1" else ts.deserialize_cdr
        # Check the first image before loading a model or writing anything: a wrong encoding fails fast.
        _check_first_image(reader, src, topic, img_conns, deser)
        _make_tmpdir(dst, tmpdir)  # where OUT goes is checked before a model is loaded
        den = denoiser if denoiser is not None else _make_denoiser(model, backend)
        if temporal:
            from tidy.video import VideoDenoiser

            den = VideoDenoiser(den)
        inner = tmpdir / dst.name
        out = _create_output(kind, inner, reader, src, dst)
        wmap, wimg = _connection_maps(out, conns, img_conns, topic, out_topic, replace)
        denoise_frame = _FrameDenoiser(ts, kind, deser, den, StreamToneMapper(tonemap))
        bar, tick = _progress(progress, total, topic)
        tally = _copy_and_denoise(reader, src, out, wmap, wimg, denoise_frame, f"{src}:{topic}", out_topic, tick)
        out.close()
        out = None
        _finish(kind, src, dst, inner, tmpdir, force)
    except OSError as exc:
        raise HarnessError(f"{dst}: cannot write ({exc.strerror or exc})") from None
    finally:
        _release(bar, out, reader, tmpdir)
    return DenoiseBagResult(src=src, dst=dst, topic=topic, out_topic=out_topic, replaced=replace,
                            frames=tally.frames, copied=tally.copied, counts=dict(sorted(tally.counts.items())),
                            wall_s=time.perf_counter() - t_start, denoise_s=denoise_frame.seconds,
                            tonemap=tonemap.method)


def _check_request(src: str | Path, dst: str | Path, topic: str, out_topic: str | None, replace: bool,
                   force: bool, pipeline: str, tonemap) -> tuple[Path, Path, str, str, Any]:
    """Checks of :func:`denoise_bag`'s arguments that need no bag contents.

    Returns ``(src, dst, kind, out_topic, tonemap)``: the expanded paths, ``ros1``/``ros2``, the
    topic the denoised images go to, and the tone mapping (the pipeline's unless given).
    """
    src, dst = Path(src).expanduser(), Path(dst).expanduser()
    kind = bag_kind(src)
    if dst.resolve() == src.resolve():
        raise HarnessError(f"{dst}: OUT is IN; write the denoised bag to another path")
    if (dst.exists() or dst.is_symlink()) and not force:
        raise HarnessError(f"{dst}: exists; pass --force to overwrite it")
    if kind == "ros1" and dst.suffix != ".bag":
        raise HarnessError(f"{dst}: a ROS1 bag is written as a .bag file; give OUT a .bag name")
    if replace:
        if out_topic not in (None, topic):
            raise HarnessError(f"--replace writes the denoised images on {topic}; do not give --out-topic {out_topic}")
        out_topic = topic
    out_topic = out_topic or default_out_topic(topic)
    if tonemap is None:
        from harness.pipeline import load_pipeline

        tonemap = load_pipeline(pipeline).tonemap
    return src, dst, kind, out_topic, tonemap


def _image_connections(reader, src: Path, topic: str, out_topic: str, replace: bool) -> tuple[list, list, int]:
    """``(all connections, those of the image topic, image count)``; HarnessError when the topic is
    missing, holds something other than raw images or nothing, or ``out_topic`` would clash."""
    conns = list(reader.connections)
    img_conns = [c for c in conns if c.topic == topic]
    if not img_conns:
        topics = sorted({c.topic for c in conns})
        raise HarnessError(f"{src}: topic {topic!r} not in bag; topics there: {', '.join(topics) or 'none'}")
    bad = sorted({c.msgtype for c in img_conns if c.msgtype != IMAGE_TYPE})
    if bad:
        raise HarnessError(f"{src}: topic {topic} holds {', '.join(bad)}, not {IMAGE_TYPE} (raw images only)")
    if not replace and any(c.topic == out_topic for c in conns):
        raise HarnessError(f"{src}: output topic {out_topic} already exists in the bag; choose --out-topic or --replace")
    total = sum(max(int(c.msgcount), 0) for c in img_conns)
    if total == 0:
        raise HarnessError(f"{src}: topic {topic} holds no images")
    return conns, img_conns, total


def _check_first_image(reader, src: Path, topic: str, img_conns: list, deser) -> None:
    """Decode the topic's first image (HarnessError when there is none or it cannot be denoised)."""
    first = next(_messages(reader, src, img_conns), None)
    if first is None:
        raise HarnessError(f"{src}: topic {topic} holds no images")
    _decode(deser, first[2], f"{src}:{topic} frame 0")


def _make_tmpdir(dst: Path, tmpdir: Path) -> None:
    """Create the (empty) temporary folder beside OUT that the bag is written into."""
    if dst.parent.exists() and not dst.parent.is_dir():
        raise HarnessError(f"{dst}: cannot write there ({dst.parent} is a file, not a folder)")
    try:
        dst.parent.mkdir(parents=True, exist_ok=True)
        if tmpdir.exists():  # left by a killed run of this same process id
            shutil.rmtree(tmpdir)
        tmpdir.mkdir()
    except OSError as exc:
        raise HarnessError(f"{dst}: cannot write there ({exc.strerror or exc})") from None


def _create_output(kind: str, inner: Path, reader, src: Path, dst: Path) -> _Output:
    """The writer of the bag at ``inner`` with ``src``'s container settings; failures name OUT."""
    try:
        return _Output(kind, inner, reader, src)
    except HarnessError:
        raise
    except Exception as exc:  # noqa: BLE001
        raise HarnessError(f"{dst}: cannot create the output bag: {exc}") from None


def _connection_maps(out: _Output, conns: list, img_conns: list, topic: str, out_topic: str,
                     replace: bool) -> tuple[dict, dict]:
    """Reader connection id -> writer connection: ``(copied unchanged, denoised images under out_topic)``."""
    wmap = {c.id: out.connection_like(c) for c in conns if not (replace and c.topic == topic)}
    wimg = {c.id: out.connection_like(c, out_topic) for c in img_conns}
    return wmap, wimg


def _progress(progress: bool | Callable[[int, int], None], total: int, topic: str):
    """``(tqdm bar or None, tick)``; ``tick(frames_done)`` after each frame advances the bar or calls ``progress``."""
    bar = None
    if progress is True:
        from tqdm import tqdm

        bar = tqdm(total=total, unit="frame", desc=f"denoise-bag {topic}", leave=False)

    def tick(frames: int) -> None:
        if bar is not None:
            bar.update(1)
        elif callable(progress):
            progress(frames, total)

    return bar, tick


class _FrameDenoiser:
    """One serialized ``sensor_msgs/Image`` in, the serialized ``mono8`` denoised image out.

    The original header is kept; 16-bit frames go through the stream's tone mapper first. Frames
    must all have the first frame's size. ``seconds`` adds up the time spent in the denoiser.
    """

    def __init__(self, ts, kind: str, deser, den: DenoiseFn, mapper) -> None:
        self.deser, self.den, self.mapper = deser, den, mapper
        self.ser = ts.serialize_ros1 if kind == "ros1" else ts.serialize_cdr
        self.Image = ts.types[IMAGE_TYPE]
        self.shape: tuple[int, ...] | None = None
        self.seconds = 0.0

    def __call__(self, raw, where: str):
        msg, img = _decode(self.deser, raw, where)
        if self.shape is None:
            self.shape = img.shape
        elif img.shape != self.shape:
            shape = self.shape
            raise HarnessError(f"{where} is {img.shape[1]}x{img.shape[0]}, earlier frames were {shape[1]}x{shape[0]}")
        img8 = self.mapper(img) if img.dtype == np.uint16 else img
        t0 = time.perf_counter()
        y = self.den(img8)
        self.seconds += time.perf_counter() - t0
        y = np.asarray(y)
        if y.dtype != np.uint8 or y.shape != img8.shape:
            raise HarnessError(f"{where}: the denoiser returned {y.dtype} {y.shape}, expected uint8 {img8.shape}")
        h, w = y.shape
        new = self.Image(header=msg.header, height=h, width=w, encoding="mono8", is_bigendian=0, step=w,
                         data=np.ascontiguousarray(y).reshape(-1))
        return self.ser(new, IMAGE_TYPE)


@dataclass
class _Tally:
    """What the per-message loop wrote: messages per OUT topic, frames denoised, messages copied."""

    counts: dict[str, int] = field(default_factory=dict)
    frames: int = 0
    copied: int = 0


def _copy_and_denoise(reader, src: Path, out: _Output, wmap: dict, wimg: dict, denoise_frame: _FrameDenoiser,
                      where: str, out_topic: str, tick: Callable[[int], None]) -> _Tally:
    """The per-message loop, in bag-time order: messages of ``wmap``'s connections are copied as
    read; images of ``wimg``'s are denoised and written on ``out_topic`` at the same bag time."""
    tally = _Tally()
    for conn, t, raw in _messages(reader, src):
        if conn.id in wmap:
            out.write(wmap[conn.id], t, raw)
            tally.counts[conn.topic] = tally.counts.get(conn.topic, 0) + 1
            tally.copied += 1
        if conn.id not in wimg:
            continue
        out.write(wimg[conn.id], t, denoise_frame(raw, f"{where} frame {tally.frames}"))
        tally.counts[out_topic] = tally.counts.get(out_topic, 0) + 1
        tally.frames += 1
        tick(tally.frames)
    return tally


def _finish(kind: str, src: Path, dst: Path, inner: Path, tmpdir: Path, force: bool) -> None:
    """Put the closed bag in place: ROS1 calibration texts beside OUT first, then the bag itself."""
    if kind == "ros1":
        from harness.datasets.obv.calibration import calibration_beside

        for side_src, side_dst in zip(calibration_beside(src), calibration_beside(dst)):
            if side_src.is_file():
                atomic_write(side_dst, lambda tmp, src_file=side_src: shutil.copyfile(src_file, tmp))
    _place(inner, dst, force, tmpdir / ".previous")


def _release(bar, out: _Output | None, reader, tmpdir: Path) -> None:
    """On every exit of :func:`denoise_bag`: close what is open and remove the temporary folder.

    Errors while closing are swallowed so that the original error (if any) is the one raised.
    """
    if bar is not None:
        bar.close()
    if out is not None:
        try:
            out.close()
        except Exception:  # noqa: BLE001 - keep the original error
            pass
    try:
        reader.close()
    except Exception:  # noqa: BLE001
        pass
    shutil.rmtree(tmpdir, ignore_errors=True)


def _decode(deser, raw, where: str):
    """``(message, [H, W] uint8/uint16 image)`` of a serialized ``sensor_msgs/Image``."""
    from harness.datasets.rosbag import decode_image

    try:
        msg = deser(raw, IMAGE_TYPE)
    except Exception as exc:  # noqa: BLE001
        raise HarnessError(f"{where}: cannot decode the image message: {exc}") from None
    img = decode_image(msg, where)
    if img.dtype not in (np.uint8, np.uint16):
        raise HarnessError(f"{where}: {msg.encoding} ({img.dtype}) images cannot be denoised; mono8/mono16 only")
    return msg, img


def _messages(reader, path: Path, connections=None):
    """``(connection, t_ns, raw bytes)`` in bag-time order; read errors name the file."""
    it = reader.messages(connections=connections) if connections is not None else reader.messages()
    while True:
        try:
            conn, t, raw = next(it)
        except StopIteration:
            return
        except Exception as exc:  # noqa: BLE001 - a truncated chunk, a broken index
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise HarnessError(f"{path}: bag is truncated or corrupt while reading: {first}") from None
        yield conn, int(t), raw
