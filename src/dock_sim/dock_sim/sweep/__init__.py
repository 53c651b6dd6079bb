"""Dispersion sweeps over the docking envelope on the headless core (no rclpy).

`dock_sim.sweep.api.run_sweep` runs one; this package module stays light (no matplotlib or
pyarrow) because every pool worker imports it to reach `runner.run_case`.
"""

from __future__ import annotations

from dock_sim.errors import JournalError, SpecError, SweepError
from dock_sim.sweep.spec import Case, SweepSpec, load_spec, parse_spec

__all__ = ['Case', 'JournalError', 'SpecError', 'SweepError', 'SweepSpec', 'load_spec',
           'parse_spec']
