"""Property tests (hypothesis, bounded): the Haar wavelet round trip, the bag readers' image
decoding, and the harness's temporally stable tone mapping (the global tone maps of tidy.tonemap
have their own properties in test_tonemap.py)."""

from __future__ import annotations

import types
import warnings

import numpy as np
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from harness.datasets.rosbag import decode_image, image_message, typestore_for
from harness.pipeline import TonemapSpec
from harness.tonemapping import StreamToneMapper
from tidy.wavelets import dwt2, idwt2, wavedec2, waverec2

BOUNDED = settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# ------------------------------------------------------------------------------------- wavelets

@BOUNDED
@given(h=st.integers(2, 40), w=st.integers(2, 40), level=st.integers(1, 3), batch=st.integers(1, 2),
       seed=st.integers(0, 2**31 - 1), scale=st.sampled_from([1e-6, 1.0, 1e4]))
def test_wavelet_round_trip_float64(h, w, level, batch, seed, scale):
    x = torch.from_numpy(np.random.default_rng(seed).standard_normal((batch, 1, h, w)) * scale)
    coeffs = wavedec2(x, level=level)
    assert len(coeffs[1]) == level and coeffs[0].dtype == torch.float64
    y = waverec2(coeffs, size=x.shape[-2:])
    assert y.shape == x.shape
    assert torch.allclose(y, x, rtol=0, atol=1e-9 * max(scale, 1.0))


@BOUNDED
@given(h=st.integers(1, 20).map(lambda k: 2 * k), w=st.integers(1, 20).map(lambda k: 2 * k),
       seed=st.integers(0, 2**31 - 1))
def test_single_level_is_orthonormal_on_even_sizes(h, w, seed):
    x = torch.from_numpy(np.random.default_rng(seed).standard_normal((h, w)))
    cA, (cH, cV, cD) = dwt2(x)
    energy = sum(float((b ** 2).sum()) for b in (cA, cH, cV, cD))
    assert abs(energy - float((x ** 2).sum())) <= 1e-9 * max(1.0, float((x ** 2).sum()))
    assert torch.allclose(idwt2(cA, (cH, cV, cD), size=x.shape), x, rtol=0, atol=1e-9)


# ------------------------------------------------------------------------------ image decoding

ENCODINGS = {"mono8": np.uint8, "8UC1": np.uint8, "mono16": np.uint16, "16UC1": np.uint16}


@BOUNDED
@given(enc=st.sampled_from(sorted(ENCODINGS)), h=st.integers(1, 24), w=st.integers(1, 24),
       pad=st.integers(0, 9), big=st.booleans(), seed=st.integers(0, 2**31 - 1))
def test_decode_image_honours_step_and_endianness(enc, h, w, pad, big, seed):
    dtype = ENCODINGS[enc]
    rng = np.random.default_rng(seed)
    img = rng.integers(0, np.iinfo(dtype).max + 1, (h, w), dtype=np.int64).astype(dtype)
    order = ">" if big else "<"
    rows = img.astype(f"{order}{np.dtype(dtype).char}").view(np.uint8).reshape(h, -1)
    junk = rng.integers(0, 256, (h, pad), dtype=np.uint8)  # row padding holds garbage on purpose
    data = np.concatenate([rows, junk], axis=1).reshape(-1)
    msg = types.SimpleNamespace(height=h, width=w, step=rows.shape[1] + pad, encoding=enc,
                                is_bigendian=int(big), data=data)
    out = decode_image(msg, "prop")
    assert out.dtype == np.dtype(dtype) and out.dtype.isnative and out.shape == (h, w)
    np.testing.assert_array_equal(out, img)
    assert out.flags.writeable and not np.shares_memory(out, data)


_STORES = {False: typestore_for(False), True: typestore_for(True)}


@BOUNDED
@given(arrays(st.sampled_from([np.uint8, np.uint16, np.float32]), st.tuples(st.integers(1, 16), st.integers(1, 16))),
       st.booleans())
def test_image_message_round_trip_through_ros_serialisation(img, ros2):
    if img.dtype == np.float32:
        img = np.nan_to_num(img, nan=0.0, posinf=1.0, neginf=-1.0)
    ts = _STORES[ros2]
    msg = image_message(ts, img, 1_500_000_000_123_456_789, "cam", 3)
    raw = ts.serialize_cdr(msg, "sensor_msgs/msg/Image") if ros2 else ts.serialize_ros1(msg, "sensor_msgs/msg/Image")
    back = ts.deserialize_cdr(raw, "sensor_msgs/msg/Image") if ros2 else ts.deserialize_ros1(raw, "sensor_msgs/msg/Image")
    np.testing.assert_array_equal(decode_image(back, "prop"), img)


# ---------------------------------------------------------------- temporally stable tone mapping

frames16 = st.lists(arrays(np.uint16, st.tuples(st.just(12), st.just(14)), elements=st.integers(0, 65535)),
                    min_size=2, max_size=4)


@BOUNDED
@given(frames16, st.integers(1, 3))
def test_fixed_sequence_mapping_is_frozen_monotone_and_u8(frames, calib):
    m = StreamToneMapper(TonemapSpec(method="fixed_sequence", calib_frames=calib))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        outs = [m(f) for f in frames]
    for f, o in zip(frames, outs):
        assert o.dtype == np.uint8 and o.shape == f.shape
        order = np.argsort(f, axis=None, kind="stable")
        assert np.all(np.diff(o.ravel()[order].astype(int)) >= 0)  # monotone within a frame
    if len(frames) > calib:
        # after the calibration frames the range is frozen: a raw value maps to one 8-bit value
        from tidy.tonemap import fixed_range

        probe = np.arange(0, 65536, 257, dtype=np.uint16)[:256].reshape(16, 16)
        first = m(probe)
        m(frames[-1] // 2 + 30000)  # a very different frame in between changes nothing
        np.testing.assert_array_equal(m(probe), first)
        lo, hi = m.range
        assert lo < hi
        np.testing.assert_array_equal(first, fixed_range(probe, lo, hi))


@BOUNDED
@given(frames16)
def test_shared_range_puts_two_streams_on_one_scale(frames):
    a = StreamToneMapper(TonemapSpec(method="fixed_sequence"))
    b = StreamToneMapper(TonemapSpec(method="fixed_sequence"), share_range_from=a)
    for f in frames:
        np.testing.assert_array_equal(a(f), b(f))


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(frames16)
def test_fieldscale_video_any_input_gives_u8_without_warnings(frames):
    m = StreamToneMapper(TonemapSpec(method="fieldscale_video"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for f in frames:
            o = m(f)
            assert o.dtype == np.uint8 and o.shape == f.shape


@BOUNDED
@given(arrays(np.uint8, st.tuples(st.integers(1, 9), st.integers(1, 9))))
def test_8bit_frames_pass_through(img):
    for method in ("fixed_sequence", "fieldscale_video"):
        assert StreamToneMapper(TonemapSpec(method=method))(img) is img


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(enc=st.sampled_from(["mono16", "16UC1", "mono8"]), h=st.integers(1, 12), w=st.integers(1, 12),
       pad=st.integers(0, 5), big=st.booleans(), ros2=st.booleans(), seed=st.integers(0, 2**31 - 1))
def test_bag_reader_decodes_padded_and_big_endian_frames(tmp_path_factory, enc, h, w, pad, big, ros2, seed):
    """The same decoding through a real bag file and :class:`BagSequence` (ROS1 file or ROS2 mcap folder)."""
    from harness.datasets.rosbag import BagSequence

    dtype = np.uint8 if enc == "mono8" else np.uint16
    rng = np.random.default_rng(seed)
    imgs = [rng.integers(0, np.iinfo(dtype).max + 1, (h, w), dtype=np.int64).astype(dtype) for _ in range(2)]
    ts = _STORES[ros2]
    Image = ts.types["sensor_msgs/msg/Image"]
    path = tmp_path_factory.mktemp("bag") / ("b" if ros2 else "b.bag")
    if ros2:
        from rosbags.rosbag2 import StoragePlugin, Writer

        writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    else:
        from rosbags.rosbag1 import Writer

        writer = Writer(path)
    ser = ts.serialize_cdr if ros2 else ts.serialize_ros1
    with writer as wr:
        c = wr.add_connection("/t", "sensor_msgs/msg/Image", typestore=ts)
        for i, img in enumerate(imgs):
            rows = img.astype(f"{'>' if big else '<'}{np.dtype(dtype).char}").view(np.uint8).reshape(h, -1)
            data = np.concatenate([rows, np.full((h, pad), 0xAB, np.uint8)], axis=1).reshape(-1)
            hdr = image_message(ts, np.zeros((1, 1), np.uint8), 10**9 * (i + 1)).header
            msg = Image(header=hdr, height=h, width=w, encoding=enc, is_bigendian=int(big), step=rows.shape[1] + pad,
                        data=data)
            wr.write(c, 10**9 * (i + 1), ser(msg, "sensor_msgs/msg/Image"))
    frames = list(BagSequence(path, "/t").frames())
    assert [f.t_ns for f in frames] == [10**9, 2 * 10**9]
    for f, img in zip(frames, imgs):
        np.testing.assert_array_equal(f.image, img)
