"""An agent that restarts in the middle of a wall-clock flight (a service unit's ``Restart=``) joins
late: it takes its neighbours' latest states from their queryables and starts its reference model
at its vehicle's position, as every agent does at t0."""

import signal
import socket
import time

import numpy as np
import pytest
import zenoh

from conftest import SCENARIOS
from swarm.runtime.ports import free_port, free_ports
from swarm.runtime.session import session_config
from swarm.wire import decode_stats, observe_state, state_key, stats_key

SCENARIO = SCENARIOS / "rates" / "ring_50hz.toml"  # agent 3's graph neighbours: 2 and 4
SWARM = "late_join"
DURATION = 15.0  # s: the restarted agent has 13 s to start again
KILL_AT_TICK = 100  # 2 s into the flight


def _wait_until(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


def _tick_x_z(payload: bytes) -> tuple[int, np.ndarray, np.ndarray]:
    k, _, x, z, _ = observe_state(payload, 3)
    return k, x, z


@pytest.mark.timeout(240)
def test_a_restarted_agent_joins_late_with_its_neighbours_states_and_its_vehicles_position(nodes, tmp_path):
    router = f"tcp/127.0.0.1:{free_port(socket.SOCK_STREAM)}"
    ports = ",".join(str(p) for p in free_ports(socket.SOCK_DGRAM, 4))
    common = ["--scenario", str(SCENARIO), "--set", f"simulation.duration={DURATION}", "--clock", "wallclock"]
    zenoh_args = ["--swarm", SWARM, "--connect", router]
    nodes("router", "--listen", router)
    time.sleep(1.5)
    states: list[tuple[int, np.ndarray, np.ndarray]] = []  # agent 3's (k, x, z), in arrival order
    stats: list[bytes] = []
    with zenoh.open(session_config("peer", [router])) as session:
        subs = [session.declare_subscriber(state_key(SWARM, 3), lambda sample: states.append(_tick_x_z(bytes(sample.payload)))),
                session.declare_subscriber(stats_key(SWARM, 3), lambda sample: stats.append(bytes(sample.payload)))]
        try:
            plant = nodes("plant", *common, "--ports", ports, "--out", str(tmp_path))
            nodes("gateway", *common, *zenoh_args, "--ports", ports)
            agents = {i: nodes("agent", *common, *zenoh_args, "--id", str(i)) for i in (1, 2, 3, 4)}
            _wait_until(lambda: bool(states) and states[-1][0] >= KILL_AT_TICK, 150, f"agent 3 at tick {KILL_AT_TICK}")
            agents[3].send_signal(signal.SIGKILL)
            agents[3].wait(timeout=10)
            before = len(states)
            last_tick = states[-1][0]
            agents[3] = nodes("agent", *common, *zenoh_args, "--id", "3")
            for i, proc in (("plant", plant), *agents.items()):
                assert proc.wait(timeout=120) == 0, f"{i} exited with status {proc.returncode}"
            _wait_until(lambda: bool(stats), 10, "the restarted agent's counters")
        finally:
            for sub in subs:
                sub.undeclare()
    joined = [s for s in states[before:] if s[0] > last_tick]
    assert joined, "the restarted agent never stepped"
    k0, x0, z0 = joined[0]
    assert k0 > last_tick and np.array_equal(z0, x0)  # the reference model starts at the vehicle's position
    gaps = [float(np.linalg.norm(x - z)) for _, x, z in joined]  # ||x - z|| (m) from there on
    settled = gaps[len(gaps) * 4 // 5:]  # the last fifth of the flight: tracking, however slow the host was
    assert settled and max(settled) < 0.5, (max(gaps), max(settled))
    counters = decode_stats(stats[-1], 3).counters
    assert "future_tick" not in counters["messages_rejected"], counters["messages_rejected"]  # the queried states count
    assert set(counters["messages_received"]) == {"2", "4"}
    assert counters["ticks"] >= len(joined) > 0
