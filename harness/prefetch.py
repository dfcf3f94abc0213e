"""Run a generator one or more items ahead in a background thread.

The runner prepares frame k+1 (read, tone map, denoise) while the main thread tracks frame k. The
heavy calls on both sides (onnxruntime, OpenCV, numpy) release the GIL, so on two cores the two
overlap: `bench/tio_speed.py --prefetch` measures the gain (bench/README.md).

    with Prefetch(make_items(), depth=2) as items:
        for item in items:
            ...

The producer runs items strictly in order, so stateful steps (a tone mapper's running range) see
the same sequence as without prefetching and the results are identical. An exception in the
producer is raised in the consumer at the point where its item would have come; leaving the
``with`` block early (an error, Ctrl-C, ``break``) stops the producer and closes its generator.
"""

from __future__ import annotations

import queue
import threading
from typing import Any, Iterator

_DONE = object()


class _Raised:
    def __init__(self, exc: BaseException) -> None:
        self.exc = exc


class Prefetch:
    """Iterate ``source`` (an iterator) in a daemon thread, at most ``depth`` items ahead."""

    def __init__(self, source: Iterator[Any], depth: int = 2) -> None:
        if int(depth) < 1:
            raise ValueError(f"prefetch depth must be >= 1, got {depth}")
        self._source = source
        self._q: queue.Queue = queue.Queue(maxsize=int(depth))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._work, name="harness-prefetch", daemon=True)
        self._started = False

    def _put(self, item: Any) -> bool:
        while not self._stop.is_set():
            try:
                self._q.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def _work(self) -> None:
        try:
            for item in self._source:
                if not self._put(item):
                    return
            self._put(_DONE)
        except BaseException as exc:  # noqa: BLE001 - handed to the consumer
            self._put(_Raised(exc))
        finally:
            close = getattr(self._source, "close", None)
            if close is not None:
                try:
                    close()
                except Exception:  # noqa: BLE001
                    pass

    def __enter__(self) -> "Prefetch":
        self._thread.start()
        self._started = True
        return self

    def __iter__(self) -> "Prefetch":
        if not self._started:
            self.__enter__()
        return self

    def __next__(self) -> Any:
        item = self._q.get()
        if item is _DONE:
            self._q.put(_DONE)  # later calls stop too
            raise StopIteration
        if isinstance(item, _Raised):
            raise item.exc
        return item

    def close(self) -> None:
        """Stop the producer and wait for it (it finishes the item it is working on)."""
        self._stop.set()
        if self._started:
            self._thread.join()

    def __exit__(self, *exc: Any) -> None:
        self.close()
