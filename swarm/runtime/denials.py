"""What the router's access control denied, as alarms: counted, logged and published.

Zenoh keeps no count of what its access control denies: the router only traces each decision
(``zenoh::net::routing::interceptor::access_control`` at TRACE level, one line per message, allowed
or not, on standard output). :class:`DenialWatch` takes the router process's standard output through
a pipe with that trace on, drops the decisions that allowed a message, and turns each denial into a
count per (user, action, key). When the router first meets a key it works out every action on it
at once ("caching permissions"): those lines are not attempts, and are skipped. A denial of what a client sent (``ingress``: a put, a subscription, a query on
a key it may not use) is an attempt - the router dropped it and the sender was not told - so it is
logged and published as a :class:`~swarm.wire.DenialMsg` on ``swarm/<s>/alarm`` at once, then at
most once a second while its count grows. A denial on the way out (``egress``: the router not
telling a client of someone else's subscription or token) is the rules working, and is only counted.
Every other log line goes through to the log unchanged.
"""

from __future__ import annotations

import os
import re
import sys
import threading
import time
from collections import Counter
from typing import BinaryIO, Callable

ACCESS_CONTROL_TRACE = "zenoh::net::routing::interceptor::access_control=trace"
ALARM_EVERY_S = 1.0
_ANSI = re.compile(rb"\x1b\[[0-9;]*m")
_DECISION = re.compile(rb"(?:Using cached result: )?(?P<zid>[0-9a-f]+) (?:on \S*?Username\((?P<user>[^)]*)\)\S* )?"
                       rb"is (?P<verdict>un)?authorized to (?P<action>.+?) \((?P<flow>ingress|egress)\) on (?P<key>\S+)")

_THREAD = re.compile(rb"ThreadId\((\d+)\)")
_CACHING = re.compile(rb"caching permissions for `([^`]*)`")

Denial = tuple[str, str, str]  # (user, action with its flow, key)


class DenialWatch:
    """Reads the router's log lines from ``pipe``, writes the others to ``log``, and calls
    ``publish(user, action, key, count)`` for the ingress denials (at once, then at most every
    :data:`ALARM_EVERY_S` while the count grows).

    Attributes
    ----------
    denied : Counter
        Ingress denials by (user, action, key).
    withheld : int
        Egress denials: what the router did not tell a client.
    """

    def __init__(self, pipe: BinaryIO, log: BinaryIO, publish: Callable[[str, str, str, int], None] | None = None):
        self.pipe, self.log = pipe, log
        self.publish = publish
        self.denied: Counter[Denial] = Counter()
        self.withheld = 0
        self.users: dict[bytes, str] = {}  # zid -> user, from the decisions that name both
        self.caching: dict[bytes, bytes] = {}  # thread -> the key whose permissions it is working out
        self.announced: dict[Denial, tuple[int, float]] = {}  # count and time of the last alarm
        self.lock = threading.Lock()
        self.thread = threading.Thread(target=self._read, name="denial-watch", daemon=True)

    @classmethod
    def of_this_process(cls) -> DenialWatch:
        """Take Zenoh's log (this process's file descriptor 1, where it writes) through the watch and
        turn on the access-control trace (``RUST_LOG``); Python's own ``print`` goes straight to the
        log. Call it before Zenoh's log starts."""
        read_end, write_end = os.pipe()
        sys.stdout.flush()
        real = os.dup(1)
        os.dup2(write_end, 1)
        os.close(write_end)
        log = os.fdopen(real, "wb", buffering=0)
        sys.stdout = open(real, "w", buffering=1, closefd=False)
        given = os.environ.get("RUST_LOG", "warn")
        os.environ["RUST_LOG"] = f"{given},{ACCESS_CONTROL_TRACE}"
        watch = cls(os.fdopen(read_end, "rb"), log)
        watch.thread.start()
        return watch

    def _read(self) -> None:
        for line in self.pipe:
            self.take(line)

    def take(self, line: bytes) -> None:
        """One line of the log: a decision is counted (a denial may raise an alarm), anything else is logged."""
        if b"authorized to" not in line and b"caching permissions" not in line:
            self.log.write(line)
            return
        line = _ANSI.sub(b"", line)
        thread = _THREAD.search(line)
        thread_id = thread[1] if thread is not None else b""
        if b"caching permissions" in line:
            key = _CACHING.search(line)
            self.caching[thread_id] = key[1] if key is not None else b""
            return
        found = _DECISION.search(line)
        if found is None:
            return
        if found["user"] is not None:
            self.users[found["zid"]] = found["user"].decode(errors="replace")
        cached = line[found.start():].startswith(b"Using cached result")
        if not cached and self.caching.get(thread_id) == found["key"]:
            return  # the router working out the key's permissions: no message
        self.caching.pop(thread_id, None)
        if not found["verdict"]:
            return
        if found["flow"] == b"egress":
            self.withheld += 1
            return
        user = self.users.get(found["zid"], found["zid"].decode())
        denial = (user, f"{found['action'].decode(errors='replace')} (ingress)", found["key"].decode(errors="replace"))
        with self.lock:
            self.denied[denial] += 1
        self.alarm(denial)

    def alarm(self, denial: Denial, now: float | None = None) -> None:
        """Log and publish ``denial`` if it is new, or has grown since an alarm over a second ago."""
        now = time.monotonic() if now is None else now
        with self.lock:
            count = self.denied[denial]
            last_count, last_t = self.announced.get(denial, (0, -ALARM_EVERY_S))
            if count == last_count or now - last_t < ALARM_EVERY_S:
                return
            self.announced[denial] = (count, now)
        user, action, key = denial
        self.log.write(f"access control denied {user} {action} on {key} ({count} so far)\n".encode())
        if self.publish is not None:
            self.publish(user, action, key, count)

    def flush(self) -> None:
        """Raise the alarms that waited for their second (called once a second and at the end)."""
        with self.lock:
            pending = [d for d, count in self.denied.items() if self.announced.get(d, (0, 0.0))[0] != count]
        for denial in pending:
            self.alarm(denial)
