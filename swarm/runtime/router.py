"""``swarm router``: a Zenoh router in a Python process (eclipse-zenoh in router mode).

The same JSON5 config (``deploy/zenoh/router.json5``) is accepted by zenohd for real deployments.
With ``--alarms SWARM`` the router reports what its access control denies
(:mod:`swarm.runtime.denials`) in its log and on ``swarm/<SWARM>/alarm``.
"""

from __future__ import annotations

import argparse
import signal
import threading
from pathlib import Path

import zenoh

from swarm.runtime.denials import ALARM_EVERY_S, DenialWatch
from swarm.runtime.session import DEFAULT_ROUTER, open_session, router_config
from swarm.wire import DenialMsg, alarm_key, encode_denial


def run_router(listen: list[str], config_file: Path | None, alarms: str | None = None,
               connect: list[str] | None = None) -> int:
    """Serve until SIGTERM or SIGINT; prints ``router listening on ...`` once ready. ``alarms``: the
    swarm whose alarm key gets the access-control denials; ``connect``: other routers to join."""
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    watch = DenialWatch.of_this_process() if alarms is not None else None
    if watch is not None:
        zenoh.try_init_log_from_env()
    with open_session(router_config(listen, config_file, connect)) as session:
        if watch is not None and alarms is not None:
            publisher = session.declare_publisher(alarm_key(alarms))
            watch.publish = lambda user, action, key, count: publisher.put(
                encode_denial(DenialMsg(user, action, key, count)))
        print(f"router listening on {', '.join(listen)} (zid {session.zid()})", flush=True)
        while not stop.wait(ALARM_EVERY_S):
            if watch is not None:
                watch.flush()
        if watch is not None:
            watch.flush()
            watch.publish = None
            publisher.undeclare()
    return 0


def main(args: argparse.Namespace) -> int:
    return run_router(args.listen or [DEFAULT_ROUTER], args.config, args.alarms, args.connect)
