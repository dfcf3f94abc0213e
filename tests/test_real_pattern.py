"""tidy.noise.real_pattern: real column patterns, moved onto clean images, stay what they were."""

from __future__ import annotations

import numpy as np
import pytest

from tidy.noise.real_pattern import column_pattern, load_patterns, realpattern_pair


def _scene(h=64, w=96):
    yy, xx = np.mgrid[0:h, 0:w]
    return np.clip(120 + 40 * np.sin(yy / 9.0) + 0.2 * xx, 0, 255)


def test_column_pattern_recovers_column_offsets_and_ignores_slow_trends():
    rng = np.random.default_rng(0)
    offs = rng.normal(0, 6, 96)
    offs -= offs.mean()
    pat = column_pattern(_scene() + offs[None, :])
    # the slow left-right trend (0.2 DN a column) and the row structure are gone, the offsets stay
    assert np.corrcoef(pat, offs)[0, 1] > 0.97
    assert abs(pat.std() - offs.std()) < 0.1 * offs.std()


def test_pair_is_deterministic_column_constant_and_fits_any_width():
    rng = np.random.default_rng(1)
    pats = [("a.png", rng.normal(0, 5, 40)), ("b.png", rng.normal(0, 5, 300))]
    clean = _scene(50, 130).astype(np.uint8)
    t1, n1, src1 = realpattern_pair(clean, pats, "x.png")
    t2, n2, src2 = realpattern_pair(clean, pats, "x.png")
    np.testing.assert_array_equal(n1, n2)
    assert src1 == src2 and t1.dtype == n1.dtype == np.uint8 and n1.shape == clean.shape
    np.testing.assert_array_equal(t1, clean)
    d = n1.astype(float) - clean  # away from clipping, every row carries the same pattern
    assert np.abs(d - d[:1]).max() <= 1.0 and d.std() > 2.0
    others = {realpattern_pair(clean, pats, f"{i}.png")[2] for i in range(20)}
    assert others == {"a.png", "b.png"}  # the file name picks the pattern


def test_bad_input_is_refused(tmp_path):
    with pytest.raises(ValueError, match="uint8"):
        realpattern_pair(np.zeros((8, 8), np.uint16), [("a", np.zeros(8))], "x.png")
    with pytest.raises(ValueError, match="no .png"):
        load_patterns(tmp_path)
