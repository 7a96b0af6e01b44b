"""``swarm record``: record a swarm that runs elsewhere (``deploy/two_host/``, service units) into a run
directory that ``swarm report`` reads, as ``swarm run`` does for the swarm it starts.

It prints ``recording swarm ...`` once subscribed: start the flight after that line, or its first
ticks are not in the recording (the report then begins where every agent was first heard).
The directory gets the scenario (``scenario.json``) and the recording of every agent's and vehicle's
messages (``recording.msgpack``); the recording ends once every agent of the scenario has sent its
closing counters (``agent/<i>/stats``: its flight is over), or on SIGINT / SIGTERM, and then
``metrics.json`` and the plots are made from it. The bundled plant's truth (``plant.json``) counts
where the plant writes it into the same directory (``swarm plant --out``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from swarm.recording import Recorder
from swarm.runtime.interrupts import Interrupted, ignore_stop_signals, raise_on_stop_signals
from swarm.runtime.report import write_report, write_run_scenario
from swarm.runtime.session import config_from_args, open_session
from swarm.scenario import Scenario, load_scenario
from swarm.wire import stats_key

POLL_S = 0.1
SUMMARY = ("safe", "converged", "min_h", "final_formation_error", "min_interagent_distance")


def record(scenario: Scenario, swarm: str, out: Path, session_args: argparse.Namespace) -> bool:
    """Record until every agent has closed (True) or a stop signal (False); writes ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    write_run_scenario(out, scenario)
    closing = {stats_key(swarm, a.id) for a in scenario.agents}
    with open_session(config_from_args(session_args)) as session:
        rec = Recorder(session, swarm, out / "recording.msgpack")
        print(f"recording swarm {swarm} ({scenario.name}, {len(scenario.agents)} agents) into {out}", file=sys.stderr,
              flush=True)
        done = False
        try:
            raise_on_stop_signals()
            while not closing <= rec.latest.keys():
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
    print(f"wrote {args.out}/metrics.json, recording.msgpack, plots" + ("" if done else " (the recording was stopped early)"))
    return 0 if done else 130
