"""Errors raised by the interface contract."""

from __future__ import annotations


class InterfaceError(Exception):
    """Base of every dock_interfaces_py error."""


class ParameterValueError(InterfaceError, ValueError):
    """A parameter value is unknown, of the wrong type, or out of its allowed range.

    The message is one line naming the parameter, the value and what is allowed.
    """

    def __init__(self, name: str, message: str) -> None:
        # A name from a file or the command line may hold anything, a newline too.
        shown = name if name.isprintable() else repr(name)
        super().__init__(f'{shown}: {message}')
        self.name = name
