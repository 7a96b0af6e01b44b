"""A secured swarm (``swarm run --secure``): every process authenticated, each allowed only what its
role needs, every attempt beyond it denied by the router and raised as an alarm."""

import io
import json
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import zenoh

from swarm.assembly import assemble
from swarm.control.sensed import SensedAgents
from swarm.graph import Graph
from swarm.scenario import load_scenario
from swarm.runtime.denials import DenialWatch
from swarm.runtime.monitor import alarms
from swarm.runtime.secure import access_rules, write_secure_files
from swarm.runtime.session import session_config
from swarm.wire import (CommandMsg, DenialMsg, StateMsg, TelemetryMsg, command_key, encode_command, encode_state,
                        encode_telemetry, observe_state, state_key, telemetry_key)

from conftest import SCENARIOS, all_gone, finish, run_metrics, start_run, wait_started

RING = SCENARIOS / "paper" / "ring_adaptive_filter.toml"
RING_GRAPH = Graph.from_edges([1, 2, 3, 4], [(1, 2), (2, 3), (3, 4), (4, 1)])
FORGERIES = 40


def granted(user: str, message: str, flow: str, swarm: str = "s") -> set[str]:
    """The keys on which ``user`` may send or be sent ``message``."""
    return {key for rule in access_rules(swarm, RING_GRAPH)[user] if message in rule["messages"] and flow in rule["flows"]
            for key in rule["key_exprs"]}


@pytest.mark.timeout(30)
def test_each_user_may_publish_only_its_own_keys_and_read_only_its_neighbours():
    assert granted("agent-1", "put", "ingress") == {"swarm/s/agent/1/state", "swarm/s/agent/1/cmd", "swarm/s/agent/1/stats"}
    assert granted("agent-1", "declare_subscriber", "ingress") == granted("agent-1", "put", "egress") == {
        "swarm/s/agent/2/state", "swarm/s/agent/4/state", "swarm/s/vehicle/1/telemetry", "swarm/s/fault/live"}
    assert granted("agent-1", "query", "ingress") == {"swarm/s/agent/2/state", "swarm/s/agent/4/state", "swarm/s/fault/live"}
    assert granted("agent-3", "liveliness_token", "ingress") == {"swarm/s/alive/agent/3"}
    assert granted("gateway", "put", "ingress") == {f"swarm/s/vehicle/{i}/{kind}" for i in range(1, 5)
                                                    for kind in ("telemetry", "status")} | {"swarm/s/gateway/stats"}
    assert granted("gateway", "declare_subscriber", "ingress") == {"swarm/s/agent/*/cmd", "swarm/s/fault/live"}
    for observer in ("monitor", "operator"):  # read-only, and ask for faults only
        assert not granted(observer, "put", "ingress") and not granted(observer, "declare_queryable", "ingress")
    assert granted("operator", "query", "ingress") == {"swarm/s/fault"}
    assert all(key.startswith("swarm/s/") for rules in access_rules("s", RING_GRAPH).values() for rule in rules
               for key in rule["key_exprs"])


@pytest.mark.timeout(30)
def test_every_process_gets_its_own_password_readable_by_it_only(tmp_path):
    files = write_secure_files(tmp_path / "secure", "s", RING_GRAPH, "tcp/127.0.0.1:7447")
    users = [line.split(":", 1) for line in (tmp_path / "secure" / "users.txt").read_text().splitlines()]
    assert {u for u, _ in users} == {"agent-1", "agent-2", "agent-3", "agent-4", "gateway", "launcher", "monitor", "operator"}
    assert len({p for _, p in users}) == len(users) and all(len(p) >= 32 for _, p in users)
    for path in (tmp_path / "secure").iterdir():
        assert stat.S_IMODE(path.stat().st_mode) == 0o600, path
    client = json.loads(files.of("agent-2").read_text())
    assert client["mode"] == "client" and "listen" not in client and client["transport"]["auth"]["usrpwd"]["user"] == "agent-2"
    assert json.loads(files.router.read_text())["access_control"]["default_permission"] == "deny"


TRACE = "2026-12-17T17:01:46.0Z TRACE rx-1 ThreadId(09) zenoh::net::routing::interceptor::access_control: "
ZID, FACE = "e90f6519fe545ee8510e273f53def3ab", "Interface(lo)+Username(agent-1)+Transport(Tcp)+e90f6519"


@pytest.mark.timeout(30)
def test_the_denial_watch_raises_attempts_not_the_routers_own_working_out():
    out = io.BytesIO()
    raised: list[tuple] = []
    watch = DenialWatch(io.BytesIO(), out, lambda *alarm: raised.append(alarm))
    lines = [f"{TRACE}ACL (ingress): caching permissions for `swarm/s/agent/2/state` ...",
             *(f"{TRACE}{ZID} on {FACE} is unauthorized to {action} (ingress) on swarm/s/agent/2/state"
               for action in ("Put", "Query", "Declare/Undeclare Queryable")),  # the router working the key out
             f"{TRACE}Using cached result: {ZID} is authorized to Declare Subscriber (ingress) on swarm/s/agent/2/state",
             f"{TRACE}{ZID} on {FACE} is unauthorized to Put (ingress) on swarm/s/agent/3/state",  # attempts
             f"{TRACE}Using cached result: {ZID} is unauthorized to Put (ingress) on swarm/s/agent/3/state",
             f"{TRACE}{ZID} on {FACE} is unauthorized to Put (egress) on swarm/s/agent/4/state",  # withheld from it
             f"{TRACE}{ZID} on {FACE} is authorized to Put (ingress) on swarm/s/agent/1/state",
             "router listening on tcp/127.0.0.1:7447"]
    for line in lines:
        watch.take(("\x1b[2m" + line + "\x1b[0m\n").encode())
    assert dict(watch.denied) == {("agent-1", "Put (ingress)", "swarm/s/agent/3/state"): 2}
    assert watch.withheld == 1
    assert raised == [("agent-1", "Put (ingress)", "swarm/s/agent/3/state", 1)]  # the second within its second
    watch.alarm(("agent-1", "Put (ingress)", "swarm/s/agent/3/state"), now=time.monotonic() + 1.5)
    assert raised[-1] == ("agent-1", "Put (ingress)", "swarm/s/agent/3/state", 2)
    log = out.getvalue().decode()
    assert "router listening" in log and "authorized to" not in log and log.count("access control denied") == 2


@pytest.mark.timeout(30)
def test_the_monitor_alarms_on_what_grew_only():
    shown: dict = {}
    assert alarms({"agent 2": {"stale": 3}}, shown, []) == ["ALARM: agent 2 rejected 3 stale"]
    assert alarms({"agent 2": {"stale": 3}}, shown, []) == []
    assert alarms({"agent 2": {"stale": 5}, "gateway": {}}, shown, [DenialMsg("agent-1", "Put (ingress)", "k", 4)]) == [
        "ALARM: agent 2 rejected 2 stale", "ALARM: access control denied agent-1 Put (ingress) on k (4 so far)"]


def _newest_tick(session: zenoh.Session, key: str, sender: int) -> int:
    """The tick of the next state published on ``key`` (one the session may read)."""
    sub = session.declare_subscriber(key, zenoh.handlers.RingChannel(4))
    try:
        return observe_state(bytes(sub.handler.recv().payload), sender)[0]
    finally:
        sub.undeclare()


def _attack(run_dir: Path, router: str, swarm: str, report: dict) -> None:
    """Try the forgeries a user would fear: without credentials, and with agent 1's and the monitor's."""
    try:
        zenoh.open(session_config("client", [router]))
        report["stranger"] = "opened"
    except zenoh.ZError:
        report["stranger"] = "refused"
    secure = run_dir / "secure"
    with zenoh.open(session_config(config_file=secure / "agent-1.json5")) as agent_1, \
            zenoh.open(session_config(config_file=secure / "monitor.json5")) as monitor:
        k = _newest_tick(agent_1, state_key(swarm, 2), 2) + 2  # ahead of every genuine message: were it taken in
        asm = assemble(load_scenario(RING))
        t, x, far = k * asm.scenario.control_period, np.zeros(2), np.array([50.0, 50.0])
        theta = np.zeros(asm.scenario.m * asm.parameter_columns)
        forged = {state_key(swarm, 3): encode_state(StateMsg(3, k, t, far, far, x, x, theta, 0)),
                  command_key(swarm, 2): encode_command(CommandMsg(2, k, t, np.array([5.0, 5.0]))),
                  telemetry_key(swarm, 2): encode_telemetry(TelemetryMsg(2, k, t, far, x, SensedAgents.nobody(2)))}
        for _ in range(FORGERIES):
            for key, payload in forged.items():
                agent_1.put(key, payload)
            monitor.put(command_key(swarm, 2), forged[command_key(swarm, 2)])
        time.sleep(0.5)
    report["done"] = True


@pytest.mark.timeout(300)
def test_a_secured_swarm_takes_no_forgery_and_flies_as_it_would_without(tmp_path):
    duration = "simulation.duration=4"
    proc = start_run(RING, tmp_path, "--secure", "--set", duration, "--quiet")
    router, pids = wait_started(proc)
    swarm = "paper_ring_adaptive_filter"
    report: dict = {}
    attacker = threading.Thread(target=_attack, args=(tmp_path, router, swarm, report), daemon=True)
    attacker.start()
    code, _, err = finish(proc, 240)
    attacker.join(30)
    assert code == 0, err[-3000:]
    assert all_gone(pids)
    assert report == {"stranger": "refused", "done": True}, report
    net = json.loads((tmp_path / "metrics.json").read_text())
    denied = {f"{user} Put (ingress) on {key}": FORGERIES for user, key in [
        ("agent-1", state_key(swarm, 3)), ("agent-1", command_key(swarm, 2)), ("agent-1", telemetry_key(swarm, 2)),
        ("monitor", command_key(swarm, 2))]}
    assert net["access_denied"] == denied  # every attempt counted where it was stopped
    assert "ALARM: access control denied agent-1 Put (ingress) on " + state_key(swarm, 3) in err
    assert all(not r for r in net["messages_rejected"].values()) and net["gateway_rejected"] == {}  # none got through
    sim = run_metrics("paper/ring_adaptive_filter", overrides=(duration,))  # and the swarm flew as if unattacked
    for i in "1234":
        assert np.allclose(net["final_positions"][i], sim["final_positions"][i], atol=1e-6, rtol=0)
    assert net["safe"] and net["min_h"] == pytest.approx(sim["min_h"], abs=1e-6)


@pytest.mark.timeout(60)
def test_a_secured_run_refuses_a_peer_mesh(tmp_path):
    done = subprocess.run([sys.executable, "-m", "swarm.cli", "run", str(RING), "--secure", "--mode", "peer", "--out",
                           str(tmp_path)], capture_output=True, text=True, timeout=50)
    assert done.returncode == 2 and "peers bypass" in done.stderr
