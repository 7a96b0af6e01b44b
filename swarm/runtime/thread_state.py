"""Keep the Python thread state of a foreign thread that runs callbacks, instead of one per callback.

Zenoh calls a subscriber's callback on its own I/O thread, which Python did not start. Each call
takes the GIL with ``PyGILState_Ensure`` and gives it back with ``PyGILState_Release``; when that
release is the thread's last, CPython deletes the thread state it created, so every callback
builds and tears down a fresh one. Holding one more ``PyGILState_Ensure`` for the thread's life
keeps its state: later callbacks only take and release the GIL (CPython's documented pairing
still holds for every other call, and the GIL is released between callbacks as before).
Measured in the gateway, which takes every command in such a callback: its I/O thread's CPU at
32 agents x 50 Hz went from 11-12 % to 8-9 % of a core.
"""

from __future__ import annotations

import ctypes
import threading

_held = threading.local()


def keep_thread_state() -> None:
    """Keep the calling thread's Python thread state until the thread exits.

    Call it from the callback itself (on the foreign thread); it does its work once per thread
    and is a no-op afterwards, and on a thread Python started it only raises a counter.
    """
    if getattr(_held, "kept", False):
        return
    ctypes.pythonapi.PyGILState_Ensure()
    _held.kept = True
