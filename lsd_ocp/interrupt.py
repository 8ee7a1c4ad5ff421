"""Ctrl-C that always stops: a SIGINT flag that survives CasADi.

CasADi polls for signals during an IPOPT solve; when SIGINT arrives it runs the Python signal
handler, catches the ``KeyboardInterrupt`` that the handler raises, prints
``KeyboardInterruptException`` and returns from the solve with a status such as
``NonIpopt_Exception_Thrown``, so the interrupt is lost.  :func:`install` (called by the command
line) replaces the SIGINT handler by one that first sets a flag and then raises
``KeyboardInterrupt`` as usual; every solver calls :func:`check` right after each CasADi call,
which raises ``KeyboardInterrupt`` again when the flag is set.  :func:`lsd_ocp.results.write`
checks it too, so an interrupted run never replaces an old result.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator
from typing import Any

__all__ = ["check", "clear", "install", "interrupted", "request"]

_FLAG = threading.Event()


def request() -> None:
    """Mark the run as interrupted (what the SIGINT handler does before it raises)."""
    _FLAG.set()


def interrupted() -> bool:
    """True once SIGINT was received since the last :func:`clear`."""
    return _FLAG.is_set()


def clear() -> None:
    """Forget an earlier interrupt (at the start of a command)."""
    _FLAG.clear()


def check() -> None:
    """Raise ``KeyboardInterrupt`` if SIGINT was received (call after every CasADi solve)."""
    if _FLAG.is_set():
        raise KeyboardInterrupt


class _QuietStderr:
    """``sys.stderr`` without CasADi's warnings once the flag is set (CasADi prints its
    ``KeyboardInterruptException`` warning through Python's stderr), so an interrupt is one
    line."""

    def __init__(self, stream: Any):
        self._stream = stream
        self._dropping = False  # inside a CasADi message (written in many small pieces)

    def write(self, text: str) -> int:
        if _FLAG.is_set() and (self._dropping or text.startswith("CasADi - ")):
            self._dropping = "\n" not in text
            rest = text.split("\n", 1)[1] if "\n" in text else ""
            if rest:
                self._stream.write(rest)
            return len(text)
        return self._stream.write(text)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def _handler(signum: int, frame: Any) -> None:
    _FLAG.set()
    raise KeyboardInterrupt


@contextlib.contextmanager
def install() -> Iterator[None]:
    """Within the block, SIGINT sets the flag and raises ``KeyboardInterrupt``.

    The previous handler is restored afterwards; outside the main thread (where handlers
    cannot be set) only the flag is cleared.  ``sys.stderr`` drops CasADi's own
    ``KeyboardInterruptException`` warning meanwhile.
    """
    clear()
    try:
        old = signal.signal(signal.SIGINT, _handler)
    except ValueError:  # not the main thread
        old = None
    stderr = sys.stderr
    sys.stderr = _QuietStderr(stderr)
    try:
        yield
    finally:
        sys.stderr = stderr
        if old is not None:
            signal.signal(signal.SIGINT, old)
