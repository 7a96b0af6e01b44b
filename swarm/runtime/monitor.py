"""``swarm monitor``: a live table of a running swarm, from any host that reaches its router.

It subscribes to every agent's state and every vehicle's status (a wildcard is fine for an
observer; agents never use one) and prints, once a second, each agent's tick, time, position,
reference state and filter status, each flown vehicle's phase (``lost``, ``holding`` and ``failed``
with their reason), and how many messages it could not read (by reason).
"""

from __future__ import annotations

import argparse
import signal
import threading
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np
import zenoh

from swarm.runtime.session import config_from_args
from swarm.wire import Rejected, VehicleStatusMsg, agent_of_key, decode_status, observe_state, vehicle_of_key

STATUS = {-1: "off", 0: "inactive", 1: "solved", 2: "INFEASIBLE"}


def _vector(v: np.ndarray) -> str:
    return " ".join(f"{value:8.3f}" for value in v)


def main(args: argparse.Namespace) -> int:
    latest: dict[int, tuple[int, float, np.ndarray, np.ndarray, int]] = {}
    phases: dict[int, VehicleStatusMsg] = {}
    rejected: Counter[str] = Counter()
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())

    def keep(key_id: Callable[[str], int | None], decode: Callable[[bytes, int], Any], into: dict[int, Any]):
        """A callback that stores each valid sample by the id in its key; the rest are counted."""
        def on_sample(sample: zenoh.Sample) -> None:
            sender = key_id(str(sample.key_expr))
            if sender is None:
                rejected["bad_key"] += 1
                return
            try:
                into[sender] = decode(bytes(sample.payload), sender)
            except Rejected as err:  # not shown, counted
                rejected[err.reason] += 1
        return on_sample

    end = None if args.seconds is None else time.monotonic() + args.seconds
    with zenoh.open(config_from_args(args)) as session:
        subs = [session.declare_subscriber(f"swarm/{args.swarm}/agent/*/state",
                                           keep(lambda key: agent_of_key(key, "state"), observe_state, latest)),
                session.declare_subscriber(f"swarm/{args.swarm}/vehicle/*/status",
                                           keep(lambda key: vehicle_of_key(key, "status"), decode_status, phases))]
        try:
            while not stop.wait(1.0):
                print(f"{len(latest)} agents" + (f", rejected {dict(rejected)}" if rejected else ""))
                for agent in sorted(latest):
                    k, t, x, z, status = latest[agent]
                    print(f"  agent {agent:>3}  tick {k}  t {t:8.2f} s  x [{_vector(x)}]  z [{_vector(z)}]  "
                          f"filter {STATUS[status]}", flush=True)
                for vehicle in sorted(phases):
                    msg = phases[vehicle]
                    print(f"  vehicle {vehicle:>3}  {msg.phase}" + (f"  ({msg.detail})" if msg.detail else ""), flush=True)
                if end is not None and time.monotonic() >= end:
                    break
        finally:
            for sub in subs:
                sub.undeclare()
    return 0
