"""The sweep row: cases per second of `dock-sim sweep` on 2 local workers against 2 x 1 worker.

The ceiling is perfect scaling: twice what one worker does on the same cases (an APAS-envelope
Monte Carlo, `dock_sim.sweep.bench.bench_spec`). Pools are warm before the clock starts; the
journal's fsync per case is timed, as a sweep pays it. Both sides are measured in turn and
repeated, and the best of each counts: on a shared machine noise only ever slows a run down.
"""

from __future__ import annotations

import statistics

from dock_sim.bench.registry import BenchOptions, CaseResult, RowResult, status_of, summarise
from dock_sim.sweep.bench import bench_spec, measure_rate

ROW = 'sweep'
CASES, DURATION_S = 16, 1.0            # about 2 s of CPU per measurement at ~0.1 s a case
SMOKE_CASES, SMOKE_DURATION_S = 2, 0.05
# 2 workers on 2 cores: at least 1.5 x one worker (pool hand-off and fsync are the losses).
TARGET = {'speedup': 1.5}


def run(options: BenchOptions) -> RowResult:
    """Measure 1-worker and 2-worker throughput on the same sweep; see the module docstring."""
    cases, duration = (SMOKE_CASES, SMOKE_DURATION_S) if options.smoke else (CASES, DURATION_S)
    repeats = 1 if options.smoke else options.repeats
    spec = bench_spec(cases, duration)
    one: list[float] = []
    two: list[float] = []
    for repeat in range(repeats):
        # Alternate the order, so neither side always runs on a machine the other warmed.
        for workers in ((1, 2) if repeat % 2 == 0 else (2, 1)):
            (one if workers == 1 else two).append(measure_rate(spec, workers))
    rate_1, rate_2 = max(one), max(two)
    ceiling = 2.0 * rate_1
    metrics = {'cases_per_s_1': rate_1, 'cases_per_s_2': rate_2, 'speedup': rate_2 / rate_1,
               'ratio': rate_2 / ceiling}
    result = CaseResult(
        case=f'monte_carlo/{cases}x{duration:g}s', measured=rate_2, ceiling=ceiling,
        ratio=rate_2 / ceiling, median_measured=statistics.median(two),
        median_ceiling=2.0 * statistics.median(one), metrics=metrics,
        status=status_of(metrics, TARGET, smoke=options.smoke))
    settings = {'cases': cases, 'duration_s': duration, 'repeats': repeats,
                'workers': [1, 2], 'time_step_s': spec.cases[0].params_dict()['time_step']}
    return summarise(ROW, 'cases/s', TARGET, [result], settings, smoke=options.smoke)
