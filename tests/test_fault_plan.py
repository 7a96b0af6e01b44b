"""The launcher's fault plan on real child processes (``sleep``): kills with and without a restart,
freezes and their SIGCONT, and a fault that finds its process gone."""

import time
from pathlib import Path

import pytest

from swarm.fault_spec import parse_fault
from swarm.runtime.children import Launch
from swarm.runtime.fault_plan import FaultPlan
from swarm.runtime.launcher import _refusal
from swarm.supervision_spec import SupervisionSpec

pytestmark = pytest.mark.timeout(60)


def state_of(pid: int) -> str:
    """The kernel's one-letter state of a process (R, S, T for stopped, Z, ...)."""
    return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]


def launch_of(tmp_path: Path, *names: str) -> Launch:
    (tmp_path / "logs").mkdir()
    launch = Launch(tmp_path)
    for name in names:
        launch.start_program(name, ["sleep", "30"], must_finish=True)
    return launch


def test_kills_freezes_and_a_fault_on_a_process_that_is_gone(tmp_path):
    launch = launch_of(tmp_path, "agent 1", "agent 2", "agent 3")
    notes = []
    faults = [parse_fault(t) for t in (
        {"kind": "agent_kill", "agent": 1, "start": 1.0, "restart_after": 2.0},
        {"kind": "agent_kill", "agent": 2, "start": 1.0},
        {"kind": "agent_freeze", "agent": 3, "start": 2.0, "duration": 0.5},
        {"kind": "agent_kill", "agent": 1, "start": 2.0},  # agent 1 is dead, waiting for its restart
        {"kind": "link_drop", "edge": [1, 2], "start": 2.0, "duration": 1.0})]  # the agents' to apply: noted
    plan = FaultPlan(faults)
    a1, a2, a3 = (launch.named()[f"agent {i}"] for i in (1, 2, 3))
    try:
        plan.apply(None, 0.0, launch.named(), lambda *e: notes.append(e))  # before the flight: nothing
        assert notes == [] and plan.pending()
        plan.apply(1.0, 10.0, launch.named(), lambda *e: notes.append(e))
        assert a1.proc.wait(5) == -9 and a1.restart_at == 12.0 and not a1.retired
        assert a2.proc.wait(5) == -9 and a2.retired and a2.restart_at is None
        assert launch.failed() is None  # neither death is the run's failure
        plan.apply(2.0, 11.0, launch.named(), lambda *e: notes.append(e))
        time.sleep(0.2)
        assert state_of(a3.proc.pid) == "T"  # stopped
        assert a1.restart_at == 12.0 and not a1.retired  # the second kill found it gone: it is still restarted
        assert ("agent 1", "not running", "agent_kill finds it not running") in notes
        plan.apply(2.0, 11.6, launch.named(), lambda *e: notes.append(e))  # the freeze's 0.5 s are over
        time.sleep(0.2)
        assert state_of(a3.proc.pid) in "RS" and ("agent 3", "resumed", "SIGCONT") in notes
        assert [n[1] for n in notes if n[0] == "fault"] == ["agent_kill", "agent_kill", "agent_freeze", "agent_kill",
                                                            "link_drop"]
        assert not plan.pending()
        assert [c.name for c in launch.due(12.0)] == ["agent 1"]
        launch.restart(a1)
        assert a1.proc.poll() is None and a1.restarts == 1 and a1.planned == 1  # a fault's: not of max_restarts
        assert _refusal(a1, SupervisionSpec(max_restarts=1), "wallclock", False) is None
    finally:
        launch.stop_all()
    assert launch.finished() is False  # sleep was stopped, not finished (agent 2's retired exit is not asked for)
