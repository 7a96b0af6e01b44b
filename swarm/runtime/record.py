"""``swarm record``: record a swarm that runs elsewhere (``deploy/two_host/``, service units) into a run
directory that ``swarm report`` reads, as ``swarm run`` does for the swarm it starts.

It prints ``recording swarm ...`` once subscribed: start the flight after that line, or its first
ticks are not in the recording (the report then begins where every agent was first heard).
The directory gets the scenario (``scenario.json``) and the recording of every agent's and vehicle's
messages (``recording.mcap``); the recording ends once the newest counters of every agent of the
scenario are its closing ones (``agent/<i>/stats`` with ``closed``: its flight is over; an agent that
a supervisor restarts flies on and is waited for), or on SIGINT / SIGTERM, and then
``metrics.json`` and the plots are made from it. The bundled plant's truth (``plant.json``) counts
where the plant writes it into the same directory (``swarm plant --out``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from swarm.assembly import assemble
from swarm.recording import Recorder
from swarm.runtime.interrupts import Interrupted, ignore_stop_signals, raise_on_stop_signals
from swarm.runtime.report import write_report, write_run_scenario
from swarm.runtime.session import config_from_args, open_session
from swarm.scenario import Scenario, load_scenario
from swarm.wire import Rejected, decode_stats, stats_key

POLL_S = 0.1
SUMMARY = ("safe", "converged", "min_h", "final_formation_error", "min_interagent_distance")


def closed_agents(rec: Recorder, swarm: str, scenario: Scenario) -> set[int]:
    """The agents whose newest counters are their closing ones (an agent restarted since sends live
    counters again: it is flying)."""
    out = set()
    for agent in scenario.agents:
        payload = rec.latest.get(stats_key(swarm, agent.id))
        try:
            if payload is not None and decode_stats(payload, agent.id).counters.get("closed") == 1:
                out.add(agent.id)
        except Rejected:
            continue
    return out


def record(scenario: Scenario, swarm: str, out: Path, session_args: argparse.Namespace) -> bool:
    """Record until every agent has closed (True) or a stop signal (False); writes ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    write_run_scenario(out, scenario)
    with open_session(config_from_args(session_args)) as session:
        rec = Recorder(session, swarm, out / "recording.mcap", asm=assemble(scenario))
        print(f"recording swarm {swarm} ({scenario.name}, {len(scenario.agents)} agents) into {out}", file=sys.stderr,
              flush=True)
        done = False
        try:
            raise_on_stop_signals()
            while closed_agents(rec, swarm, scenario) != {a.id for a in scenario.agents}:
                time.sleep(POLL_S)
            done = True
        except Interrupted:
            pass
        finally:
            ignore_stop_signals()
            rec.note("run", "completed" if done else "ended", "every agent closed" if done else "stopped by a signal")
            rec.close()
    return done


def main(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario, args.overrides)
    done = record(scenario, args.swarm, args.out, args)
    metrics = write_report(args.out)
    print(json.dumps({k: metrics[k] for k in SUMMARY}, indent=2))
    print(f"wrote {args.out}/metrics.json, recording.mcap, plots" + ("" if done else " (the recording was stopped early)"))
    return 0 if done else 130
