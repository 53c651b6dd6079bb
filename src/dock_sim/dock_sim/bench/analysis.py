"""The analysis row: WrenchStamped decoded per second, the fast path against rosbags.

`dock_sim.analysis.bench` (its `benchmark_decode`) writes a bag of a million WrenchStamped
with random forces and times reading it and both decode paths once. This row takes the same
steps with the same functions, but writes and reads the bag once and then times the two
decoders in turn `--repeats` times, the best of each counting: the vectorised
`decode_wrenches` (measured) and `decode_wrenches_reference`, rosbags' `deserialize_cdr` one
message at a time (the baseline: here the second column is the slower path, and the ratio is
the speed-up). Both must give the same columns, bit for bit. Reading the bag (rosbags, mcap)
is timed once and reported beside them, untargeted, with the end-to-end rates.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from dock_sim.analysis.bench import TOPIC, read_bench_bag
from dock_sim.analysis.cdr import decode_wrenches, decode_wrenches_reference
from dock_sim.errors import BenchError
from dock_sim.bench.registry import BenchOptions, CaseResult, RowResult, status_of, summarise

ROW = 'analysis'
MESSAGES = 1_000_000
SMOKE_MESSAGES = 20_000
STORAGE = 'mcap'
# issue 5: a million messages a second, ten times the rosbags loop.
TARGET = {'msg_per_s': 1e6, 'speedup': 10.0}


def run(options: BenchOptions) -> RowResult:
    """Write one bag, read it, decode it both ways `repeats` times; see the module docstring."""
    messages = SMOKE_MESSAGES if options.smoke else MESSAGES
    repeats = 1 if options.smoke else options.repeats
    fast: list[float] = []
    reference: list[float] = []
    first: dict[str, tuple[object, ...]] = {}  # each decoder's columns, from its first run
    log_times, raws, typestore, read_s = read_bench_bag(messages, STORAGE)
    if len(raws) != messages:
        raise BenchError(f'bench row {ROW!r}: the bag holds {len(raws)} of {messages} messages')
    for repeat in range(repeats):
        for side in (('fast', 'reference') if repeat % 2 == 0 else ('reference', 'fast')):
            start = time.perf_counter()
            if side == 'fast':
                columns = decode_wrenches(raws, log_times, TOPIC)
            else:
                columns = decode_wrenches_reference(raws, log_times, typestore, TOPIC)
            seconds = time.perf_counter() - start
            (fast if side == 'fast' else reference).append(messages / seconds)
            first.setdefault(side, tuple(columns))
        if repeat == 0:
            check_identical(first['fast'], first['reference'])
    measured, baseline = max(fast), max(reference)
    read_rate = messages / read_s
    metrics = {'msg_per_s': measured, 'speedup': measured / baseline, 'ratio': measured / baseline,
               'reference_msg_per_s': baseline, 'read_msg_per_s': read_rate,
               'fast_end_to_end_msg_per_s': 1.0 / (1.0 / read_rate + 1.0 / measured),
               'reference_end_to_end_msg_per_s': 1.0 / (1.0 / read_rate + 1.0 / baseline)}
    case = CaseResult(case=f'wrench_{messages:.0e}/{STORAGE}'.replace('+0', ''),
                      measured=measured, ceiling=baseline, ratio=measured / baseline,
                      median_measured=statistics.median(fast),
                      median_ceiling=statistics.median(reference), metrics=metrics,
                      status=status_of(metrics, TARGET, smoke=options.smoke))
    settings = {'messages': messages, 'storage': STORAGE, 'repeats': repeats,
                'read_s': read_s, 'identical': True,
                'ceiling_is': 'the rosbags deserialize loop (a baseline; ratio = speed-up)'}
    return summarise(ROW, 'msg/s', TARGET, [case], settings, smoke=options.smoke)


def check_identical(fast: tuple[object, ...], reference: tuple[object, ...]) -> None:
    """Both decoders' columns, bit for bit.

    Raises:
        BenchError: they differ.
    """
    for index, (a, b) in enumerate(zip(fast, reference, strict=True)):
        if isinstance(a, np.ndarray) and isinstance(b, np.ndarray):
            same = np.array_equal(a, b)
        else:
            same = a == b
        if not same:
            raise BenchError(f'bench row {ROW!r}: the fast and the reference decoder differ '
                             f'in column {index}')
