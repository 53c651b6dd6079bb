"""The bench rows by name, what each returns, and how PASS and MISS are decided."""

from __future__ import annotations

import importlib
import math
from collections.abc import Mapping, Sequence
from typing import NamedTuple, Protocol, TypedDict

from dock_sim.errors import BenchError

PASS = 'PASS'
MISS = 'MISS'
SMOKE = 'SMOKE'  # a --smoke run: the numbers came out, their size means nothing

# row -> (module in dock_sim.bench, one-line description). A row module defines
# `run(options: BenchOptions) -> RowResult` and loads only when its row runs, so rows that need
# rclpy (physics_node, recorder, demo) can sit beside the ROS-free core row.
ROWS: dict[str, tuple[str, str]] = {
    'core': ('core', 'Simulation.step() per model against a bare pybullet loop'),
    'sweep': ('sweep', 'dock-sim sweep cases/s on 2 local workers against twice 1 worker'),
    'physics_node': ('physics_node', 'physics_node steps/s, publishing every step to a fast '
                                     'subscriber, against the core alone'),
    'recorder': ('recorder', 'lossless WrenchStamped msg/s through recorder_node against a bare '
                             'take loop and rosbags Writer.write'),
    'analysis': ('analysis', 'WrenchStamped decoded per second from a 1e6-message bag, fast '
                             'path against the rosbags deserializer'),
    'demo': ('demo', 'wall time of the full TABLE II dock-sim demo against the core alone on '
                     'the same runs'),
}


class BenchOptions(NamedTuple):
    """What every row is given."""

    smoke: bool    # tiny run: only check that numbers come out
    repeats: int   # measurements of each side; the best counts (noise only ever slows)


class CaseResult(TypedDict):
    """One measured case of a row (a model, a scenario)."""

    case: str
    measured: float            # best rate of the thing measured, in the row's unit
    ceiling: float             # best rate of the bare loop it is compared with
    ratio: float               # measured / ceiling
    median_measured: float
    median_ceiling: float
    metrics: dict[str, float]  # every quantity a target applies to (ratio included)
    status: str                # PASS, MISS or SMOKE


class RowResult(TypedDict):
    """What a row returns: its worst case up front, every case below."""

    row: str
    description: str
    unit: str
    measured: float
    ceiling: float
    ratio: float
    target: dict[str, float]   # metric -> the least value that passes
    target_max: dict[str, float]  # metric -> the largest value that passes (demo: wall_s)
    status: str                # PASS only if every case passes
    worst_case: str
    cases: list[CaseResult]
    settings: dict[str, object]


class Row(Protocol):
    def __call__(self, options: BenchOptions) -> RowResult: ...


def status_of(metrics: Mapping[str, float], target: Mapping[str, float], *,
              smoke: bool = False, target_max: Mapping[str, float] | None = None) -> str:
    """PASS when every targeted metric reaches its target (at least `target`, at most
    `target_max`), else MISS (SMOKE for smoke runs).

    Raises:
        BenchError: a targeted metric is missing, not finite or not positive.
    """
    most = target_max or {}
    for name in (*target, *most):
        value = metrics.get(name)
        if value is None or not math.isfinite(value) or value <= 0.0:
            raise BenchError(f'metric {name!r} is {value!r}; expected a finite positive number')
    if smoke:
        return SMOKE
    met = (all(metrics[name] >= least for name, least in target.items())
           and all(metrics[name] <= largest for name, largest in most.items()))
    return PASS if met else MISS


def summarise(row: str, unit: str, target: Mapping[str, float], cases: list[CaseResult],
              settings: Mapping[str, object], *, smoke: bool,
              target_max: Mapping[str, float] | None = None) -> RowResult:
    """A row's result from its cases: the worst case (lowest ratio) goes up front."""
    if not cases:
        raise BenchError(f'bench row {row!r} measured no case')
    worst = min(cases, key=lambda case: case['ratio'])
    if smoke:
        status = SMOKE
    else:
        status = PASS if all(case['status'] == PASS for case in cases) else MISS
    return RowResult(row=row, description=ROWS[row][1], unit=unit, measured=worst['measured'],
                     ceiling=worst['ceiling'], ratio=worst['ratio'], target=dict(target),
                     target_max=dict(target_max or {}), status=status,
                     worst_case=worst['case'], cases=cases, settings=dict(settings))


def parse_rows(text: str) -> list[str]:
    """`core,recorder` -> ['core', 'recorder'], each checked against ROWS.

    Raises:
        BenchError: an unknown or empty row name.
    """
    names = [name.strip() for name in text.split(',')]
    for name in names:
        if name not in ROWS:
            raise BenchError(f'unknown bench row {name!r}; known rows: {", ".join(ROWS)}')
    return names


def load_row(name: str) -> Row:
    """The `run` function of a row's module."""
    module, _ = ROWS[name]
    row: Row = importlib.import_module(f'dock_sim.bench.{module}').run
    return row


def run_rows(names: Sequence[str], options: BenchOptions) -> list[RowResult]:
    """Run the named rows in order."""
    return [load_row(name)(options) for name in names]
