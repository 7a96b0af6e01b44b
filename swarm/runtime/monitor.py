"""``swarm monitor``: a live table of a running swarm, from any host that reaches its router.

It subscribes to every agent's state and counters, every vehicle's status, the gateway's counters
and the router's alarms (a wildcard is fine for an observer; agents never use one) and prints, once
a second, each agent's tick, time, position, reference state and filter status, each flown vehicle's
phase (``lost``, ``holding`` and ``failed`` with their reason), and how many messages it could not
read (by reason). What the swarm turns away raises an ``ALARM`` line as it happens: a message an
agent or the gateway rejected (a forgery, a replay, a stranger's datagram: a healthy swarm rejects
nothing), and what the router's access control denied (``swarm run --secure``).

On a terminal the table is redrawn in place; otherwise (a pipe, a log, CI) it is printed a block a
second. An agent not heard from for :data:`SILENT_S` is marked silent, not shown as it last was.
The swarm's name (``--swarm``) is the scenario's name with ``/`` replaced by ``_``, as ``swarm run``
prints it. A monitor that reaches neither a router nor a peer within :data:`CONNECT_S` says so and
exits 1. ``--foxglove [PORT]`` (with ``--scenario``) also serves the 3-D scene and the agents' series
live to Foxglove (:mod:`swarm.view.live`).
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from collections import Counter, deque
from collections.abc import Callable
from typing import Any

import numpy as np
import zenoh

from swarm.assembly import assemble
from swarm.runtime.session import config_from_args, open_session
from swarm.scenario import load_scenario
from swarm.view.live import LiveView
from swarm.view.live_feed import LiveFeed
from swarm.wire import (DenialMsg, Rejected, VehicleStatusMsg, agent_of_key, alarm_key, decode_denial, decode_stats,
                        decode_status, gateway_stats_key, observe_state, vehicle_of_key)

STATUS = {-1: "off", 0: "inactive", 1: "solved", 2: "INFEASIBLE"}
SILENT_S = 3.0  # s without an agent's state before it is shown as silent
CONNECT_S = 3.0  # s to reach a router or a peer
REDRAW = "\x1b[H\x1b[J"  # cursor home, clear to the end: the table in place on a terminal


def reached(session: zenoh.Session, within: float) -> bool:
    """Whether the session is connected to a router or a peer within ``within`` seconds."""
    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        if list(session.info.routers_zid()) or list(session.info.peers_zid()):
            return True
        time.sleep(0.05)
    return False


def _vector(v: np.ndarray) -> str:
    return " ".join(f"{value:8.3f}" for value in v)


def alarms(rejected: dict[str, dict[str, int]], shown: dict[str, dict[str, int]],
           denials: list[DenialMsg]) -> list[str]:
    """``ALARM`` lines for what grew since ``shown`` (updated) in each node's rejections, and for ``denials``."""
    lines = []
    for node, counts in sorted(rejected.items()):
        grown = {reason: n - shown.get(node, {}).get(reason, 0) for reason, n in counts.items()
                 if n > shown.get(node, {}).get(reason, 0)}
        if grown:
            lines.append(f"ALARM: {node} rejected " + ", ".join(f"{n} {reason}" for reason, n in sorted(grown.items())))
        shown[node] = dict(counts)
    lines += [f"ALARM: access control denied {d.user} {d.action} on {d.key} ({d.count} so far)" for d in denials]
    return lines


def _rejections(payload: bytes, sender: int) -> dict[str, int]:
    """The rejection counts (by reason) in a node's counters."""
    counts = decode_stats(payload, sender).counters.get("messages_rejected", {})
    return counts if isinstance(counts, dict) else {}


def main(args: argparse.Namespace) -> int:
    latest: dict[int, tuple[int, float, np.ndarray, np.ndarray, int]] = {}
    phases: dict[int, VehicleStatusMsg] = {}
    agent_rejected: dict[int, dict[str, int]] = {}  # each agent's rejections so far
    gateway_rejected: dict[int, dict[str, int]] = {}  # the gateway's (id 0)
    shown: dict[str, dict[str, int]] = {}
    denials: deque[DenialMsg] = deque()  # the router's alarms not yet shown
    rejected: Counter[str] = Counter()
    state_heard: dict[int, float] = {}  # agent id -> when its newest state came
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())

    def keep(key_id: Callable[[str], int | None], decode: Callable[[bytes, int], Any], into: dict[int, Any],
             heard: dict[int, float] | None = None):
        """A callback that stores each valid sample by the id in its key (and, in ``heard``, when it
        came); the rest are counted."""
        def on_sample(sample: zenoh.Sample) -> None:
            sender = key_id(str(sample.key_expr))
            if sender is None:
                rejected["bad_key"] += 1
                return
            try:
                into[sender] = decode(bytes(sample.payload), sender)
                if heard is not None:
                    heard[sender] = time.monotonic()
            except Rejected as err:  # not shown, counted
                rejected[err.reason] += 1
        return on_sample

    def on_alarm(sample: zenoh.Sample) -> None:
        try:
            denials.append(decode_denial(bytes(sample.payload)))
        except Rejected as err:
            rejected[err.reason] += 1

    if args.foxglove is not None and args.scenario is None:
        print("swarm monitor: --foxglove needs --scenario (the scenario flown: its obstacles, targets and graph)",
              file=sys.stderr)
        return 2
    asm = None if args.foxglove is None else assemble(load_scenario(args.scenario, args.overrides))
    end = None if args.seconds is None else time.monotonic() + args.seconds
    redraw = sys.stdout.isatty()
    with open_session(config_from_args(args)) as session:
        if not reached(session, CONNECT_S):
            where = ", ".join(args.connect) if args.connect else "the configured router"
            print(f"swarm monitor: reached no router or peer at {where} within {CONNECT_S:g} s: nothing to monitor",
                  file=sys.stderr, flush=True)
            return 1
        viewer = None if asm is None else LiveView(args.foxglove)
        feed = None if viewer is None or asm is None else LiveFeed(session, args.swarm, asm, viewer)
        if viewer is not None:
            print(f"foxglove: ws://127.0.0.1:{viewer.port} (layout deploy/foxglove/swarm_layout.json)", file=sys.stderr,
                  flush=True)
        subs = [session.declare_subscriber(f"swarm/{args.swarm}/agent/*/state",
                                           keep(lambda key: agent_of_key(key, "state"), observe_state, latest, state_heard)),
                session.declare_subscriber(f"swarm/{args.swarm}/vehicle/*/status",
                                           keep(lambda key: vehicle_of_key(key, "status"), decode_status, phases)),
                session.declare_subscriber(f"swarm/{args.swarm}/agent/*/stats",
                                           keep(lambda key: agent_of_key(key, "stats"), _rejections, agent_rejected)),
                session.declare_subscriber(gateway_stats_key(args.swarm),
                                           keep(lambda key: 0, _rejections, gateway_rejected)),
                session.declare_subscriber(alarm_key(args.swarm), on_alarm)]
        try:
            while not stop.wait(1.0):
                taken = [denials.popleft() for _ in range(len(denials))]
                nodes = {**{f"agent {i}": c for i, c in list(agent_rejected.items())},
                         **({"gateway": gateway_rejected[0]} if 0 in gateway_rejected else {})}
                for line in alarms(nodes, shown, taken):
                    print(line, flush=True)
                now = time.monotonic()
                silent = {i for i in latest if now - state_heard.get(i, now) > SILENT_S}
                print((REDRAW if redraw else "") + f"swarm {args.swarm}: {len(latest) - len(silent)} agents"
                      + (f", {len(silent)} silent" if silent else "") + (f", unreadable {dict(rejected)}" if rejected else ""))
                for agent in sorted(latest):
                    k, t, x, z, status = latest[agent]
                    if agent in silent:
                        print(f"  agent {agent:>3}  silent for {now - state_heard[agent]:.0f} s (last tick {k})")
                        continue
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
            if feed is not None:
                feed.close()
            if viewer is not None:
                viewer.close()
    return 0
