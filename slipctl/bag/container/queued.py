"""A bag written by a thread of its own, fed from a queue: the recorder's writing side.

The recorder node's subscription callbacks only append ``(topic, bytes, log time,
publish time)`` to a queue; :class:`QueuedWriter`'s thread moves the queue into a
:class:`slipctl.bag.container.writer.BagWriter` (compression happens there), wakes every
``wake_period`` [s] or once ``wake_batch`` messages wait, and finishes the chunk in
progress at least every ``flush_period`` [s] (0: only when the chunk is full).  A write
that fails (a full disk) stops recording: one error line through ``on_error``, the queue
dropped, every later message ignored, the file closed as it is (every chunk written
before stays readable, :class:`slipctl.bag.container.reader.BagReader`).  No ROS here.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable, Sequence

from slipctl.bag.container.writer import BagWriter, QosProfile

#: The writer thread wakes this often [s], or when this many messages are queued.
WAKE_PERIOD = 0.03
WAKE_BATCH = 512
#: Messages written under the lock at a time (so a new topic can get in between).
WRITE_BATCH = 1000


class QueuedWriter:
    """``writer`` fed from a queue by a thread of its own (module docstring).

    Parameters
    ----------
    writer : the bag being written (owned from now on: :meth:`close` closes it).
    flush_period : finish the chunk in progress at least this often [s] (0: when full);
        settable.
    on_error : called once with the line that says recording stopped.
    """

    def __init__(self, writer: BagWriter, flush_period: float,
                 on_error: Callable[[str], None]) -> None:
        self.writer = writer
        self.flush_period = float(flush_period)
        self._on_error = on_error
        #: The write error that stopped recording (None while recording works).
        self.error: OSError | None = None
        self.failed = threading.Event()
        self._queue: deque[tuple[str, bytes, int, int]] = deque()
        self._wake, self._stop = threading.Event(), threading.Event()
        self._lock = threading.Lock()
        self._dirty, self._last_flush = False, time.monotonic()
        self._closed = False
        self._thread = threading.Thread(target=self._drain, name="bag-writer", daemon=True)
        self._thread.start()

    def add_topic(self, topic: str, type_name: str, offers: Sequence[QosProfile]) -> bool:
        """Declare ``topic`` of ``type_name`` with its publishers' QoS ``offers``; False
        when recording has stopped (or stops now, the write failing)."""
        if self.failed.is_set():
            return False
        try:
            with self._lock:
                self.writer.add_topic(topic, type_name, list(offers))
        except OSError as exc:
            self.fail(exc)
            return False
        return True

    def callback(self, topic: str) -> Callable[[bytes], None]:
        """The subscription callback of ``topic``: queue each message, stamped with the
        time it is received [ns] as both its log and its publish time."""
        queue = self._queue
        put, wake, failed = queue.append, self._wake.set, self.failed.is_set

        def on_message(data: bytes) -> None:
            if failed():
                return  # recording stopped: the writer failed
            now = time.time_ns()
            put((topic, data, now, now))
            # the writer wakes by itself every WAKE_PERIOD; waking it per message cost
            # the main thread 20-28 % in cross-core hand-offs (docs/BENCHMARKS.md)
            if len(queue) >= WAKE_BATCH:
                wake()

        return on_message

    def fail(self, exc: OSError) -> None:
        """Stop recording after a failed write: one error line, nothing more written."""
        if self.failed.is_set():
            return
        self.error = exc
        self.failed.set()
        self._queue.clear()
        self._on_error(
            f"recording stopped: writing {self.writer.path} failed ({exc.strerror or exc}); "
            f"the {self.writer.message_count} messages written before are readable "
            "(slipctl bag info); later messages are dropped")

    def _drain(self) -> None:
        """The thread: moves queued messages into the bag until closed."""
        try:
            while not self._drain_once():
                pass
        except OSError as exc:
            self.fail(exc)

    def _drain_once(self) -> bool:
        """One wake-up: write what is queued, flush when due; whether to stop."""
        self._wake.wait(WAKE_PERIOD)
        self._wake.clear()
        queue, write = self._queue, self.writer.write
        while queue:
            with self._lock:
                for _ in range(min(len(queue), WRITE_BATCH)):
                    write(*queue.popleft())
            self._dirty = True
        period = self.flush_period
        if period > 0.0 and self._dirty and time.monotonic() - self._last_flush >= period:
            with self._lock:
                self.writer.flush()
            self._dirty, self._last_flush = False, time.monotonic()
        return self._stop.is_set() and not queue

    def close(self) -> str | None:
        """Write what is queued and finish the bag (summary, metadata), or leave it as it
        is after a failure; the line that says what was written (None: closed before)."""
        if self._closed:
            return None
        self._closed = True
        self._stop.set()
        self._wake.set()
        self._thread.join()
        writer = self.writer
        if self.error is None:
            try:
                writer.close()
            except OSError as exc:
                self.fail(exc)
        if self.error is not None:
            writer.abort()
            return (f"recording failed ({self.error.strerror or self.error}); "
                    f"{writer.message_count} messages written to {writer.path} before the "
                    "failure (no summary: readers rebuild it by scanning)")
        return (f"{writer.message_count} messages on {len(writer.topics)} topics -> "
                f"{writer.path}")
