"""Errors of the sweep package."""

from __future__ import annotations

from dock_sim.core.errors import DockSimError


class SweepError(DockSimError):
    """Base of every sweep error; the CLI prints it as one line and exits 2."""


class SpecError(SweepError, ValueError):
    """A sweep spec cannot be used; the message names the file, the key and what is allowed."""


class JournalError(SweepError):
    """A sweep journal cannot be resumed: another spec wrote it, or it is corrupt or in use."""


__all__ = ['JournalError', 'SpecError', 'SweepError']
