"""The agent's persisted state: written atomically, read back exactly, and refused with a reason when it
is not this agent's."""

import re

import msgpack
import numpy as np
import pytest

from swarm.runtime.agent_state_file import (AgentState, StateFileError, load_state, save_state, scenario_digest,
                                            state_path)
from swarm.scenario import load_scenario

from conftest import SCENARIOS

pytestmark = pytest.mark.timeout(10)
STATE = AgentState(42, np.arange(16, dtype=float).reshape(2, 8) / 7.0, np.array([1.5, -2.25]))


@pytest.fixture
def saved(tmp_path):
    digest = scenario_digest(load_scenario(SCENARIOS / "rates" / "ring_50hz.toml"))
    path = state_path(tmp_path, 3)
    save_state(path, "s", 3, digest, STATE)
    return path, digest


def test_a_saved_state_reads_back_exactly_and_leaves_no_temporary_file(saved):
    path, digest = saved
    got = load_state(path, "s", 3, digest, (2, 8), 2)
    assert got.k == 42 and np.array_equal(got.theta, STATE.theta) and np.array_equal(got.z, STATE.z)
    assert [p.name for p in path.parent.iterdir()] == ["agent_3.state"]


def test_the_digest_follows_the_scenario_and_its_overrides():
    plain = scenario_digest(load_scenario(SCENARIOS / "rates" / "ring_50hz.toml"))
    changed = scenario_digest(load_scenario(SCENARIOS / "rates" / "ring_50hz.toml", ["filter.alpha0=3"]))
    assert plain == scenario_digest(load_scenario(SCENARIOS / "rates" / "ring_50hz.toml")) != changed


@pytest.mark.parametrize("reader,reason", [
    (("t", 3, None, (2, 8), 2), "the state of another swarm: swarm 's', not 't'"),
    (("s", 4, None, (2, 8), 2), "the state of another agent: agent 3, not 4"),
    (("s", 3, "0" * 64, (2, 8), 2), "the state of another scenario (another version of it, or other overrides)"),
    (("s", 3, None, (2, 4), 2), "the wrong type or size"),
])
def test_another_agents_swarms_or_scenarios_state_is_refused_with_the_reason(saved, reader, reason):
    path, digest = saved
    swarm, agent, other_digest, shape, n = reader
    with pytest.raises(StateFileError, match=re.escape(reason)):
        load_state(path, swarm, agent, other_digest or digest, shape, n)


def test_a_corrupt_truncated_or_non_finite_file_is_refused(saved):
    path, digest = saved
    whole = path.read_bytes()
    for content, reason in ((whole[: len(whole) // 2], "not msgpack"), (b"\xc1", "not msgpack"),
                            (msgpack.packb([1, 2]), "not a version 1 agent state file")):
        path.write_bytes(content)
        with pytest.raises(StateFileError, match=reason):
            load_state(path, "s", 3, digest, (2, 8), 2)
    save_state(path, "s", 3, digest, AgentState(1, np.full((2, 8), np.nan), np.zeros(2)))
    with pytest.raises(StateFileError, match="not finite"):
        load_state(path, "s", 3, digest, (2, 8), 2)
    with pytest.raises(StateFileError, match="cannot be read"):
        load_state(path.with_name("missing.state"), "s", 3, digest, (2, 8), 2)
