"""Decode benchmark: the vectorised WrenchStamped path against rosbags' deserializer."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np
from rosbags.typesys.store import Typestore

from dock_interfaces_py import names
from dock_sim.analysis.bagfile import STORAGE_SUFFIXES, Bag
from dock_sim.analysis.cdr import decode_wrenches, decode_wrenches_reference, encode_wrenches

TOPIC = '/bench/' + names.WRENCH_TOPIC


class DecodeBench(NamedTuple):
    """Seconds spent on each stage for `messages` WrenchStamped of one bag."""

    messages: int
    storage: str
    read_s: float            # open the bag and take every raw message out of rosbags
    fast_decode_s: float     # decode_wrenches on those raw messages
    reference_decode_s: float  # rosbags deserialize_cdr, one message at a time
    identical: bool          # both paths gave the same columns, bit for bit

    def rates(self) -> dict[str, float]:
        """Messages per second: decode alone, and end to end (read plus decode)."""
        n = self.messages
        return {'fast_decode': n / self.fast_decode_s,
                'reference_decode': n / self.reference_decode_s,
                'fast_end_to_end': n / (self.read_s + self.fast_decode_s),
                'reference_end_to_end': n / (self.read_s + self.reference_decode_s)}

    def lines(self) -> list[str]:
        r = self.rates()
        return [f'{self.messages} WrenchStamped, {self.storage}: read {self.read_s:.2f} s; '
                f'identical: {self.identical}',
                f'  fast path      decode {r["fast_decode"]:12,.0f} msg/s, with read '
                f'{r["fast_end_to_end"]:10,.0f} msg/s',
                f'  rosbags deser. decode {r["reference_decode"]:12,.0f} msg/s, with read '
                f'{r["reference_end_to_end"]:10,.0f} msg/s',
                f'  speed-up: decode {r["fast_decode"] / r["reference_decode"]:.0f}x, '
                f'end to end {r["fast_end_to_end"] / r["reference_end_to_end"]:.1f}x']


def write_bench_bag(path: Path, messages: int, storage: str = 'mcap', seed: int = 0) -> Path:
    """A bag of `messages` WrenchStamped at 1 kHz sim time with random forces."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    rng = np.random.default_rng(seed)
    stamp = np.arange(messages, dtype=np.int64) * 1_000_000
    raws = encode_wrenches(stamp, rng.normal(0.0, 1e3, (messages, 3)),
                           rng.normal(0.0, 1e2, (messages, 3)), names.PORT_FRAME)
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        conn = writer.add_connection(TOPIC, names.WRENCH_TYPE,
                                     typestore=get_typestore(Stores.ROS2_JAZZY))
        base = 1_700_000_000_000_000_000
        for i, raw in enumerate(raws):
            writer.write(conn, base + i * 20_000, raw)
    return path


class ReadBack(NamedTuple):
    """The raw messages of a bench bag as read back, and how long reading took."""

    log_times: list[int]
    raws: list[bytes]
    typestore: Typestore  # the bag's, for the reference decoder
    read_s: float         # open the bag and take every raw message out of rosbags


def read_bench_bag(messages: int, storage: str = 'mcap',
                   workdir: Path | None = None) -> ReadBack:
    """Write a bench bag of `messages` WrenchStamped in a temporary directory below `workdir`
    and time reading its raw messages back; the bag is removed afterwards."""
    with tempfile.TemporaryDirectory(dir=workdir, prefix='dock_bench_') as tmp:
        path = write_bench_bag(Path(tmp) / 'bag', messages, storage)
        start = time.perf_counter()
        with Bag(path) as bag:
            log_times, raws = bag.collect([TOPIC])[TOPIC]
            typestore = bag.typestore
        read_s = time.perf_counter() - start
    return ReadBack(log_times, raws, typestore, read_s)


def benchmark_decode(messages: int = 1_000_000, storage: str = 'mcap',
                     workdir: Path | None = None) -> DecodeBench:
    """Write a bag of `messages` WrenchStamped, read it back, and time both decode paths."""
    if storage not in STORAGE_SUFFIXES.values():
        kinds = sorted(STORAGE_SUFFIXES.values())
        raise ValueError(f'storage {storage!r}: expected one of {kinds}')
    read_back = read_bench_bag(messages, storage, workdir)
    raws, log_times = read_back.raws, read_back.log_times
    start = time.perf_counter()
    fast = decode_wrenches(raws, log_times, TOPIC)
    fast_s = time.perf_counter() - start
    start = time.perf_counter()
    reference = decode_wrenches_reference(raws, log_times, read_back.typestore, TOPIC)
    reference_s = time.perf_counter() - start
    same = all(np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b  # type: ignore
               for a, b in zip(fast, reference))
    return DecodeBench(messages, storage, read_back.read_s, fast_s, reference_s, same)


if __name__ == '__main__':
    import sys

    count = int(float(sys.argv[1])) if len(sys.argv) > 1 else 1_000_000
    for kind in sys.argv[2:] or ['mcap', 'sqlite3']:
        print('\n'.join(benchmark_decode(count, kind).lines()))
