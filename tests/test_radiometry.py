"""Raw counts <-> Celsius with the FLIR A65 Planck constants."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tidy.errors import TidyError
from tidy.radiometry import (
    FLIR_A65,
    celsius_to_raw,
    counts_per_kelvin,
    counts_per_kelvin_at_raw,
    raw_to_celsius,
)


def test_hand_computed_values():
    # raw 3000: 1428 / ln(380747 / (3000 + 88.539) + 1) - 273.15, evaluated by hand with math.
    expected = 1428.0 / math.log(380747.0 / 3088.539 + 1.0) - 273.15
    assert raw_to_celsius(3000) == pytest.approx(expected, abs=1e-9)
    assert raw_to_celsius(3000) == pytest.approx(22.961, abs=1e-3)
    # 27 C: 380747 / (exp(1428 / 300.15) - 1) - 88.539
    assert celsius_to_raw(27.0) == pytest.approx(380747.0 / (math.exp(1428.0 / 300.15) - 1.0) - 88.539, abs=1e-9)
    assert celsius_to_raw(27.0) == pytest.approx(3208.87, abs=0.01)


def test_counts_per_kelvin_near_27c_and_matches_numeric_derivative():
    cpk = counts_per_kelvin(27.0)
    assert cpk == pytest.approx(52.72, abs=0.01)  # notes: ~52.6 counts/K
    assert 0.05 * cpk == pytest.approx(2.64, abs=0.01)  # 50 mK NETD in counts
    t = np.array([-10.0, 20.0, 27.0, 60.0, 120.0])
    h = 1e-4
    numeric = (celsius_to_raw(t + h) - celsius_to_raw(t - h)) / (2 * h)
    np.testing.assert_allclose(counts_per_kelvin(t), numeric, rtol=1e-7)
    # Sensitivity grows with temperature (Planck curve).
    assert np.all(np.diff(counts_per_kelvin(t)) > 0)
    np.testing.assert_allclose(counts_per_kelvin_at_raw(celsius_to_raw(t)), counts_per_kelvin(t), rtol=1e-9)


def test_round_trip_raw_to_celsius_to_raw():
    raw = np.arange(0, 65536, 7, dtype=np.uint16)
    back = celsius_to_raw(raw_to_celsius(raw))
    assert np.max(np.abs(back - raw.astype(np.float64))) < 0.01


def test_round_trip_celsius_to_raw_to_celsius():
    c = np.linspace(-40.0, 150.0, 1001).reshape(7, 143)
    back = raw_to_celsius(celsius_to_raw(c))
    assert back.shape == c.shape
    assert np.max(np.abs(back - c)) < 1e-9


def test_vectorised_shapes_and_dtypes():
    raw = np.full((3, 4), 3200, dtype=np.uint16)
    out = raw_to_celsius(raw)
    assert out.shape == (3, 4) and out.dtype == np.float64
    assert np.ndim(raw_to_celsius(3200)) == 0
    assert celsius_to_raw([20.0, 30.0]).shape == (2,)


def test_domain_raw_at_or_below_offset():
    with pytest.raises(TidyError, match="raw > O"):
        raw_to_celsius(np.array([3000.0, FLIR_A65.O]))
    with pytest.raises(TidyError):
        raw_to_celsius(-100.0)
    out = raw_to_celsius(np.array([3000.0, FLIR_A65.O, -500.0]), invalid="nan")
    assert np.isfinite(out[0]) and np.isnan(out[1]) and np.isnan(out[2])
    # raw = 0 is still inside the domain (O is negative): a very cold reading, not an error.
    assert raw_to_celsius(0) == pytest.approx(-102.47, abs=0.01)


def test_domain_celsius_below_absolute_zero():
    with pytest.raises(TidyError, match="temperature"):
        celsius_to_raw(-273.15)
    out = celsius_to_raw(np.array([-300.0, 25.0]), invalid="nan")
    assert np.isnan(out[0]) and np.isfinite(out[1])
    with pytest.raises(TidyError):
        counts_per_kelvin(-274.0)


def test_bad_invalid_argument():
    with pytest.raises(TidyError, match="invalid"):
        raw_to_celsius(3000, invalid="clip")


def test_other_constants():
    # F = 0.5 shifts the curve; round trip must still hold with the same constants both ways.
    kw = dict(R=400000.0, B=1500.0, F=0.5, O=-50.0)
    c = np.array([0.0, 25.0, 80.0])
    np.testing.assert_allclose(raw_to_celsius(celsius_to_raw(c, **kw), **kw), c, atol=1e-9)
    assert not np.allclose(celsius_to_raw(c, **kw), celsius_to_raw(c))
