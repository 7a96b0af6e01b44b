"""Metrics and plots of a networked run, from its recording (``swarm report DIR``).

A run directory holds ``scenario.json`` (the validated scenario with every override applied),
``recording.mcap``, ``plant.json`` (the plant's truth: final state and minima over every
integration step) and, after the report, ``metrics.json`` and the plots.
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from sim_plant.truth import read_truth
from swarm.assembly import Assembly, assemble
from swarm.control.design import reference_equilibrium
from swarm.metrics import compute_metrics
from swarm.outcome import outcome_metrics
from swarm.plots import plot_run
from swarm.recording import RecordingError, read_recording, run_events
from swarm.scenario import Scenario
from swarm.sim.timeseries import TimeSeries
from swarm.wire import (SCHEMA_VERSION, Rejected, agent_of_key, decode_denial, decode_state, decode_stats, decode_status,
                        vehicle_of_key)


def write_run_scenario(run_dir: Path, scenario: Scenario) -> None:
    """Keep the scenario a run is made with in ``run_dir`` (``scenario.json``; :func:`load_run_scenario` reads it)."""
    (run_dir / "scenario.json").write_text(scenario.model_dump_json(indent=1))


def load_run_scenario(run_dir: Path) -> Scenario:
    """The scenario a run was made with.

    Raises
    ------
    RecordingError
        ``run_dir`` is not the directory of a ``swarm run`` (it has no ``scenario.json``).
    """
    try:
        return Scenario.model_validate_json((run_dir / "scenario.json").read_text())
    except (FileNotFoundError, NotADirectoryError):
        what = "no such directory" if not run_dir.exists() else "not the directory of a swarm run (no scenario.json)"
        raise RecordingError(f"{run_dir}: {what}") from None


def series_from_recording(asm: Assembly, path: Path) -> tuple[TimeSeries, dict[int, dict[str, Any]]]:
    """The time series of every agent's state messages, and each agent's final counters.

    Raises
    ------
    RecordingError
        The recording holds agents' messages but not one of their states could be read (another
        wire schema, or another scenario's dimensions): a report of nothing would look like a run
        that never flew. Also raised by :func:`swarm.recording.read_recording` for a file that is
        not a recording.
    """
    s = asm.scenario
    ids = asm.ids
    index = {i: a for a, i in enumerate(ids)}
    q = asm.parameter_columns
    states: dict[int, dict[int, Any]] = {i: {} for i in ids}
    stats: dict[int, dict[str, Any]] = {}
    expected_ticks = int(round(s.simulation.duration / s.control_period))
    unreadable: Counter[str] = Counter()  # state messages that could not be read, by reason
    for _, key, payload in read_recording(path):
        if (sender := agent_of_key(key, "state")) in index:
            try:
                msg = decode_state(payload, sender, s.n, s.m, q)
            except Rejected as err:
                unreadable[err.reason] += 1
                continue
            if msg.k < expected_ticks:  # the first message of a tick is the one the neighbours used
                states[sender].setdefault(msg.k, msg)
        elif (sender := agent_of_key(key, "stats")) in index:
            try:
                stats[sender] = decode_stats(payload, sender).counters
            except Rejected:  # counters that are not an agent's: left out
                continue
    if unreadable and not any(states.values()):
        raise RecordingError(f"{path}: none of its agents' state messages could be read ({dict(unreadable)}); it was "
                             f"written with another wire schema than {SCHEMA_VERSION} or for another scenario")
    heard = [v for v in states.values() if v]
    ticks = max((max(v) + 1 for v in heard), default=0)
    first = max((min(v) for v in heard), default=0)  # the recording may have begun after the flight: from the first
    # tick every agent heard of has a state (before it, where an agent was is not known)
    series = TimeSeries.allocate(ids, max(0, ticks - first), s.n, s.m, q, len(asm.barriers), asm.targets)
    series.t[:] = np.arange(first, ticks) * s.control_period
    for i in ids:
        a = index[i]
        last = None
        for row, k in enumerate(range(first, ticks)):
            msg = states[i].get(k, last)
            if msg is None:
                continue
            last = msg
            series.x[row, a], series.z[row, a], series.delta[row, a], series.u[row, a] = msg.x, msg.z, msg.delta, msg.u
            series.theta[row, a] = msg.theta.reshape(s.m, q)
            series.status[row, a] = msg.status
    series.h[:] = asm.barriers.value(series.x)
    return series, stats


def vehicle_phases(path: Path) -> dict[str, dict[str, Any]]:
    """Each flown vehicle's phases from its recorded status messages: ``phases`` (in order, each once
    per change), ``final`` and its ``detail``, and ``events`` ([time s, phase, detail] per change);
    empty for the paper's plant, which has none."""
    out: dict[str, dict[str, Any]] = {}
    for _, key, payload in read_recording(path):
        vid = vehicle_of_key(key, "status")
        if vid is None:
            continue
        try:
            msg = decode_status(payload, vid)
        except Rejected:
            continue
        entry = out.setdefault(str(vid), {"phases": [], "events": [], "final": None, "detail": ""})
        if not entry["events"] or entry["events"][-1][1:] != [msg.phase, msg.detail]:
            entry["events"].append([round(msg.t, 2), msg.phase, msg.detail])
            if not entry["phases"] or entry["phases"][-1] != msg.phase:
                entry["phases"].append(msg.phase)
        entry["final"], entry["detail"] = msg.phase, msg.detail
    return dict(sorted(out.items(), key=lambda item: int(item[0])))


def run_metrics(asm: Assembly, run_dir: Path) -> tuple[dict[str, Any], TimeSeries]:
    """metrics.json of a run (the ``swarm sim`` schema plus the networked counters)."""
    series, stats = series_from_recording(asm, run_dir / "recording.mcap")
    if not len(series.t):
        raise RecordingError(f"{run_dir / 'recording.mcap'}: no agent's state: the swarm never flew")
    truth = read_truth(run_dir)
    ids = [str(i) for i in asm.ids]
    if truth is not None:
        # a flown vehicle's last true position is where it landed: its formation ends at the last tick
        final_x = series.x[-1] if asm.scenario.vehicles.flown else np.array([truth["final_x"][i] for i in ids])
        final_t = float(series.t[-1]) if asm.scenario.vehicles.flown else float(truth["final_t"])
        min_h = np.array([truth["min_h"][i] for i in ids]).reshape(len(ids), len(asm.barriers))
        min_distance = np.inf if truth["min_distance"] is None else float(truth["min_distance"])
    else:
        final_x, final_t = series.x[-1], float(series.t[-1])
        min_h = series.h.min(axis=0) if len(series.t) else np.zeros((len(ids), len(asm.barriers)))
        pairs = np.triu_indices(len(ids), 1)
        dist = np.linalg.norm(series.x[:, pairs[0]] - series.x[:, pairs[1]], axis=-1)
        min_distance = float(dist.min()) if dist.size else np.inf
    s = asm.scenario
    diverged = not np.all(np.isfinite(final_x))
    metrics = compute_metrics(
        series, final_t, final_x, min_h, min_distance,
        {i: c.get("qp_solves", 0) for i, c in stats.items()}, {i: c.get("qp_infeasible", 0) for i, c in stats.items()},
        diverged, reference_equilibrium(asm.design, asm.graph, asm.targets), asm.design.b,
        None if s.interagent is None else s.interagent.safety_radius,
    )
    outcome_metrics(asm, np.append(series.t, final_t), np.append(series.x, final_x[None], axis=0), metrics)
    metrics["scenario"] = s.name
    metrics["law"] = s.controller.law
    metrics["plant_report_lateness_ms"] = plant_lateness(truth)
    metrics.update(network_counters(asm, stats))
    metrics["vehicles"] = vehicle_phases(run_dir / "recording.mcap")
    metrics["run"] = run_outcome(run_dir / "recording.mcap")
    metrics.update(rejections(run_dir / "recording.mcap"))
    return metrics, series


def rejections(path: Path) -> dict[str, Any]:
    """What the swarm turned away, from the recording: ``gateway_rejected`` (the gateway's latest
    counters, by reason) and ``access_denied`` (the router's access-control alarms: the count of each
    ``"<user> <action> on <key>"``; empty for a swarm that is not secured, or was not attacked)."""
    gateway: dict[str, int] = {}
    denied: dict[str, int] = {}
    for _, key, payload in read_recording(path):
        try:
            if key.endswith("/gateway/stats"):
                gateway = decode_stats(payload, 0).counters.get("messages_rejected", {})
            elif key.endswith("/alarm"):
                alarm = decode_denial(payload)
                denied[f"{alarm.user} {alarm.action} on {alarm.key}"] = alarm.count
        except Rejected:
            continue
    return {"gateway_rejected": gateway, "access_denied": denied}


def run_outcome(path: Path) -> dict[str, Any]:
    """How the run went, from the launcher's events in its recording: ``completed`` (the run reached
    its end), ``ended`` (why it ended), ``events`` ([t s, process, event, detail] of every process
    that exited or was restarted) and ``restarts`` (per process)."""
    events = run_events(path)
    end = next((e for e in reversed(events) if e[1] == "run"), None)
    processes = [e for e in events if e[1] != "run"]
    return {"completed": end is not None and end[2] == "completed",
            "ended": end[3] if end is not None else "the recording stops before the run's end (the launcher was killed)",
            "events": processes,
            "restarts": dict(Counter(e[1] for e in processes if e[2] == "restarted"))}


def network_counters(asm: Assembly, stats: dict[int, dict[str, Any]]) -> dict[str, Any]:
    """The networked run's own metrics, from the agents' final counters."""
    def per_agent(key: str, empty: Any) -> dict[str, Any]:
        return {str(i): stats.get(i, {}).get(key, empty) for i in asm.ids}

    return {
        "commands_clipped": sum(c.get("commands_clipped", 0) for c in stats.values()),
        "parameter_projections": sum(c.get("parameter_projections", 0) for c in stats.values()),
        "messages_received": per_agent("messages_received", {}),
        "messages_rejected": per_agent("messages_rejected", {}),
        "ticks": per_agent("ticks", 0),
        "missed_ticks": per_agent("missed_ticks", 0),
        "gap_ticks": per_agent("gap_ticks", 0),
        "agents_reporting": sorted(stats),
    }


def plant_lateness(truth: dict[str, Any] | None) -> dict[str, Any] | None:
    """How late the bundled plant's reports went out (:func:`sim_plant.server.lateness_summary`);
    None in lockstep or without the bundled plant (``truth`` None)."""
    return None if truth is None else truth.get("report_lateness_ms")


def write_counters(run_dir: Path) -> dict[str, Any]:
    """metrics.json with the networked counters only (a run recorded without its data messages) and
    the plant's report lateness."""
    asm = assemble(load_run_scenario(run_dir))
    _, stats = series_from_recording(asm, run_dir / "recording.mcap")
    counters = network_counters(asm, stats)
    counters["plant_report_lateness_ms"] = plant_lateness(read_truth(run_dir))
    counters["vehicles"] = vehicle_phases(run_dir / "recording.mcap")
    counters["run"] = run_outcome(run_dir / "recording.mcap")
    counters.update(rejections(run_dir / "recording.mcap"))
    (run_dir / "metrics.json").write_text(json.dumps(counters, indent=2) + "\n")
    return counters


def write_report(run_dir: Path, plots: bool = True) -> dict[str, Any]:
    """Re-make metrics.json and the plots of a run directory."""
    asm = assemble(load_run_scenario(run_dir))
    metrics, series = run_metrics(asm, run_dir)
    (run_dir / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    if plots and len(series.t):
        plot_run(series, asm.barriers, list(asm.graph.edges), run_dir, asm.scenario.name, asm.scenario.controller.law)
    return metrics
