"""``swarm gateway``: the bundled plant's bridge, or vehicles flown through their autopilots.

The scenario decides: with ``vehicles.backend = "plant"`` and no autopilot the gateway bridges the
paper's plant on ``--ports`` (:class:`gateway.bridge.Gateway`, lockstep or wall clock); otherwise it
flies the vehicles on ``--links`` or, by default, the scenario's ``agents[k].vehicle.link``
(:class:`gateway.flight_gateway.FlightGateway`, wall clock).
"""

from __future__ import annotations

import argparse
import signal
import sys


from gateway.bridge import Gateway
from gateway.flight_gateway import FlightError, FlightGateway
from gateway.link import LinkError
from swarm.assembly import agents_in_order
from swarm.runtime.heap import freeze_startup_objects
from swarm.runtime.session import config_from_args, open_session, use_compact_runtime
from swarm.scenario import load_scenario


def _links(args: argparse.Namespace) -> list[str]:
    if args.links:
        return args.links.split(",")
    scenario = load_scenario(args.scenario, args.overrides)
    return [a.vehicle.link if a.vehicle is not None and a.vehicle.link else "" for a in agents_in_order(scenario)]


def main(args: argparse.Namespace) -> int:
    use_compact_runtime()
    scenario = load_scenario(args.scenario, args.overrides)
    vehicles = scenario.vehicles
    flown = vehicles.flown
    if not flown and not args.ports:
        print("swarm gateway: the bundled plant's vehicles need --ports", file=sys.stderr)
        return 2
    if flown and args.clock == "lockstep":
        print("swarm gateway: vehicles flown through an autopilot fly in real time: use --clock wallclock",
              file=sys.stderr)
        return 2
    age_limit = vehicles.age_limit(scenario.control_period) if args.command_age_limit is None else args.command_age_limit
    with open_session(config_from_args(args)) as session:
        if flown:
            gw: Gateway = FlightGateway(session, args.swarm, args.scenario, args.overrides, _links(args), age_limit)
        else:
            gw = Gateway(session, args.swarm, args.scenario, args.overrides, [int(p) for p in args.ports.split(",")],
                         args.clock, age_limit)
        freeze_startup_objects()
        signal.signal(signal.SIGTERM, lambda *_: gw.stop.set())
        signal.signal(signal.SIGINT, lambda *_: gw.stop.set())
        print(f"gateway bridging {len(gw.ids)} vehicles ({'flown' if flown else args.clock})", flush=True)
        try:
            if isinstance(gw, FlightGateway):
                gw.fly(args.startup_timeout)
            else:
                gw.wait_for_agents(args.startup_timeout)
                gw.run()
        except (TimeoutError, FlightError, LinkError) as err:
            print(f"swarm gateway: {err}", file=sys.stderr, flush=True)
            return 1
        finally:
            gw.close()
            print(f"gateway: {dict(gw.counts)} rejected {dict(gw.rejections())}", file=sys.stderr, flush=True)
    return 0
