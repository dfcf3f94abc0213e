"""lookahead_map: order kept, fn runs ahead on one worker thread, errors reach the consumer, an
early close stops the work; the runner gives the same numbers with and without it."""

from __future__ import annotations

import threading
import time

import pytest

from harness.prefetch import lookahead_map


def test_results_in_order_fn_in_one_worker_thread_running_ahead():
    threads, started = set(), []

    def fn(x):
        threads.add(threading.get_ident())
        started.append(x)
        time.sleep(0.01)
        return x * x

    out = []
    for item, res in lookahead_map(fn, range(12), depth=2):
        if item == 0:
            time.sleep(0.1)  # the consumer is slow: the worker has the next items under way
            assert len(started) >= 2
        out.append((item, res))
    assert out == [(i, i * i) for i in range(12)]
    assert started == list(range(12)) and len(threads) == 1 and threading.get_ident() not in threads


def test_items_are_produced_in_the_callers_thread():
    seen = []

    def items():
        for i in range(5):
            seen.append(threading.get_ident())
            yield i

    assert [r for _, r in lookahead_map(lambda x: -x, items())] == [0, -1, -2, -3, -4]
    assert set(seen) == {threading.get_ident()}


def test_fn_error_is_raised_in_the_consumer_after_earlier_results():
    def fn(x):
        if x == 3:
            raise ValueError("frame 3 is corrupt")
        return x

    got = []
    with pytest.raises(ValueError, match="frame 3 is corrupt"):
        for _, r in lookahead_map(fn, range(10)):
            got.append(r)
    assert got == [0, 1, 2]


def test_source_error_comes_after_the_items_read_before_it():
    def items():
        yield from range(3)
        raise KeyError("bag chunk 4 is truncated")

    got = []
    with pytest.raises(KeyError, match="truncated"):
        for item, r in lookahead_map(lambda x: x + 10, items(), depth=2):
            got.append((item, r))
    assert got == [(0, 10), (1, 11), (2, 12)]


def test_closing_early_stops_the_work():
    done = []

    def fn(x):
        time.sleep(0.01)
        done.append(x)
        return x

    gen = lookahead_map(fn, range(1000), depth=3)
    for _, r in gen:
        if r == 2:
            break
    gen.close()
    n = len(done)
    time.sleep(0.05)
    assert len(done) == n <= 7  # nothing runs after close; at most depth + 1 ahead of the consumer
    with pytest.raises(ValueError):
        list(lookahead_map(fn, [], depth=0))


def test_runner_same_results_with_and_without_prefetch():
    from harness.datasets.synthetic.sequence import SyntheticSequence
    from harness.runner import run

    res = {}
    for pf in (True, False):
        seq = SyntheticSequence(frames=12, width=160, height=128)
        r = run("tio", seq, variants=["none", "median"], trials=1, sinks=False, prefetch=pf)
        res[pf] = {v: {k: x for k, x in r.variants[v].metrics.items() if not k.startswith("denoise_ms")}
                   for v in r.variants}
    assert res[True] == res[False]
    assert res[True]["none"]["features_per_frame"] > 0
