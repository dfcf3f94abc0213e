"""Prefetch: order kept, producer errors reach the consumer, early exit stops the producer; the
runner gives the same numbers with and without it."""

from __future__ import annotations

import threading
import time

import pytest

from harness.prefetch import Prefetch


def test_items_arrive_in_order_and_ahead():
    made = []

    def gen():
        for i in range(20):
            made.append(i)
            yield i

    with Prefetch(gen(), depth=3) as it:
        first = next(it)
        time.sleep(0.2)  # the producer runs ahead while the consumer is busy, at most depth + 1 items
        assert 3 <= len(made) <= 5
        rest = list(it)
    assert [first] + rest == list(range(20))
    assert list(it) == []  # exhausted stays exhausted


def test_producer_error_is_raised_in_the_consumer_after_earlier_items():
    def gen():
        yield 1
        yield 2
        raise ValueError("frame 3 is corrupt")

    got = []
    with pytest.raises(ValueError, match="frame 3 is corrupt"):
        with Prefetch(gen()) as it:
            for x in it:
                got.append(x)
    assert got == [1, 2]


def test_leaving_early_stops_and_closes_the_producer():
    closed = threading.Event()
    made = []

    def gen():
        try:
            for i in range(10_000):
                made.append(i)
                yield i
        finally:
            closed.set()

    p = Prefetch(gen(), depth=2)
    with p as it:
        for x in it:
            if x == 3:
                break
    assert closed.wait(2.0) and not p._thread.is_alive()
    assert len(made) < 10  # it did not run on to the end
    with pytest.raises(ValueError):
        Prefetch(iter([]), depth=0)


def test_runner_same_results_with_and_without_prefetch():
    from harness.datasets.synthetic import SyntheticSequence
    from harness.runner import run

    res = {}
    for pf in (True, False):
        seq = SyntheticSequence(frames=12, width=160, height=128)
        r = run("tio", seq, variants=["none", "median"], trials=1, sinks=False, prefetch=pf)
        res[pf] = {v: {k: x for k, x in r.variants[v].metrics.items() if not k.startswith("denoise_ms")}
                   for v in r.variants}
    assert res[True] == res[False]
    assert res[True]["none"]["features_per_frame"] > 0
