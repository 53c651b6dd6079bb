"""Errors of the bench package."""

from __future__ import annotations

from dock_sim.core.errors import DockSimError


class BenchError(DockSimError):
    """A benchmark cannot run or gave no usable number; the message names the row."""
