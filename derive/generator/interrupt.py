"""Interrupts as exceptions, for commands that must clean up before they exit.

SIGINT already raises KeyboardInterrupt in Python; SIGTERM ends the process at once by
default, which would leave worker processes running and temporary folders behind. Inside
:func:`interrupts_raise` SIGTERM raises :class:`Terminated` (a KeyboardInterrupt, so every
``finally`` and ``except KeyboardInterrupt`` cleans up as for Ctrl-C); ``status`` is the
exit status a shell gives for the signal (130 for SIGINT, 143 for SIGTERM).
"""
from __future__ import annotations

import contextlib
import signal
import threading

__all__ = ["Terminated", "interrupts_raise", "exit_status"]


class Terminated(KeyboardInterrupt):
    """SIGTERM received inside :func:`interrupts_raise`."""


def exit_status(interrupt: KeyboardInterrupt) -> int:
    """128 + the signal's number: 143 for :class:`Terminated`, 130 for Ctrl-C."""
    return 128 + (signal.SIGTERM if isinstance(interrupt, Terminated) else signal.SIGINT)


def _raise_terminated(signum, frame):
    raise Terminated()


@contextlib.contextmanager
def interrupts_raise():
    """SIGTERM raises :class:`Terminated` and SIGINT KeyboardInterrupt while inside (main
    thread only; elsewhere nothing changes). The previous handlers come back on exit."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {signal.SIGINT: signal.signal(signal.SIGINT, signal.default_int_handler),
                signal.SIGTERM: signal.signal(signal.SIGTERM, _raise_terminated)}
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
