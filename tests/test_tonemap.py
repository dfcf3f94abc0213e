"""Tone mapping: global maps are monotone, Fieldscale follows its recipe, flat images are safe."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from tidy.errors import TidyError
from tidy.tonemap import (
    TONEMAPS,
    FieldscaleConfig,
    FieldscaleVideo,
    _fieldscale_finish,
    _percentiles,
    fieldscale,
    fieldscale_grids,
    fixed_range,
    grid_min_max,
    make_tonemap,
    message_passing,
    minmax,
    percentile,
    suppress_local_extrema,
)

GLOBAL = {
    "minmax": minmax,
    "percentile": percentile,
    "fixed": lambda x: fixed_range(x, 1000, 5000),
}


def raw_scene(h: int = 128, w: int = 160, seed: int = 0, bits: int = 16) -> np.ndarray:
    r = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w]
    x = 3000 + 300 * np.sin(xx / 13.0) * np.cos(yy / 17.0) + 20 * r.standard_normal((h, w))
    x[h // 3 : h // 2, w // 4 : w // 2] += 600  # a warm object
    if bits == 14:
        x = x * (2**14 - 1) / 65535 + 2000
    return np.round(x).astype(np.uint16)


def assert_monotone(x: np.ndarray, y: np.ndarray) -> None:
    """Sorting by input must give a non-decreasing output."""
    order = np.argsort(x, axis=None, kind="stable")
    assert np.all(np.diff(y.ravel()[order].astype(int)) >= 0)


# -------------------------------------------------------------------------------- global maps


@pytest.mark.parametrize("name", sorted(GLOBAL))
@pytest.mark.parametrize("dtype", [np.uint16, np.uint8, np.float32, np.float64, np.int32])
def test_global_maps_uint8_and_monotone(name, dtype):
    x = raw_scene().astype(dtype) if dtype != np.uint8 else (raw_scene() // 32).astype(np.uint8)
    y = GLOBAL[name](x)
    assert y.dtype == np.uint8 and y.shape == x.shape
    assert_monotone(x, y)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(arrays(np.uint16, st.tuples(st.integers(1, 20), st.integers(1, 20))))
def test_property_global_maps_monotone_and_u8(x):
    for f in GLOBAL.values():
        y = f(x)
        assert y.dtype == np.uint8 and y.shape == x.shape
        assert_monotone(x, y)


@settings(max_examples=100, deadline=None)
@given(
    arrays(np.uint16, st.integers(1, 300), elements=st.integers(0, 65535)),
    st.floats(0, 100),
    st.floats(0, 100),
)
def test_property_histogram_percentiles_equal_numpy(x, p, q):
    lo, hi = min(p, q), max(p, q)
    got = _percentiles(x.astype(np.float32), (lo, hi), x)
    np.testing.assert_allclose(got, np.percentile(x.astype(np.float64), [lo, hi]), rtol=1e-9, atol=1e-6)


def test_minmax_endpoints():
    x = raw_scene()
    y = minmax(x)
    assert y[x == x.min()].max() == 0 and y[x == x.max()].min() == 255


def test_percentile_clips_tails():
    x = raw_scene()
    y = percentile(x, 5, 95)
    lo, hi = np.percentile(x, [5, 95])
    assert np.all(y[x <= lo] == 0) and np.all(y[x >= hi] == 255)
    assert 0.08 < np.mean(y == 0) + np.mean(y == 255) < 0.12


def test_fixed_range_values():
    y = fixed_range(np.array([[1000, 3000, 5000, 9000, 0]], np.uint16), 1000, 5000)
    np.testing.assert_array_equal(y, [[0, 128, 255, 255, 0]])


def test_14_bit_and_16_bit_inputs():
    x14 = raw_scene(bits=14)
    assert x14.max() < 2**14
    for name in ("minmax", "percentile", "fieldscale", "fieldscale_video"):
        y = make_tonemap(name)(x14)
        assert y.dtype == np.uint8 and 0 <= y.min() and y.max() == 255
    # scale invariance of minmax: 14-bit and the same scene in 16 bits map alike (within rounding).
    x16 = raw_scene()
    xs = np.round((x16.astype(float) - 3000) / 4 + 3000).astype(np.uint16)
    assert np.abs(minmax(x16).astype(int) - minmax(xs).astype(int)).max() <= 2


# -------------------------------------------------------------------------------- flat images


@pytest.mark.parametrize("name", sorted(TONEMAPS))
@pytest.mark.parametrize("value", [0, 3000, 65535])
def test_flat_images_map_to_zero_without_warnings(name, value):
    opts = {"lo": 0, "hi": 65535} if name == "fixed" else {}
    f = make_tonemap(name, **opts)
    x = np.full((64, 80), value, np.uint16)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        y = f(x)
        y2 = f(x.astype(np.float32))
    assert y.dtype == np.uint8
    if name == "fixed":
        assert np.all(y == round(255 * value / 65535))
    else:
        assert np.all(y == 0) and np.all(y2 == 0)


def test_fieldscale_flat_patch_inside_image_is_finite():
    x = raw_scene(256, 320)
    x[:128, :160] = 3100  # a perfectly flat quarter: several grid cells with min == max
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        y = fieldscale(x, clahe=False)
    # the fields still vary over the flat area (they are interpolated), so it maps to a smooth
    # ramp of grey levels, not to 0/255 or noise
    assert y.dtype == np.uint8 and np.ptp(y[:100, :100]) <= 20


# --------------------------------------------------------------------------------- Fieldscale


def test_grid_min_max_covers_every_pixel():
    x = np.zeros((67, 85), np.float32)
    x[66, 84] = 9.0  # in the remainder beyond 8 * (67 // 8) rows / 8 * (85 // 8) columns
    x[0, 0] = -1.0
    mn, mx = grid_min_max(x)
    assert mn.shape == mx.shape == (8, 8)
    assert mx[7, 7] == 9.0 and mn[0, 0] == -1.0 and mx[0, 0] == 0.0
    # same result through the fast reshape path and the reduceat path
    y = np.random.default_rng(0).random((64, 80)).astype(np.float32)
    a = grid_min_max(y)
    b = (np.minimum.reduceat(np.minimum.reduceat(y, np.arange(8) * 8, 0), np.arange(8) * 10, 1),)
    np.testing.assert_array_equal(a[0], b[0])


def test_local_extrema_suppression():
    g = np.zeros((8, 8))
    g[3, 4] = 1000.0  # a lone hot patch
    s = suppress_local_extrema(g, 400.0, "max")
    assert s[3, 4] == pytest.approx(400.0)  # neighbours' mean (0) + threshold
    assert np.count_nonzero(s) == 1
    assert suppress_local_extrema(g, 2000.0, "max")[3, 4] == 1000.0  # below threshold: kept
    m = suppress_local_extrema(-g, 400.0, "min")
    assert m[3, 4] == pytest.approx(-400.0)
    # not a local maximum -> untouched even if far above the mean
    g2 = g.copy()
    g2[3, 5] = 2000.0
    assert suppress_local_extrema(g2, 400.0, "max")[3, 4] == 1000.0
    np.testing.assert_array_equal(suppress_local_extrema(g, 0.0, "max"), g)  # disabled


def test_message_passing_is_one_sided_and_spreads():
    g = np.zeros((8, 8))
    g[0, 0] = 9.0
    up = message_passing(g, "increase", 1)
    # cell (1,1) sees the 9 among its 9 neighbours: mean 1; cell (0,0) keeps 9
    assert up[1, 1] == pytest.approx(1.0) and up[0, 0] == 9.0 and up[7, 7] == 0.0
    # corner (0,1): 2x3 neighbourhood truncated at the border: 9/6
    assert up[0, 1] == pytest.approx(1.5)
    assert np.all(message_passing(g, "increase", 7) >= g)
    assert np.all(message_passing(g, "decrease", 7) <= g)
    assert np.all(message_passing(g, "increase", 7) > 0)  # 7 hops cover the whole 8x8 grid


def test_fieldscale_monotone_where_fields_are_constant(rng):
    # Every 8x8-grid patch holds the same min (3000) and max (4000): both fields are constant, so
    # (without CLAHE) Fieldscale is one increasing map for the whole image.
    x = rng.integers(3001, 4000, size=(128, 160)).astype(np.uint16)
    x[::16, ::20] = 3000
    x[1::16, 1::20] = 4000
    mn, mx = fieldscale_grids(x.astype(np.float32), FieldscaleConfig())
    assert np.all(mn == 3000) and np.all(mx == 4000)
    y = fieldscale(x, clahe=False)
    assert_monotone(x, y)
    # and it is exactly the rescale + gamma 1.5 recipe
    expect = np.round(255 * (np.round(255 * (x - 3000.0) / 1000.0) / 255) ** 1.5)
    assert np.abs(y.astype(int) - expect).max() <= 1


def test_fieldscale_on_a_ramp():
    ramp = np.tile(np.linspace(3000, 4000, 640), (512, 1)).astype(np.uint16)
    y = fieldscale(ramp, clahe=False).astype(int)
    assert y.min() == 0 and y.max() == 255
    # locally adaptive, so not strictly monotone across patch borders: steps back are tiny
    assert np.diff(y, axis=1).min() >= -2
    assert np.corrcoef(ramp[0], y[0])[0, 1] > 0.95
    np.testing.assert_array_equal(y[0], y[-1])  # columns are constant on a horizontal ramp


def test_fieldscale_offset_invariant():
    x = raw_scene(256, 320)
    d = np.abs(fieldscale(x).astype(int) - fieldscale(x + 5000).astype(int))
    # identical up to float32 rounding of the interpolated fields
    assert d.max() <= 2 and np.mean(d > 0) < 0.01


def test_fieldscale_local_adaptivity_beats_global():
    # A hot object in one corner squeezes minmax; Fieldscale keeps contrast in the cool part.
    x = raw_scene(256, 320)
    x[:40, :40] = 20000
    cool = (slice(128, 256), slice(160, 320))
    assert fieldscale(x)[cool].std() > 3 * minmax(x)[cool].std()


# Speed is timed by bench/tonemap_speed.py, not asserted here.


def test_fieldscale_video_smooths_grids():
    cfg = FieldscaleConfig()
    a, b = raw_scene(seed=0), raw_scene(seed=1) + 200
    fs = FieldscaleVideo()
    ya = fs(a)
    np.testing.assert_array_equal(ya, fieldscale(a, clahe=False))
    yb = fs(b)
    mna, mxa = fieldscale_grids(a.astype(np.float32), cfg)
    mnb, mxb = fieldscale_grids(b.astype(np.float32), cfg)
    expect = _fieldscale_finish(b.astype(np.float32), 0.1 * mnb + 0.9 * mna, 0.1 * mxb + 0.9 * mxa, cfg, False)
    np.testing.assert_array_equal(yb, expect)
    assert not np.array_equal(yb, fieldscale(b, clahe=False))
    fs.reset()
    np.testing.assert_array_equal(fs(b), fieldscale(b, clahe=False))
    # a new frame size restarts the smoothing instead of failing
    c = raw_scene(64, 96)
    np.testing.assert_array_equal(fs(c), fieldscale(c, clahe=False))


# ------------------------------------------------------------------------------- registry/errors


def test_registry():
    assert set(TONEMAPS) >= {"minmax", "percentile", "fixed", "fieldscale", "fieldscale_video"}
    x = raw_scene()
    np.testing.assert_array_equal(make_tonemap("percentile", lo=2, hi=98)(x), percentile(x, 2, 98))
    np.testing.assert_array_equal(make_tonemap("fieldscale", gamma=1.0)(x), fieldscale(x, gamma=1.0))
    np.testing.assert_array_equal(make_tonemap("fixed", lo=2000, hi=4000)(x), fixed_range(x, 2000, 4000))
    with pytest.raises(TidyError, match="fieldscale"):
        make_tonemap("hdr")
    with pytest.raises(TidyError, match="fixed"):
        make_tonemap("fixed")  # lo and hi are required
    with pytest.raises(TidyError, match="unknown option"):
        make_tonemap("fieldscale", clip=3)


def test_errors():
    with pytest.raises(TidyError, match="2-D"):
        minmax(np.zeros((2, 3, 4)))
    with pytest.raises(TidyError, match="NaN"):
        percentile(np.array([[1.0, np.nan]]))
    with pytest.raises(TidyError, match="lo"):
        percentile(raw_scene(), 50, 10)
    with pytest.raises(TidyError, match="hi > lo"):
        fixed_range(raw_scene(), 5, 5)
    with pytest.raises(TidyError, match="grid"):
        fieldscale(np.zeros((4, 100), np.uint16) + np.arange(100, dtype=np.uint16))
    with pytest.raises(TidyError, match="alpha"):
        FieldscaleVideo(alpha=0.0)
