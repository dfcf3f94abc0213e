"""Overlap the denoiser with the rest of the pipeline: ``fn`` runs in a worker thread, ahead.

The runner reads and tone-maps frame k+1 and tracks frame k in the main thread while a worker
thread denoises frame k+1. onnxruntime, OpenCV and numpy release the GIL, so on two cores the two
threads overlap (``bench/tio_speed.py --prefetch`` times the runner with and without it):

    for item, result in lookahead_map(denoise, frames(), depth=1):
        track(item, result)

``fn`` runs on one worker thread, strictly in the order of the items, so a stateful ``fn`` sees
the same sequence as without the thread and the results are identical; the items themselves are
produced in the caller's thread (a reader or tone mapper with state stays in one thread). An
exception in ``fn`` is raised in the consumer where its result would have come; an exception in
the items' iterator is raised after the results of the items it produced before. Closing the
generator early (an error in the consumer, Ctrl-C, ``break`` followed by ``close()``) cancels the
queued calls and waits for the running one.
"""

from __future__ import annotations

from collections import deque
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Callable, Iterable, Iterator


def lookahead_map(fn: Callable[[Any], Any], items: Iterable[Any], depth: int = 1) -> Iterator[tuple[Any, Any]]:
    """Yield ``(item, fn(item))`` in order, with ``fn`` of up to ``depth`` later items already running."""
    if int(depth) < 1:
        raise ValueError(f"lookahead depth must be >= 1, got {depth}")
    ex = ThreadPoolExecutor(max_workers=1, thread_name_prefix="harness-lookahead")
    pending: deque = deque()
    source = iter(items)
    try:
        while True:
            try:
                item = next(source)
            except StopIteration:
                break
            except BaseException:
                # The source failed (a corrupt frame, Ctrl-C while reading): hand out the items it
                # already produced, then raise, so nothing read before the failure is lost.
                while pending:
                    first, fut = pending.popleft()
                    yield first, fut.result()
                raise
            pending.append((item, ex.submit(fn, item)))
            if len(pending) > depth:
                first, fut = pending.popleft()
                yield first, fut.result()
        while pending:
            first, fut = pending.popleft()
            yield first, fut.result()
    finally:
        for _, fut in pending:
            fut.cancel()
        ex.shutdown(wait=True)
