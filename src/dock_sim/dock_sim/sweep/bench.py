"""Sweep throughput: cases per second on 1 and on 2 local workers, and the speedup."""

from __future__ import annotations

import concurrent.futures as cf
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

from dock_sim.sweep.journal import Journal
from dock_sim.sweep.runner import execute, local_pool
from dock_sim.sweep.spec import SweepSpec, parse_spec


class SweepBench(NamedTuple):
    """Steady-state sweep throughput (pool start-up excluded)."""

    cases: int
    duration: float        # simulated seconds per case
    rate_1: float          # cases/s, 1 worker
    rate_2: float          # cases/s, 2 workers
    speedup: float         # rate_2 / rate_1 (2.0 would be perfect on 2 free cores)


def bench_spec(cases: int = 16, duration: float = 1.0, seed: int = 0) -> SweepSpec:
    """An APAS-envelope Monte Carlo of `cases` runs of `duration` simulated seconds."""
    return parse_spec({
        'sweep': 'bench', 'method': 'monte_carlo', 'samples': cases, 'seed': seed,
        'fixed': {'duration': duration},
        'axes': {'relative_velocity': {'min': 0.08, 'max': 0.18},
                 'lateral_offset': {'min': -0.16, 'max': 0.16},
                 'pitch_deg': {'min': -3.0, 'max': 3.0}},
    }, source='<bench>')


def measure_rate(spec: SweepSpec, workers: int) -> float:
    """Cases per second running every case of `spec` on a warm pool of `workers` processes."""
    with tempfile.TemporaryDirectory(prefix='dock_sim_bench_') as tmp:
        with Journal.open(Path(tmp), spec_hash=spec.hash, cases=len(spec.cases),
                          name=spec.name) as journal:
            with local_pool(workers) as (pool, slots, _):
                # Start every worker and import the core before the clock starts.
                cf.wait([pool.submit(_warm, 0.2) for _ in range(slots)])
                start = time.perf_counter()
                progress = execute(spec, journal, pool, slots)
                elapsed = time.perf_counter() - start
    return progress.computed / elapsed


def bench_sweep(cases: int = 16, duration: float = 1.0) -> SweepBench:
    """Measure sweep throughput with 1 and with 2 workers on the same cases."""
    spec = bench_spec(cases, duration)
    one = measure_rate(spec, 1)
    two = measure_rate(spec, 2)
    return SweepBench(cases, duration, one, two, two / one)


def _warm(seconds: float) -> None:
    import dock_sim.core.simulation  # noqa: F401 - the import is the warm-up

    time.sleep(seconds)  # long enough that each worker takes one warm-up task


if __name__ == '__main__':
    result = bench_sweep()
    print(f'{result.cases} cases of {result.duration:g} s: {result.rate_1:.2f} cases/s on 1 '
          f'worker, {result.rate_2:.2f} on 2, speedup {result.speedup:.2f}')
