"""Supervision in a wall-clock run: an agent killed mid-flight is restarted, resumes from its persisted
state and the formation comes back, its vehicle held in position by the gateway and the plant meanwhile."""

import json
import os
import signal
import time

import pytest

from swarm.recording import read_recording
from swarm.wire import agent_of_key, decode_state, decode_stats

from conftest import SCENARIOS, all_gone, finish, start_run, wait_started

RING_50HZ = SCENARIOS / "rates" / "ring_50hz.toml"  # 20 s at 50 Hz; the paper's plant, unstable under zero input


def wait_for_tick(recording, agent: int, tick: int, timeout: float = 120.0) -> None:
    """Return once the recording holds a state of ``agent`` at ``tick`` or later."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if recording.exists():
            for _, key, payload in read_recording(recording):
                if agent_of_key(key, "state") == agent and decode_state(payload, agent, 2, 2, 8).k >= tick:
                    return
        time.sleep(0.5)
    pytest.fail(f"agent {agent} not at tick {tick} after {timeout} s")


@pytest.mark.timeout(240)
def test_an_agent_killed_mid_flight_is_restarted_and_the_formation_comes_back(tmp_path):
    proc = start_run(RING_50HZ, tmp_path, "--clock", "wallclock", "--quiet")
    _, pids = wait_started(proc)
    wait_for_tick(tmp_path / "recording.msgpack", 3, 100)  # 2 s into the flight
    os.kill(pids[-2], signal.SIGKILL)  # router, plant, gateway, agents 1..4
    code, _, err = finish(proc, 200)
    assert code == 0, err[-3000:]
    assert all_gone(pids)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["run"]["completed"] and metrics["run"]["restarts"] == {"agent 3": 1}
    assert metrics["safe"] and metrics["min_h"] > 0.0
    assert metrics["final_formation_error"] < 0.05  # m
    plant = json.loads((tmp_path / "plant.json").read_text())
    assert plant["held_periods"] > 0  # vehicle 3 was held while its agent was gone
    stats = [decode_stats(payload, 3).counters for _, key, payload in read_recording(tmp_path / "recording.msgpack")
             if agent_of_key(key, "stats") == 3]
    assert len(stats) == 1 and stats[0]["resumed_from_tick"] >= 90  # its persisted state (every 10 ticks)
    assert stats[0]["state_file_refused"] == 0
