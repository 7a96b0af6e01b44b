"""``swarm fault``: inject a fault into a running swarm (a wall-clock ``swarm run``).

The fault is a ``[[faults]]`` table given as ``KIND KEY=VALUE ...`` (TOML values: ``edge=[2,3]``,
``fraction=0.2``), without ``start``: it acts now. It is checked here first (a bad key is named,
exit 2), then sent to the run's launcher (:mod:`swarm.runtime.live_faults`), which checks it
against the swarm and carries it out; its answer is printed (exit 0 when it took the fault, 1 when
it refused it, 2 when no ``swarm run`` of that swarm answered).
"""

from __future__ import annotations

import argparse
import sys
import time

import zenoh

from swarm.fault_spec import FaultError, describe, parse_fault
from swarm.overrides import parse_value
from swarm.runtime.session import config_from_args, open_session
from swarm.wire import encode_fault, fault_request_key

ANSWER_TIMEOUT = 5.0  # s
RETRY_S = 0.2


def _ask(session: zenoh.Session, key: str, payload: bytes) -> list:
    """The replies to one query, asked again until one comes or ``ANSWER_TIMEOUT`` has passed: a new
    session's route to the launcher's queryable may not be known yet (a query that reaches no
    queryable ends at once, without a reply, so it reached nobody and asking again takes nothing twice)."""
    deadline = time.monotonic() + ANSWER_TIMEOUT
    while True:
        replies = list(session.get(key, payload=payload, timeout=max(0.1, deadline - time.monotonic())))
        if replies or time.monotonic() >= deadline:
            return replies
        time.sleep(RETRY_S)


def main(args: argparse.Namespace) -> int:
    table: dict = {"kind": args.kind, "start": 0.0}
    for item in args.keys:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            print(f"swarm fault: {item!r}: expected KEY=VALUE", file=sys.stderr)
            return 2
        if key.strip() == "start":
            print("swarm fault: start: a fault injected into a running swarm acts now", file=sys.stderr)
            return 2
        table[key.strip()] = parse_value(text)
    try:
        fault = parse_fault(table)
    except FaultError as err:
        print(f"swarm fault: {args.kind}: {err}", file=sys.stderr)
        return 2
    with open_session(config_from_args(args)) as session:
        replies = _ask(session, fault_request_key(args.swarm), encode_fault(fault))
    if not replies:
        print(f"swarm fault: no swarm run of swarm {args.swarm!r} answered on {fault_request_key(args.swarm)} "
              f"within {ANSWER_TIMEOUT:g} s (faults are carried out by a wall-clock swarm run)", file=sys.stderr)
        return 2
    code = 0
    for reply in replies:
        if reply.ok is not None:
            print(f"swarm fault: {reply.ok.payload.to_string()}")
        else:
            print(f"swarm fault: refused {describe(fault)}: {reply.err.payload.to_string()}", file=sys.stderr)
            code = 1
    return code
