"""Waits that a signal ends: SIGTERM/SIGINT raise :class:`Interrupted`, a deadline raises :class:`WaitTimeout`.

Zenoh's blocking receive (``handler.recv()`` of a channel) releases the GIL, runs Python signal
handlers while it waits and propagates what they raise. So a process can block in ``recv`` - one
thread wake per message, no Python callback thread - and still stop on a signal (within about
50 ms) and give up after a deadline (an interval timer whose SIGALRM handler raises).
"""

from __future__ import annotations

import signal
import time


class Interrupted(BaseException):
    """SIGTERM or SIGINT arrived (a BaseException, like KeyboardInterrupt: ``except Exception``
    around message handling must not swallow it)."""


class WaitTimeout(BaseException):
    """The deadline of a :func:`deadline` block passed (a BaseException for the same reason)."""


_installed = False
_due: float | None = None  # monotonic time at which the open deadline block times out
_alarm_at: float | None = None  # monotonic time for which the interval timer is set


def _set_alarm(at: float, now: float) -> None:
    global _alarm_at
    _alarm_at = at
    signal.setitimer(signal.ITIMER_REAL, max(at - now, 1e-3))


def _on_stop(signum: int, _frame) -> None:
    ignore_stop_signals()  # one Interrupted, however many signals follow
    raise Interrupted(signal.Signals(signum).name)


def _on_alarm(_signum: int, _frame) -> None:
    global _due, _alarm_at
    _alarm_at = None
    if _due is None:
        return
    now = time.monotonic()
    if now >= _due:
        _due = None
        raise WaitTimeout
    _set_alarm(_due, now)  # the block's deadline moved on since the timer was set


def raise_on_stop_signals() -> None:
    """From now on the first SIGTERM or SIGINT raises :class:`Interrupted` in the main thread,
    and :func:`deadline` blocks can be used."""
    global _installed
    signal.signal(signal.SIGTERM, _on_stop)
    signal.signal(signal.SIGINT, _on_stop)
    signal.signal(signal.SIGALRM, _on_alarm)
    _installed = True


def ignore_stop_signals() -> None:
    """SIGTERM and SIGINT do nothing (while a process shuts down in order), and no deadline timer
    is left set: Python restores the default handlers when it exits, and a SIGALRM then would kill
    the process."""
    global _due, _alarm_at
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _due = _alarm_at = None
    signal.setitimer(signal.ITIMER_REAL, 0.0)


class deadline:  # used like a function: ``with deadline(seconds):``
    """Raise :class:`WaitTimeout` inside the block once ``seconds`` (s, > 0) have passed.

    Main thread only, after :func:`raise_on_stop_signals`; blocks do not nest. A loop that opens
    one block per message costs no system call per block: the interval timer is set only when a
    block ends earlier than the timer would fire, and when the timer fires before the open block's
    end it is set again for the rest.
    """

    __slots__ = ("seconds",)

    def __init__(self, seconds: float):
        if not _installed:
            raise RuntimeError("deadline() needs raise_on_stop_signals() first")
        self.seconds = seconds

    def __enter__(self) -> None:
        global _due
        now = time.monotonic()
        _due = now + self.seconds
        if _alarm_at is None or _alarm_at > _due:
            _set_alarm(_due, now)

    def __exit__(self, *_exc: object) -> None:
        global _due
        _due = None
