"""Errors of the dock_sim package."""

from __future__ import annotations

from dock_interfaces_py.errors import ParameterValueError


class DockSimError(Exception):
    """Base of every dock_sim error."""


class ConfigError(DockSimError, ValueError):
    """A configuration file or value cannot be used; the message names what and why."""


class PhysicsError(DockSimError, RuntimeError):
    """The simulation could not be set up or stepped."""


class DivergenceError(PhysicsError):
    """The integration blew up: a NaN, an infinity, or energy growing beyond its tolerance."""

    def __init__(self, sim_time: float, reason: str) -> None:
        super().__init__(f'diverged at t={sim_time:.6f} s: {reason}')
        self.sim_time = sim_time
        self.reason = reason


class BagError(DockSimError):
    """A bag cannot be read or written; the message names the path and the problem."""


__all__ = ['BagError', 'ConfigError', 'DivergenceError', 'DockSimError', 'ParameterValueError',
           'PhysicsError']
