"""Background prefetch: run a (window / batch) iterator in a thread, a bounded queue ahead.

PNG decoding and `cv2.resize` release the GIL, so a producer thread overlaps loading with the
training or adaptation step on a 2-core machine. Exceptions in the producer are re-raised in
the consumer, in order; closing the consumer (or breaking out of the loop) stops the thread.
"""

from __future__ import annotations

import queue
import threading
from typing import Iterable, Iterator, TypeVar

T = TypeVar("T")
_END = object()


class Prefetcher(Iterator[T]):
    """Iterates `iterable` in a daemon thread, at most `buffer` items ahead.

    Usable as an iterator and as a context manager (`with prefetch(it) as batches: ...`).
    """

    def __init__(self, iterable: Iterable[T], buffer: int = 2):
        if buffer < 1:
            raise ValueError(f"buffer must be >= 1, got {buffer}")
        self._queue: queue.Queue = queue.Queue(maxsize=buffer)
        self._stop = threading.Event()
        self._done = False
        self._thread = threading.Thread(target=self._run, args=(iter(iterable),), daemon=True, name="jaxvo-prefetch")
        self._thread.start()

    def _put(self, item) -> bool:
        while not self._stop.is_set():
            try:
                self._queue.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def _run(self, it: Iterator[T]) -> None:
        try:
            for item in it:
                if not self._put((item, None)):
                    return
        except BaseException as e:  # handed to the consumer
            self._put((_END, e))
            return
        self._put((_END, None))

    def __next__(self) -> T:
        if self._done:
            raise StopIteration
        item, err = self._queue.get()
        if item is _END:
            self._done = True
            self._thread.join()
            if err is not None:
                raise err
            raise StopIteration
        return item

    def close(self) -> None:
        """Stops the producer thread and drops buffered items."""
        self._stop.set()
        self._done = True
        while True:
            try:
                self._queue.get_nowait()
            except queue.Empty:
                break
        self._thread.join(timeout=5)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        self._stop.set()


def prefetch(iterable: Iterable[T], buffer: int = 2) -> Prefetcher[T]:
    """Wraps `iterable` so that its next `buffer` items are produced in a background thread."""
    return Prefetcher(iterable, buffer)
