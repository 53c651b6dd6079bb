"""WrenchStamped from raw CDR: a vectorised numpy fast path and a rosbags reference path."""

from __future__ import annotations

import operator
from collections.abc import Sequence
from typing import NamedTuple, NoReturn

import numpy as np
from numpy.typing import NDArray

from dock_sim.cdr import (FRAME_ID_LENGTH_OFFSET, FRAME_ID_OFFSET, LITTLE_ENDIAN,
                          STAMP_NANOSEC_OFFSET, STAMP_SEC_OFFSET, WRENCH_FLOATS_SIZE,
                          wrench_floats_offset)
from dock_sim.errors import BagError

# The layout of WrenchStamped is dock_sim.cdr's: a message's encapsulation gives its byte order,
# and the length of its frame_id where its six doubles start.


class WrenchColumns(NamedTuple):
    """The WrenchStamped messages of one topic, in bag order, as columns."""

    log_time: NDArray[np.int64]     # recorder receive time, ns since the epoch
    stamp: NDArray[np.int64]        # header.stamp as ns (sim time for dock/wrench)
    frame_ids: tuple[str, ...]      # distinct header.frame_id values
    frame_index: NDArray[np.intp]   # per message, an index into frame_ids
    force: NDArray[np.float64]      # (n, 3), N
    torque: NDArray[np.float64]     # (n, 3), N m

    def __len__(self) -> int:
        return int(self.stamp.shape[0])

    @property
    def time(self) -> NDArray[np.float64]:
        """Header stamps in seconds."""
        return self.stamp.astype(np.float64) * 1e-9

    def frame_id(self, i: int) -> str:
        return self.frame_ids[int(self.frame_index[i])]

    def rows(self, start: int, stop: int) -> WrenchColumns:
        """Messages start..stop-1 (views, not copies)."""
        return WrenchColumns(self.log_time[start:stop], self.stamp[start:stop], self.frame_ids,
                             self.frame_index[start:stop], self.force[start:stop],
                             self.torque[start:stop])


def empty_columns() -> WrenchColumns:
    return WrenchColumns(np.zeros(0, np.int64), np.zeros(0, np.int64), (),
                         np.zeros(0, np.intp), np.zeros((0, 3)), np.zeros((0, 3)))


def _body_dtype(order: str, length: int) -> np.dtype[np.void]:
    """One message of `length` bytes: the fixed head fields at their CDR offsets."""
    return np.dtype({'names': ['encapsulation', 'sec', 'nanosec', 'string_length'],
                     'formats': ['V4', f'{order}i4', f'{order}u4', f'{order}u4'],
                     'offsets': [0, STAMP_SEC_OFFSET, STAMP_NANOSEC_OFFSET,
                                 FRAME_ID_LENGTH_OFFSET],
                     'itemsize': length})


def decode_wrenches(raws: Sequence[bytes], log_times: Sequence[int] | NDArray[np.int64],
                    topic: str = '') -> WrenchColumns:
    """Decode raw WrenchStamped CDR messages without building one object per message.

    Messages are grouped by raw length; each group is one (k, length) byte array read through
    a structured dtype for the head and a strided view for the six doubles, whose offset
    depends on the length of frame_id.

    Raises:
        BagError: a message is not a well-formed WrenchStamped.
    """
    n = len(raws)
    if n == 0:
        return empty_columns()
    lengths = np.fromiter(map(len, raws), dtype=np.int64, count=n)
    stamp = np.empty(n, np.int64)
    frame_index = np.empty(n, np.intp)
    force = np.empty((n, 3), np.float64)
    torque = np.empty((n, 3), np.float64)
    frame_ids: dict[bytes, int] = {}

    same = bool((lengths == lengths[0]).all())
    groups = [(int(lengths[0]), None)] if same else [
        (int(length), np.flatnonzero(lengths == length)) for length in np.unique(lengths)]
    for length, where in groups:
        if length < wrench_floats_offset(1) + WRENCH_FLOATS_SIZE:
            _bad(topic, length, 'shorter than any WrenchStamped')
        if where is None:
            block = np.frombuffer(b''.join(raws), np.uint8).reshape(n, length)
        elif len(where) == 1:
            block = np.frombuffer(raws[int(where[0])], np.uint8).reshape(1, length)
        else:
            picked = operator.itemgetter(*where.tolist())(raws)
            block = np.frombuffer(b''.join(picked), np.uint8).reshape(len(where), length)
        rows = np.arange(n) if where is None else where
        kind = block[:, 1]
        if not ((block[:, 0] == 0) & (kind <= 1)).all():
            _bad(topic, length, 'unknown CDR encapsulation (expected CDR_LE or CDR_BE)')
        endians = np.unique(kind)
        for endian in endians:
            sub = np.flatnonzero(kind == endian) if len(endians) > 1 else None
            part = block if sub is None else block[sub]
            order = '<' if endian == LITTLE_ENDIAN else '>'
            head = part.view(_body_dtype(order, length)).reshape(-1)
            slen = head['string_length'].astype(np.int64)
            body_offset = wrench_floats_offset(slen)
            if ((slen < 1) | (body_offset + WRENCH_FLOATS_SIZE > length)).any():
                _bad(topic, length, 'frame_id length does not fit the message length')
            dest = rows if sub is None else rows[sub]
            stamp[dest] = head['sec'].astype(np.int64) * 1_000_000_000 + head['nanosec']
            for offset in np.unique(body_offset):
                at = np.flatnonzero(body_offset == offset)
                # Same padded frame_id length: the doubles sit at one offset in every row.
                rows_at = part if len(at) == len(part) else part[at]
                values = rows_at[:, offset:offset + WRENCH_FLOATS_SIZE].view(f'{order}f8')
                force[dest[at]] = values[:, :3]
                torque[dest[at]] = values[:, 3:]
            for size in np.unique(slen):
                same_size = np.flatnonzero(slen == size)
                text = part[same_size, FRAME_ID_OFFSET:FRAME_ID_OFFSET + int(size)]
                if (text[:, -1] != 0).any():
                    _bad(topic, length, 'frame_id is not NUL-terminated')
                frame_index[dest[same_size]] = _frame_codes(text[:, :-1], frame_ids)
    # Number the frame ids in order of first appearance, as the reference path does.
    found = list(frame_ids)
    first = [int(np.argmax(frame_index == code)) for code in range(len(found))]
    by_first = sorted(range(len(found)), key=first.__getitem__)
    renumber = np.empty(len(found), np.intp)
    renumber[by_first] = np.arange(len(found))
    names = tuple(found[code].decode('utf-8', errors='replace') for code in by_first)
    return WrenchColumns(np.asarray(log_times, np.int64).reshape(n), stamp, names,
                         renumber[frame_index], force, torque)


def _frame_codes(text: NDArray[np.uint8], frame_ids: dict[bytes, int]) -> NDArray[np.intp]:
    """Code each row's frame_id bytes, numbering new ids into `frame_ids`.

    A topic carries one frame id or a few, so peel off the rows equal to the first remaining
    one until none are left; that is linear, where sorting the rows is not.
    """
    codes = np.empty(text.shape[0], np.intp)
    left = np.arange(text.shape[0])
    while left.size:
        if len(frame_ids) > 64:  # many distinct ids: sort them once instead
            unique, inverse = np.unique(text[left], axis=0, return_inverse=True)
            found = [frame_ids.setdefault(row.tobytes(), len(frame_ids)) for row in unique]
            codes[left] = np.asarray(found, np.intp)[inverse.reshape(-1)]
            break
        first = text[left[0]]
        same = (text[left] == first).all(axis=1)
        codes[left[same]] = frame_ids.setdefault(first.tobytes(), len(frame_ids))
        left = left[~same]
    return codes


def _bad(topic: str, length: int, why: str) -> NoReturn:
    where = f' on {topic}' if topic else ''
    raise BagError(f'malformed WrenchStamped{where} ({length} bytes): {why}')


def decode_wrenches_reference(raws: Sequence[bytes],
                              log_times: Sequence[int] | NDArray[np.int64],
                              typestore: object, topic: str = '') -> WrenchColumns:
    """Decode the same messages one by one through rosbags' deserializer (the slow path).

    Raises:
        BagError: rosbags cannot deserialize a message.
    """
    from rosbags.serde import SerdeError

    n = len(raws)
    stamp = np.empty(n, np.int64)
    frame_index = np.empty(n, np.intp)
    force = np.empty((n, 3), np.float64)
    torque = np.empty((n, 3), np.float64)
    frame_ids: dict[str, int] = {}
    deserialize = typestore.deserialize_cdr  # type: ignore[attr-defined]
    for i, raw in enumerate(raws):
        try:
            msg = deserialize(raw, 'geometry_msgs/msg/WrenchStamped')
        except (SerdeError, ValueError, IndexError) as err:
            raise BagError(f'malformed WrenchStamped on {topic or "?"} (message {i}): '
                           f'{err}') from None
        header, wrench = msg.header, msg.wrench
        stamp[i] = header.stamp.sec * 1_000_000_000 + header.stamp.nanosec
        frame_index[i] = frame_ids.setdefault(header.frame_id, len(frame_ids))
        f, m = wrench.force, wrench.torque
        force[i] = (f.x, f.y, f.z)
        torque[i] = (m.x, m.y, m.z)
    return WrenchColumns(np.asarray(log_times, np.int64).reshape(n), stamp, tuple(frame_ids),
                         frame_index, force, torque)


def encode_wrenches(stamp: NDArray[np.int64], force: NDArray[np.float64],
                    torque: NDArray[np.float64], frame_id: str) -> list[bytes]:
    """Little-endian CDR WrenchStamped messages, built in bulk (for benchmarks and tests)."""
    n = int(stamp.shape[0])
    text = frame_id.encode() + b'\0'
    body_offset = wrench_floats_offset(len(text))
    length = body_offset + WRENCH_FLOATS_SIZE
    block = np.zeros((n, length), np.uint8)
    block[:, 1] = LITTLE_ENDIAN
    head = block.view(_body_dtype('<', length)).reshape(-1)
    head['sec'] = stamp // 1_000_000_000
    head['nanosec'] = stamp % 1_000_000_000
    head['string_length'] = len(text)
    block[:, FRAME_ID_OFFSET:FRAME_ID_OFFSET + len(text)] = np.frombuffer(text, np.uint8)
    values = np.concatenate([force, torque], axis=1).astype('<f8')
    block[:, body_offset:] = values.view(np.uint8).reshape(n, WRENCH_FLOATS_SIZE)
    flat = block.tobytes()
    return [flat[i * length:(i + 1) * length] for i in range(n)]
