"""``swarm monitor``: a live table of a running swarm, from any host that reaches its router.

It subscribes to every agent's state (a wildcard is fine for an observer; agents never use one)
and prints, once a second, each agent's tick, time, position, reference state and filter status.
"""

from __future__ import annotations

import argparse
import signal
import threading
import time

import msgpack
import zenoh

from swarm.runtime.session import config_from_args

STATUS = {-1: "off", 0: "inactive", 1: "solved", 2: "INFEASIBLE"}


def main(args: argparse.Namespace) -> int:
    latest: dict[str, dict] = {}
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())

    def on_state(sample: zenoh.Sample) -> None:
        try:
            doc = msgpack.unpackb(bytes(sample.payload), raw=False)
            if isinstance(doc, dict) and isinstance(doc.get("id"), int):
                latest[str(doc["id"])] = doc
        except Exception:
            return

    end = None if args.seconds is None else time.monotonic() + args.seconds
    with zenoh.open(config_from_args(args)) as session:
        sub = session.declare_subscriber(f"swarm/{args.swarm}/agent/*/state", on_state)
        try:
            while not stop.wait(1.0):
                print(f"{len(latest)} agents")
                for key in sorted(latest, key=int):
                    d = latest[key]
                    x = " ".join(f"{v:8.3f}" for v in d.get("x", []))
                    z = " ".join(f"{v:8.3f}" for v in d.get("z", []))
                    print(f"  agent {key:>3}  tick {d.get('k')}  t {d.get('t', 0):8.2f} s  x [{x}]  z [{z}]  "
                          f"filter {STATUS.get(d.get('status'), '?')}", flush=True)
                if end is not None and time.monotonic() >= end:
                    break
        finally:
            sub.undeclare()
    return 0
