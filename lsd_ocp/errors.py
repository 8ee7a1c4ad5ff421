"""Exceptions that the command line turns into one-line messages and exit code 2."""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Callable, Iterator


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
    """A solver did not converge where a converged answer is required.

    ``result`` is the unconverged result (an API result object, flagged ``converged =
    False``) when there is one, so that a caller can still inspect or write it.
    """

    def __init__(self, message: str, result: object = None):
        super().__init__(message)
        self.result = result


class LsdOcpWarning(UserWarning):
    """An input loads, but something about it was assumed or looks wrong (a one-line message)."""


@contextlib.contextmanager
def echo_warnings(echo: Callable[[str], None]) -> Iterator[None]:
    """Inside the block, every distinct :class:`LsdOcpWarning` is passed once to ``echo`` as
    ``warning: message`` (a file read twice warns once); other warnings are shown as usual."""
    seen: set[str] = set()
    with warnings.catch_warnings():
        warnings.simplefilter("always", LsdOcpWarning)
        show = warnings.showwarning

        def _show(message, category, filename, lineno, file=None, line=None):
            if not issubclass(category, LsdOcpWarning):
                return show(message, category, filename, lineno, file, line)
            text = str(message)
            if text not in seen:
                seen.add(text)
                echo(f"warning: {text}")
            return None

        warnings.showwarning = _show
        yield
