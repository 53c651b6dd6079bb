"""Errors raised by the interface contract."""

from __future__ import annotations


class InterfaceError(Exception):
    """Base of every dock_interfaces_py error."""


class ParameterValueError(InterfaceError, ValueError):
    """A parameter value is unknown, of the wrong type, or out of its allowed range.

    The message is one line naming the parameter, the value and what is allowed.
    """

    def __init__(self, name: str, message: str) -> None:
        super().__init__(f'{name}: {message}')
        self.name = name
