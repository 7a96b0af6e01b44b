"""``swarm router``: a Zenoh router in a Python process (eclipse-zenoh in router mode).

The same JSON5 config (``deploy/zenoh/router.json5``) is accepted by zenohd for real deployments.
"""

from __future__ import annotations

import argparse
import signal
import threading
from pathlib import Path

import zenoh

from swarm.runtime.session import DEFAULT_ROUTER, router_config


def run_router(listen: list[str], config_file: Path | None) -> int:
    """Serve until SIGTERM or SIGINT; prints ``router listening on ...`` once ready."""
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    with zenoh.open(router_config(listen, config_file)) as session:
        print(f"router listening on {', '.join(listen)} (zid {session.zid()})", flush=True)
        stop.wait()
    return 0


def main(args: argparse.Namespace) -> int:
    return run_router(args.listen or [DEFAULT_ROUTER], args.config)
