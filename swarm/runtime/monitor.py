"""``swarm monitor``: a live table of a running swarm, from any host that reaches its router.

It subscribes to every agent's state (a wildcard is fine for an observer; agents never use one)
and prints, once a second, each agent's tick, time, position, reference state and filter status,
and how many state messages it could not read (by reason).
"""

from __future__ import annotations

import argparse
import signal
import threading
import time
from collections import Counter

import numpy as np
import zenoh

from swarm.runtime.session import config_from_args
from swarm.wire import Rejected, agent_of_key, observe_state

STATUS = {-1: "off", 0: "inactive", 1: "solved", 2: "INFEASIBLE"}


def _vector(v: np.ndarray) -> str:
    return " ".join(f"{value:8.3f}" for value in v)


def main(args: argparse.Namespace) -> int:
    latest: dict[int, tuple[int, float, np.ndarray, np.ndarray, int]] = {}
    rejected: Counter[str] = Counter()
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())

    def on_state(sample: zenoh.Sample) -> None:
        sender = agent_of_key(str(sample.key_expr), "state")
        if sender is None:
            rejected["bad_key"] += 1
            return
        try:
            latest[sender] = observe_state(bytes(sample.payload), sender)
        except Rejected as err:  # not shown, counted
            rejected[err.reason] += 1

    end = None if args.seconds is None else time.monotonic() + args.seconds
    with zenoh.open(config_from_args(args)) as session:
        sub = session.declare_subscriber(f"swarm/{args.swarm}/agent/*/state", on_state)
        try:
            while not stop.wait(1.0):
                print(f"{len(latest)} agents" + (f", rejected {dict(rejected)}" if rejected else ""))
                for agent in sorted(latest):
                    k, t, x, z, status = latest[agent]
                    print(f"  agent {agent:>3}  tick {k}  t {t:8.2f} s  x [{_vector(x)}]  z [{_vector(z)}]  "
                          f"filter {STATUS[status]}", flush=True)
                if end is not None and time.monotonic() >= end:
                    break
        finally:
            sub.undeclare()
    return 0
