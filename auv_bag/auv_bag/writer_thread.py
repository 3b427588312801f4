"""A BagWriter on its own thread, fed through a queue bounded in memory.

The recorder's DDS thread only appends to the queue, so a slow disk (a full chunk being
compressed, a flush, an fsync) never keeps it from taking messages off DDS. When the
queue holds ``limit_bytes`` of message data, or writing has stopped (``error``: the
disk is full, an I/O error), ``put`` refuses the message and returns False: the caller
counts it as lost; nothing waits. Topics and metadata records travel
through the same queue, so they reach the file in the order they were given.

Pure: no rclpy.
"""
from __future__ import annotations

import threading
import time
from collections import deque
from typing import Any, Mapping, Sequence

from .writer import BagWriter

FLUSH_PERIOD_S = 0.5    # a chunk is never older than this on disk: what a SIGKILL loses
POLL_S = 0.01           # how often the writer thread looks at the queue
_TOPIC, _MESSAGE, _METADATA = range(3)


class ThreadedBagWriter:
    """``add_topic`` / ``put`` / ``add_metadata`` from one thread, written by another.

    Topics are named by a key of the caller's choice (its topic name); ``error`` holds
    the exception that stopped the writer thread (disk full, ...), else None.
    """

    def __init__(self, writer: BagWriter, limit_bytes: int,
                 flush_period_s: float = FLUSH_PERIOD_S) -> None:
        self.writer = writer
        self.limit_bytes = limit_bytes
        self.error: BaseException | None = None
        self._flush_period_s = flush_period_s
        self._queue: deque[tuple[Any, ...]] = deque()
        self._queued_bytes = 0
        self.peak_bytes = 0             # the most message data the queue held at once
        self._cond = threading.Condition()
        self._stopping = False
        self._channels: dict[str, int] = {}
        self._thread = threading.Thread(target=self._run, name='bag-writer', daemon=True)
        self._thread.start()

    # --- producer side (the DDS thread) -----------------------------------------------------
    def add_topic(self, key: str, type_name: str, offered_qos: Sequence[Mapping[str, Any]],
                  type_hash: str | None) -> None:
        self._append((_TOPIC, key, type_name, list(offered_qos), type_hash))

    def add_metadata(self, name: str, record: Mapping[str, str]) -> None:
        self._append((_METADATA, name, dict(record)))

    def put(self, key: str, data: bytes, log_time_ns: int, publish_time_ns: int) -> bool:
        """Queue one message; False (nothing queued) if the queue is at its limit or the
        writer has stopped (``error``). Nothing waits and nothing is woken: the writer
        thread looks at the queue every POLL_S, so the DDS thread's cost per message is
        one lock and one append."""
        size = len(data)
        with self._cond:
            if self.error is not None or self._queued_bytes + size > self.limit_bytes:
                return False
            self._queue.append((_MESSAGE, key, data, log_time_ns, publish_time_ns))
            self._queued_bytes += size
            if self._queued_bytes > self.peak_bytes:
                self.peak_bytes = self._queued_bytes
        return True

    def _append(self, item: tuple[Any, ...]) -> None:
        with self._cond:
            self._queue.append(item)

    @property
    def queued_bytes(self) -> int:
        return self._queued_bytes

    # --- consumer side ----------------------------------------------------------------------
    def _run(self) -> None:
        next_flush = time.monotonic() + self._flush_period_s
        while True:
            with self._cond:
                if not self._queue and not self._stopping:
                    self._cond.wait(POLL_S)
                batch = list(self._queue)
                self._queue.clear()
                stopping = self._stopping
            try:
                self._write(batch)
                if time.monotonic() >= next_flush:
                    self.writer.flush()
                    next_flush = time.monotonic() + self._flush_period_s
            except BaseException as exc:        # noqa: BLE001 - handed to the DDS thread
                with self._cond:
                    self.error = exc
                    self._queue.clear()
                    self._queued_bytes = 0
                return
            if stopping and not batch:
                return

    def _write(self, batch: list[tuple[Any, ...]]) -> None:
        freed = 0
        write = self.writer.write
        channels = self._channels
        for item in batch:
            kind = item[0]
            if kind == _MESSAGE:
                write(channels[item[1]], item[2], item[3], item[4])
                freed += len(item[2])
            elif kind == _TOPIC:
                channels[item[1]] = self.writer.add_topic(item[1], item[2], item[3], item[4])
            else:
                self.writer.add_run_metadata(item[1], item[2])
        if freed:
            with self._cond:
                self._queued_bytes -= freed

    # --- end --------------------------------------------------------------------------------
    def stop(self, timeout_s: float = 60.0) -> None:
        """Write what is queued and end the writer thread (the file stays open: after
        this, ``writer.message_counts`` is what was handed to the file). Idempotent."""
        with self._cond:
            self._stopping = True
            self._cond.notify()
        self._thread.join(timeout_s)
        if self._thread.is_alive():
            raise TimeoutError(f'bag writer still busy after {timeout_s} s')

    def close(self, final_records: Mapping[str, Mapping[str, str]] | None = None,
              custom_data: Mapping[str, str] | None = None, timeout_s: float = 60.0) -> None:
        """``stop``, then finish the bag (``BagWriter.close``: the final records and
        metadata.yaml's custom data, with the room kept for them even after writing
        stopped); re-raises the first error of the writer thread or the close."""
        self.stop(timeout_s)
        try:
            self.writer.close(final_records, custom_data)
        except BaseException:
            if self.error is None:
                raise
        if self.error is not None:
            raise self.error


__all__ = ['FLUSH_PERIOD_S', 'ThreadedBagWriter']
