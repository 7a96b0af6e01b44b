"""Waits that a signal ends: SIGTERM/SIGINT raise :class:`Interrupted`, a deadline raises :class:`WaitTimeout`.

Zenoh's blocking receive (``handler.recv()`` of a channel) releases the GIL, runs Python signal
handlers while it waits and propagates what they raise. So a process can block in ``recv`` - one
thread wake per message, no Python callback thread - and still stop on a signal (within about
50 ms) and give up after a deadline (an interval timer whose SIGALRM handler raises).
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager


class Interrupted(BaseException):
    """SIGTERM or SIGINT arrived (a BaseException, like KeyboardInterrupt: ``except Exception``
    around message handling must not swallow it)."""


class WaitTimeout(BaseException):
    """The deadline of a :func:`deadline` block passed (a BaseException for the same reason)."""


_armed = False


def _on_stop(signum: int, _frame) -> None:
    ignore_stop_signals()  # one Interrupted, however many signals follow
    raise Interrupted(signal.Signals(signum).name)


def _on_alarm(_signum: int, _frame) -> None:
    if _armed:
        raise WaitTimeout


def raise_on_stop_signals() -> None:
    """From now on the first SIGTERM or SIGINT raises :class:`Interrupted` in the main thread,
    and :func:`deadline` blocks can be used."""
    signal.signal(signal.SIGTERM, _on_stop)
    signal.signal(signal.SIGINT, _on_stop)
    signal.signal(signal.SIGALRM, _on_alarm)


def ignore_stop_signals() -> None:
    """SIGTERM and SIGINT do nothing (while a process shuts down in order)."""
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextmanager
def deadline(seconds: float) -> Iterator[None]:
    """Raise :class:`WaitTimeout` inside the block once ``seconds`` (s, > 0) have passed.

    Main thread only, after :func:`raise_on_stop_signals`; blocks do not nest.
    """
    global _armed
    if signal.getsignal(signal.SIGALRM) is not _on_alarm:
        raise RuntimeError("deadline() needs raise_on_stop_signals() first")
    _armed = True
    signal.setitimer(signal.ITIMER_REAL, max(seconds, 1e-3))
    try:
        yield
    finally:
        _armed = False
        signal.setitimer(signal.ITIMER_REAL, 0.0)
