"""``swarm plant``: the paper's plant (lockstep or wall clock, for the scenario's duration) or, for
vehicles flown through an autopilot, the plant behind emulated autopilots (real time, until stopped).
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from sim_plant.emulated_server import EmulatedVehicleServer
from sim_plant.server import VehicleServer
from sim_plant.truth import write_truth
from swarm.assembly import assemble
from swarm.runtime.heap import freeze_startup_objects
from swarm.scenario import load_scenario


def main(args: argparse.Namespace) -> int:
    """Serve the plant of ``args.scenario`` (the paper's until its duration; emulated autopilots' until
    stopped), then write plant.json."""
    asm = assemble(load_scenario(args.scenario, args.overrides))
    ports = [int(p) for p in args.ports.split(",")]
    if len(ports) != len(asm.ids):
        print(f"swarm plant: --ports needs {len(asm.ids)} ports, got {len(ports)}", file=sys.stderr)
        return 2
    flown = asm.scenario.vehicles.flown
    if flown and args.clock != "wallclock":
        print("swarm plant: emulated autopilots fly in real time: use --clock wallclock", file=sys.stderr)
        return 2
    server = EmulatedVehicleServer(asm, ports) if flown else VehicleServer(asm, ports)
    freeze_startup_objects()
    signal.signal(signal.SIGTERM, lambda *_: server.stop.set())
    signal.signal(signal.SIGINT, lambda *_: server.stop.set())
    what = f"{asm.scenario.vehicles.default_autopilot()} emulation" if flown else args.clock
    listed = ", ".join(str(port) for port in ports)
    print(f"plant serving {len(ports)} vehicles on udp 127.0.0.1, ports {listed} ({what})", flush=True)
    try:
        if isinstance(server, EmulatedVehicleServer):
            server.run()
        else:
            (server.run_lockstep if args.clock == "lockstep" else server.run_wallclock)()
    except TimeoutError as err:
        print(f"swarm plant: {err}", file=sys.stderr)
        return 1
    finally:
        if args.out:
            write_truth(Path(args.out), server.truth())
        server.close()
    return 0
