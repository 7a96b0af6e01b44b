"""Zenoh session configuration shared by every process, and the common command-line flags.

Every node opens a peer session that listens on loopback (an unset listen endpoint would mean
every interface, and peers reach each other directly only when each listens), connects to the
router, has multicast scouting off, fast reconnect, a 1 s handshake timeout and a 10 s lease.

- **Lease** (a link that hears nothing for it is closed; the lease that counts is the one of the
  node that goes silent, so every node sets it). It is not what detects a dead or silent node - a
  killed process's sockets close at once, and agents and the gateway judge data by its age - so it
  is kept long enough to ride out a short cut: with 3 s, a 3 s cut of one agent's lossy link (or
  TCP's own retransmission back-off under 20 % loss) closed its links, the whole session was opened
  again over the lossy link, and the agent was cut off for 10-20 s; with 10 s, for the cut.
- **Handshake timeout** (``transport/unicast/open_timeout`` and ``accept_timeout``, 10 s by
  default): a link whose handshake lost a packet is retried after 1 s instead of 10.

On a lossy network give every node a mixed-reliability UDP endpoint, ``udp/A:P?rel=1;mixed_rel=1``
(listen and connect alike): one QUIC connection per pair of nodes, whose reliable stream carries the
declarations, queries and liveliness tokens and whose datagrams carry the data - states, commands,
telemetry, published best effort - so that a lost datagram is one lost message. Over TCP a lost
packet holds up every message behind it until it is sent again: with 20 % of one agent's packets
lost that agent stepped 25 times in 20 s and never reached its target. A TCP endpoint beside a
plain UDP one opens two links independently: a session whose UDP link comes up first sends its
declarations over it (Zenoh takes any link when none is reliable), where a lost one is not sent
again; one whose UDP link never comes up sends its data over TCP. (``max_links`` is 2 for any
``udp/`` endpoint: each node of a pair may open a link to the other.) A link that a peer found by gossip is tried once, over
the first endpoint that answers; a ``--connect`` endpoint is retried until its link is up. So on a
lossy network each node connects, by fixed ports, to the nodes it exchanges data with (an agent to
the router, the gateway and its neighbours) - docs/faults.md.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import zenoh

DEFAULT_ROUTER = "tcp/127.0.0.1:7447"
LEASE_MS = 10000
HANDSHAKE_TIMEOUT_MS = 1000
RETRY = {"period_init_ms": 100, "period_max_ms": 500, "period_increase_factor": 2}  # back within 0.5 s of a router
COMPACT_RUNTIME = "(app: (worker_threads: 1), acc: (handover: app), net: (handover: app), rx: (handover: app), tx: (handover: app))"


def use_compact_runtime() -> None:
    """Run this process's Zenoh I/O on one thread, unless ``ZENOH_RUNTIME`` says otherwise.

    Zenoh's default spreads each session over several runtimes (app, acc, net, rx, tx), so a
    message crosses threads - one wake-up each - between socket and handler. A swarm node has a
    handful of links and a few hundred messages a second: one thread does the work with fewer
    wake-ups (less CPU per message). Call it before the first session opens.
    """
    os.environ.setdefault("ZENOH_RUNTIME", COMPACT_RUNTIME)


def add_session_args(parser: argparse.ArgumentParser) -> None:
    """--mode --connect --listen --config, as every zenoh-swarm process takes them."""
    parser.add_argument("--mode", choices=["peer", "client"], default=None,
                        help="Zenoh session mode (default: the --config file's, else peer)")
    parser.add_argument("--connect", action="append", default=None, metavar="ENDPOINT",
                        help=f"router/peer endpoint to connect to (repeatable; default: the --config file's, else "
                             f"{DEFAULT_ROUTER})")
    parser.add_argument("--listen", action="append", default=None, metavar="ENDPOINT",
                        help="endpoint to listen on (repeatable; default tcp/127.0.0.1:0 for peers)")
    parser.add_argument("--config", type=Path, help="Zenoh JSON5 config file (the flags above override it)")


def session_config(mode: str | None = "peer", connect: list[str] | None = None, listen: list[str] | None = None,
                   config_file: Path | None = None) -> zenoh.Config:
    """A zenoh.Config for one process.

    Parameters
    ----------
    mode : {"peer", "client"}, optional
        None: the config file's mode, else peer.
    connect : list of str, optional
        Endpoints to connect to; default the config file's, else the local router.
    listen : list of str, optional
        Endpoints to listen on; default ``tcp/127.0.0.1:0`` for a peer, none for a client.
    config_file : Path, optional
        A JSON5 file loaded first.
    """
    cfg = zenoh.Config.from_file(str(config_file)) if config_file else zenoh.Config()
    mode = mode or json.loads(cfg.get_json("mode")) or "peer"
    connect = connect or json.loads(cfg.get_json("connect/endpoints")) or [DEFAULT_ROUTER]
    cfg.insert_json5("mode", json.dumps(mode))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    cfg.insert_json5("connect/endpoints", json.dumps(connect))
    cfg.insert_json5("connect/retry", json.dumps(RETRY))
    if mode == "peer":
        cfg.insert_json5("listen/endpoints", json.dumps(listen or ["tcp/127.0.0.1:0"]))
    elif listen:
        cfg.insert_json5("listen/endpoints", json.dumps(listen))
    _transport(cfg, [*connect, *(listen or [])])
    return cfg


def _transport(cfg: zenoh.Config, endpoints: list[str]) -> None:
    """The lease and the handshake timeouts, and two links to a node where the endpoints include a
    UDP one (see the module)."""
    cfg.insert_json5("transport/link/tx/lease", str(LEASE_MS))
    cfg.insert_json5("transport/unicast/open_timeout", str(HANDSHAKE_TIMEOUT_MS))
    cfg.insert_json5("transport/unicast/accept_timeout", str(HANDSHAKE_TIMEOUT_MS))
    if any(e.startswith("udp/") for e in endpoints):
        cfg.insert_json5("transport/unicast/max_links", "2")


@contextmanager
def open_session(cfg: zenoh.Config) -> Iterator[zenoh.Session]:
    """``zenoh.open(cfg)``, closed on the way out. A close that times out (Zenoh waits for links
    that are down, e.g. across a cut network) is reported on stderr instead of raised: the process
    has done its work and exits."""
    session = zenoh.open(cfg)
    try:
        yield session
    finally:
        try:
            session.close()
        except zenoh.ZError as err:
            print(f"zenoh: closing the session: {err}", file=sys.stderr, flush=True)


def config_from_args(args: argparse.Namespace) -> zenoh.Config:
    """session_config from parsed common flags."""
    return session_config(args.mode, args.connect, args.listen, args.config)


def router_config(listen: list[str], config_file: Path | None = None, connect: list[str] | None = None) -> zenoh.Config:
    """Config of the Python router: router mode on the given endpoints, multicast off, and connected
    to the routers ``connect`` names (retrying as the sessions do: routers of one swarm form one network)."""
    cfg = zenoh.Config.from_file(str(config_file)) if config_file else zenoh.Config()
    cfg.insert_json5("mode", '"router"')
    cfg.insert_json5("listen/endpoints", json.dumps(listen))
    if connect:
        cfg.insert_json5("connect/endpoints", json.dumps(connect))
        cfg.insert_json5("connect/retry", json.dumps(RETRY))
    _transport(cfg, [*listen, *(connect or [])])
    cfg.insert_json5("scouting/multicast/enabled", "false")
    return cfg
