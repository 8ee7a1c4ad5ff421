"""Exceptions that the command line turns into one-line messages and exit code 2."""

from __future__ import annotations


class LsdOcpError(Exception):
    """Base class of user-facing errors (bad input, not bugs)."""


class ConfigError(LsdOcpError):
    """A configuration file is invalid.

    ``messages`` holds one line per problem, each of the form ``file[:line]: key.path: what``.
    """

    def __init__(self, messages: list[str] | str):
        self.messages = [messages] if isinstance(messages, str) else list(messages)
        super().__init__("\n".join(self.messages))


class InputError(LsdOcpError):
    """Bad input that is not a config file (result files, tracks, command-line values)."""


class SolverError(LsdOcpError):
    """A solver did not converge where a converged answer is required."""
