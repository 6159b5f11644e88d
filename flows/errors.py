"""Errors of the command line and the flows, under the project's one base (terrain.errors.DtnplanError)."""

from __future__ import annotations

from terrain.errors import DtnplanError


class CommandError(DtnplanError, ValueError):
    """A command-line option or combination that cannot be used (the message names the option)."""


class RunNotFoundError(DtnplanError, FileNotFoundError):
    """No run folder (with a manifest) of the name or id given."""
