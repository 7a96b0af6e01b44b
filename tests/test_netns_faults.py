"""The swarm over a real network that loses, cuts and delays: each agent on its own host (a network
namespace), the router, the plant and the gateway on another, all on one bridge where the kernel
makes the faults (tests/netlab.py). Skipped, with the reason, where namespaces cannot be made."""

import json
import os
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from swarm.assembly import assemble
from swarm.scenario import load_scenario

from conftest import SCENARIOS, wait_for_line
from netlab import Lab, LabUnavailable, delay_problem

LOSSY = SCENARIOS / "faults" / "netns_lossy.toml"
AGENTS = (1, 2, 3, 4)
PORTS = "14571,14572,14573,14574"
pytestmark = pytest.mark.timeout(240)


def unavailable(reason: str) -> None:
    """Skip, saying why - or fail where the namespaces are required (SWARM_REQUIRE_NETNS=1, as in CI)."""
    if os.environ.get("SWARM_REQUIRE_NETNS") == "1":
        pytest.fail(f"SWARM_REQUIRE_NETNS=1: {reason}")
    pytest.skip(reason)


@pytest.fixture
def lab():
    try:
        lab = Lab(["ground", *(f"agent{i}" for i in AGENTS)])
    except LabUnavailable as err:
        unavailable(str(err))
    try:
        yield lab
    finally:
        lab.close()


def endpoint(flag: str, address: str, port: int) -> list[str]:
    """``flag`` with the mixed-reliability UDP endpoint of ``address``: one QUIC connection per pair of
    nodes, with a reliable stream for declarations and datagrams for the data (a lost datagram is one
    lost message; over TCP it holds up every later one until it is sent again) - docs/faults.md."""
    return [flag, f"udp/{address}:{port}?rel=1;mixed_rel=1"]


ROUTER_PORT, GATEWAY_PORT, AGENT_PORT = 7447, 7450, 7460
RING = {1: (2, 4), 2: (1, 3), 3: (2, 4), 4: (3, 1)}


def start_swarm(lab: Lab, nodes, out: Path) -> subprocess.Popen:
    """Router, plant and gateway on ``ground``, agent i on ``agent<i>``, peers over the bridge, in wall
    clock, each node on a mixed-reliability UDP endpoint at a fixed port, each agent connected to the
    router, the gateway and its neighbours (a gossiped link is tried once; these are retried until up -
    docs/faults.md); the plant's process (it ends the flight)."""
    ground = lab.addresses["ground"]
    common = ["--scenario", str(LOSSY), "--clock", "wallclock"]
    zenoh = ["--swarm", "netns", *endpoint("--connect", ground, ROUTER_PORT)]
    nodes("router", *endpoint("--listen", ground, ROUTER_PORT), prefix=lab.prefix("ground"))
    time.sleep(1.5)
    plant = nodes("plant", *common, "--ports", PORTS, "--out", str(out), prefix=lab.prefix("ground"))
    nodes("gateway", *common, *zenoh, "--ports", PORTS, *endpoint("--listen", ground, GATEWAY_PORT), prefix=lab.prefix("ground"))
    for i in AGENTS:
        peers = [arg for j in RING[i] for arg in endpoint("--connect", lab.addresses[f"agent{j}"], AGENT_PORT)]
        nodes("agent", *common, *zenoh, *endpoint("--connect", ground, GATEWAY_PORT), *peers, "--id", str(i),
              *endpoint("--listen", lab.addresses[f"agent{i}"], AGENT_PORT), prefix=lab.prefix(f"agent{i}"))
    return plant


def wait_for_flight(out: Path, after: float) -> None:
    """Return ``after`` s (wall clock) into the flight: once the plant says it flies, and that long."""
    log = next(out.glob("plant-*.log"))
    wait_for_line(log, "flying", 120.0)
    time.sleep(after)


def logs(out: Path) -> str:
    """The end of every node's log (what each counted), for a failure's message."""
    return "\n".join(f"{f.name}: {f.read_text(errors='replace')[-600:]}" for f in sorted(out.glob("*.log")))


def flown(out: Path, plant: subprocess.Popen) -> dict:
    """The plant's truth of the whole flight, once it has ended; checked safe and converged."""
    assert plant.wait(timeout=180) == 0, logs(out)
    truth = json.loads((out / "plant.json").read_text())
    asm = assemble(load_scenario(LOSSY))
    final = np.array([truth["final_x"][str(i)] for i in asm.ids])
    error = float(np.linalg.norm(final - asm.targets, axis=1).max())
    assert min(min(h) for h in truth["min_h"].values()) >= 0.0, truth["min_h"]  # never inside an obstacle
    assert truth["min_distance"] is None or truth["min_distance"] > 0.5  # nor two vehicles within the safety radius
    assert error < 0.05, f"{error}\n{logs(out)}"  # the formation reached
    return truth


def test_an_agent_on_a_lossy_link_cut_off_for_3_s_leaves_the_swarm_safe_and_converged(lab, nodes, tmp_path):
    lab.loss(20, "agent3")
    plant = start_swarm(lab, nodes, tmp_path)
    wait_for_flight(tmp_path, 4.0)
    lab.blackout("agent3")
    time.sleep(3.0)
    cut = lab.restore("agent3")
    flown(tmp_path, plant)
    lost = lab.dropped()["loss"]
    assert lost > 500 and cut > 100, (lost, cut)  # the network did lose, and cut agent 3 off


def test_a_delayed_link_between_agents_leaves_the_swarm_safe_and_converged(lab, nodes, tmp_path):
    problem = delay_problem()
    if problem is not None:
        unavailable(problem)
    lab.delay("agent2", 100.0, to=["agent1", "agent3"])  # its states reach its neighbours 0.1 s late
    plant = start_swarm(lab, nodes, tmp_path)
    flown(tmp_path, plant)
    held = lab.stop_delays()
    assert held[0] > 1000, held  # agent 2's packets to them went through the queue, each held 100 ms
