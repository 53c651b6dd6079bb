"""The bench results document (bench/results.json) and its table."""

from __future__ import annotations

import datetime
import importlib.metadata
import os
import platform
from collections.abc import Mapping, Sequence

from dock_sim.bench.registry import RowResult


def machine() -> dict[str, object]:
    """What the numbers are measured on, and how busy it is as the rows start."""
    return {
        'nproc': len(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity')
        else os.cpu_count(),
        'cpu': cpu_model(),
        'python': platform.python_version(),
        'pybullet': _version('pybullet'),
        'numpy': _version('numpy'),
        'load_average_start': [round(x, 2) for x in os.getloadavg()],
    }


def cpu_model() -> str:
    """The first `model name` of /proc/cpuinfo (the platform's processor string elsewhere)."""
    try:
        with open('/proc/cpuinfo', encoding='utf-8') as handle:
            for line in handle:
                key, _, value = line.partition(':')
                if key.strip() == 'model name':
                    return value.strip()
    except OSError:
        pass
    return platform.processor() or 'unknown'


def _version(package: str) -> str:
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return 'unknown'


def document(rows: Sequence[RowResult], *, smoke: bool,
             started: Mapping[str, object]) -> dict[str, object]:
    """The JSON document `dock-sim bench` writes; `started` is machine() before the rows ran
    (the load average at the end is added: other work on the machine slows every row)."""
    return {
        'created': datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds'),
        'smoke': smoke,
        'machine': {**started, 'load_average_end': [round(x, 2) for x in os.getloadavg()]},
        'rows': list(rows),
    }


def table(rows: Sequence[RowResult]) -> str:
    """A Markdown table: one line per case, the row's status on its worst case."""
    lines = ['| row | case | measured | ceiling | ratio | real-time factor | target | status |',
             '| --- | --- | ---: | ---: | ---: | ---: | --- | --- |']
    for row in rows:
        target = ', '.join(
            [f'{name} >= {least:g}' for name, least in row['target'].items()]
            + [f'{name} <= {most:g}' for name, most in row.get('target_max', {}).items()])
        for case in row['cases']:
            rtf = case['metrics'].get('real_time_factor')
            rtf_text = '' if rtf is None else f'{rtf:.1f}'
            lines.append(
                f"| {row['row']} | {case['case']} | {number(case['measured'])} {row['unit']} | "
                f"{number(case['ceiling'])} {row['unit']} | {case['ratio']:.3f} | {rtf_text} | "
                f"{target} | {case['status']} |")
    return '\n'.join(lines)


def number(value: float) -> str:
    """Whole numbers with thousands separators from 1,000 up; three digits below (21.4 s)."""
    return f'{value:,.0f}' if abs(value) >= 1000.0 else f'{value:.3g}'
