"""keep_thread_state: Zenoh callbacks on its I/O thread reuse one Python thread state.

Python keeps ``threading.local`` data in the thread state, so a value set in one callback is
still there in the next exactly when the state was kept. The samples come from a second session
through a router, so that Zenoh delivers them on its own thread, not in the publisher's call;
each case runs in a fresh process with the nodes' one-thread Zenoh runtime (a kept state lives as
long as its thread, and Zenoh's threads outlive a session).
"""

from __future__ import annotations

import json
import queue
import socket
import subprocess
import sys
import threading
from pathlib import Path

import pytest
import zenoh

from swarm.runtime.ports import free_port
from swarm.runtime.session import router_config, session_config, use_compact_runtime
from swarm.runtime.thread_state import keep_thread_state

SAMPLES = 5


def _marks_seen(keep: bool) -> list[tuple[int, bool]]:
    """(thread id, did this callback see a mark left by an earlier one) of each sample."""
    marks = threading.local()
    seen: queue.SimpleQueue[tuple[int, bool]] = queue.SimpleQueue()

    def on_sample(_sample: zenoh.Sample) -> None:
        if keep:
            keep_thread_state()
        seen.put((threading.get_ident(), getattr(marks, "set", False)))
        marks.set = True

    router = f"tcp/127.0.0.1:{free_port(socket.SOCK_STREAM)}"
    with zenoh.open(router_config([router])), \
            zenoh.open(session_config("client", [router])) as rx, zenoh.open(session_config("client", [router])) as tx:
        sub = rx.declare_subscriber("test/thread_state", zenoh.handlers.Callback(on_sample, indirect=False))
        pub = tx.declare_publisher("test/thread_state")
        got = []
        for _ in range(200):  # until the route is up, then SAMPLES in a row, one at a time
            pub.put(b"x")
            try:
                got.append(seen.get(timeout=0.1))
            except queue.Empty:
                continue
            if len(got) == SAMPLES:
                break
        sub.undeclare()
        pub.undeclare()
    return got


def main(keep: bool) -> None:
    """Child process: print {"main": its thread id, "seen": _marks_seen(keep)} as JSON."""
    use_compact_runtime()
    print(json.dumps({"main": threading.get_ident(), "seen": _marks_seen(keep)}))


def _in_child(keep: bool) -> tuple[int, list[tuple[int, bool]]]:
    code = f"from tests.test_thread_state import main; main({keep})"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=40, check=True,
                         cwd=Path(__file__).resolve().parents[1])
    doc = json.loads(out.stdout.strip().splitlines()[-1])
    return doc["main"], [tuple(s) for s in doc["seen"]]


@pytest.mark.timeout(60)
def test_kept_state_carries_thread_locals_from_callback_to_callback():
    main_thread, got = _in_child(keep=True)
    assert len(got) == SAMPLES
    assert main_thread not in {tid for tid, _ in got}  # delivered on Zenoh's thread
    assert [mark for _, mark in got] == [False] + [True] * (SAMPLES - 1)


@pytest.mark.timeout(60)
def test_without_it_every_callback_starts_from_a_fresh_state():
    _, got = _in_child(keep=False)
    assert len(got) == SAMPLES
    assert [mark for _, mark in got] == [False] * SAMPLES
