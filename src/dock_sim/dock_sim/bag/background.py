"""A split bag written from a thread of its own, so taking messages never waits on the disk."""

from __future__ import annotations

import queue
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Union

from dock_sim.bag.writer import SplitWriter, TopicSpec
from dock_sim.errors import BagError

if TYPE_CHECKING:
    from rosbags.rosbag2.metadata import Metadata
    from rosbags.typesys.store import Typestore

# Messages as (topic index, bag timestamp in ns, serialized CDR bytes).
Batch = list[tuple[int, int, bytes]]
_Item = Union[Batch, TopicSpec, None]
# How often an idle writer checks whether the open split is due to close.
_IDLE_S = 0.05


class BackgroundWriter:
    """Feeds a SplitWriter through an unbounded queue, in a thread that owns it.

    The caller queues topics and batches of messages and never blocks on storage: closing a
    split takes 10-30 ms, which at 20k msg/s would overflow a DDS reader queue of depth 1000
    if the taking thread did it. A slow disk grows the queue instead of losing messages.

    Raises:
        BagError: the bag's first split cannot be opened.
    """

    def __init__(self, path: Path, *, storage: str, split_duration: float,
                 typestore: Typestore | None = None) -> None:
        self.path = path
        self._queue: queue.SimpleQueue[_Item] = queue.SimpleQueue()
        self._topics: list[TopicSpec] = []
        self._queued = 0
        self._written = 0
        self._splits = 0
        self._error: BagError | None = None
        self._metadata: Metadata | None = None
        self._ready = threading.Event()
        self._thread = threading.Thread(
            target=self._run, args=(path, storage, split_duration, typestore),
            name='bag_writer', daemon=True)
        self._thread.start()
        self._ready.wait()
        if self._error is not None:
            self._thread.join()
            raise self._error

    @property
    def backlog(self) -> int:
        """Messages queued but not yet written."""
        return self._queued - self._written

    @property
    def closed_splits(self) -> int:
        return self._splits

    @property
    def error(self) -> BagError | None:
        """Why the writer thread stopped early, if it did."""
        return self._error

    def add_topic(self, spec: TopicSpec) -> int:
        """Queue a new topic; its messages may be queued right away.

        Returns:
            The topic index for `put`.
        """
        self._topics.append(spec)
        self._queue.put(spec)
        return len(self._topics) - 1

    def put(self, batch: Batch) -> None:
        """Queue messages; the list is handed over and must not be changed afterwards."""
        self._queued += len(batch)
        self._queue.put(batch)

    def close(self, timeout: float = 60.0) -> Metadata:
        """Write everything queued, close the bag and stop the thread.

        Returns:
            The bag's final metadata.

        Raises:
            BagError: writing failed, or did not finish within the timeout.
        """
        self._queue.put(None)
        self._thread.join(timeout)
        if self._error is not None:
            raise self._error
        if self._thread.is_alive():
            raise BagError(f'bag {self.path}: writing the last {self.backlog} messages took '
                           f'longer than {timeout:g} s')
        if self._metadata is None:
            raise BagError(f'bag {self.path}: the writer thread died; see the traceback above')
        return self._metadata

    def _run(self, path: Path, storage: str, split_duration: float,
             typestore: Typestore | None) -> None:
        try:
            writer = SplitWriter(path, storage=storage, split_duration=split_duration,
                                 typestore=typestore)
        except BagError as err:
            self._error = err
            return
        finally:
            self._ready.set()
        try:
            self._drain(writer)
            self._metadata = writer.close()
        except BagError as err:
            self._error = err
            writer.abort()

    def _drain(self, writer: SplitWriter) -> None:
        get = self._queue.get
        while True:
            try:
                item = get(timeout=_IDLE_S)
            except queue.Empty:
                item = []
            if item is None:
                return
            if isinstance(item, TopicSpec):
                writer.add_topic(item)
                continue
            write = writer.write
            for topic, stamp, data in item:
                write(topic, stamp, data)
            self._written += len(item)
            if writer.maybe_split():
                self._splits = writer.closed_splits
