"""Two hosts in two network namespaces joined by a veth pair: router, plant and gateway on A, agents on B."""

import json
import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import SCENARIOS, run_metrics, wait_for_line

SCENARIO = SCENARIOS / "rates" / "ring_50hz.toml"
OVERRIDES = ["--set", "simulation.duration=2"]
A_ADDR, B_ADDR = "10.213.0.1", "10.213.0.2"


def ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=10)


@pytest.fixture
def two_hosts():
    if os.geteuid() != 0 or shutil.which("ip") is None:
        pytest.skip("needs root and iproute2 to create network namespaces")
    tag = str(os.getpid())[-5:]
    a, b, va, vb = f"zsa{tag}", f"zsb{tag}", f"zva{tag}", f"zvb{tag}"
    if ip("netns", "add", a).returncode != 0:
        pytest.skip(f"cannot create network namespaces here: {ip('netns', 'add', a).stderr.strip()}")
    try:
        steps = [("netns", "add", b), ("link", "add", va, "type", "veth", "peer", "name", vb),
                 ("link", "set", va, "netns", a), ("link", "set", vb, "netns", b),
                 ("-n", a, "addr", "add", f"{A_ADDR}/24", "dev", va), ("-n", b, "addr", "add", f"{B_ADDR}/24", "dev", vb),
                 ("-n", a, "link", "set", va, "up"), ("-n", b, "link", "set", vb, "up"),
                 ("-n", a, "link", "set", "lo", "up"), ("-n", b, "link", "set", "lo", "up")]
        for step in steps:
            done = ip(*step)
            if done.returncode != 0:
                pytest.skip(f"cannot set up the veth pair: ip {' '.join(step)}: {done.stderr.strip()}")
        yield a, b
    finally:
        ip("netns", "del", a)
        ip("netns", "del", b)


@pytest.mark.timeout(180)
@pytest.mark.parametrize("secure", [False, True], ids=["open", "secured"])
def test_lockstep_across_two_hosts_reproduces_the_simulator(two_hosts, nodes, tmp_path, secure):
    """As deploy/two_host/ runs it; secured, with the files of ``swarm secure`` (every process a client
    of the router with its own credentials), as docs/security.md deploys it."""
    a, b = two_hosts
    router = f"tcp/{A_ADDR}:7447"
    ports = "14561,14562,14563,14564"
    swarm = ["--swarm", "two_host"]
    folder = tmp_path / "secure"
    if secure:
        made = subprocess.run([sys.executable, "-m", "swarm.cli", "secure", str(SCENARIO), *OVERRIDES, "--router", router,
                               "--out", str(folder), "--swarm", "two_host"], capture_output=True, text=True, timeout=60)
        assert made.returncode == 0, made.stderr

    def session(user: str, address: str) -> list[str]:
        return ["--config", str(folder / f"{user}.json5")] if secure else ["--connect", router, "--listen", f"tcp/{address}:0"]

    def start(ns: str, *argv: str) -> subprocess.Popen:
        return nodes(*argv, prefix=("ip", "netns", "exec", ns))

    start(a, "router", "--listen", router, *(["--config", str(folder / "router.json5"), "--alarms", "two_host"] if secure else []))
    time.sleep(1.5)
    recorder = start(a, "record", "--scenario", str(SCENARIO), *OVERRIDES, *swarm, *session("monitor", A_ADDR),
                     "--out", str(tmp_path))
    wait_for_line(next(tmp_path.glob("record-*.log")), "recording swarm", 60.0, recorder)  # subscribed: fly
    plant = start(a, "plant", "--scenario", str(SCENARIO), *OVERRIDES, "--ports", ports, "--out", str(tmp_path))
    start(a, "gateway", "--scenario", str(SCENARIO), *OVERRIDES, *swarm, "--ports", ports, *session("gateway", A_ADDR))
    agents = [start(b, "agent", "--scenario", str(SCENARIO), *OVERRIDES, *swarm, "--id", str(i),
                    *session(f"agent-{i}", B_ADDR)) for i in (1, 2, 3, 4)]
    for p in [plant, *agents, recorder]:
        assert p.wait(timeout=150) == 0, "\n".join(f.read_text(errors="replace")[-400:] for f in tmp_path.glob("*.log"))
    truth = json.loads((tmp_path / "plant.json").read_text())
    sim = run_metrics("rates/ring_50hz", overrides=("simulation.duration=2",))
    for i in "1234":
        assert np.allclose(truth["final_x"][i], sim["final_positions"][i], atol=1e-6, rtol=0)
    recorded = json.loads((tmp_path / "metrics.json").read_text())  # swarm record's report of the same flight
    assert recorded["run"]["completed"] and recorded["safe"]
    assert recorded["messages_received"].keys() == {"1", "2", "3", "4"}
    assert recorded["ticks"] == {i: 100 for i in "1234"}  # the whole flight (2 s at 50 Hz), to the closing counters
    if secure:  # nothing any process of the swarm does was denied
        assert "access control denied" not in next(tmp_path.glob("*router*.log")).read_text(errors="replace")
