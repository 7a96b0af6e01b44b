"""A run's time series from its recording: a recording that began after the flight did starts where
every agent was first heard, instead of putting the agents at the origin before that."""

import numpy as np
import pytest

from swarm.assembly import assemble
from swarm.runtime.report import series_from_recording
from swarm.scenario import load_scenario
from swarm.wire import StateMsg, encode_state, state_key

from conftest import SCENARIOS, write_recording


@pytest.mark.timeout(60)
def test_a_recording_that_began_late_starts_at_the_first_tick_every_agent_was_heard(tmp_path):
    asm = assemble(load_scenario(SCENARIOS / "rates" / "ring_50hz.toml"))
    s, q = asm.scenario, asm.parameter_columns
    first_heard = {1: 0, 2: 3, 3: 5, 4: 1}  # agent 3's states before tick 5 were not recorded
    entries = []
    for k in range(12):
        for a, i in enumerate(asm.ids):
            if k >= first_heard[i]:
                x = asm.x0[a] + 0.01 * k
                msg = StateMsg(i, k, k * s.control_period, x, x, np.zeros(s.n), np.zeros(s.m), np.zeros(s.m * q), 0)
                entries.append((0.1 * k, state_key("late", i), encode_state(msg)))
    write_recording(tmp_path / "recording.mcap", entries)
    series, _ = series_from_recording(asm, tmp_path / "recording.mcap")
    assert series.t[0] == pytest.approx(5 * s.control_period) and len(series.t) == 7  # ticks 5 .. 11
    assert np.allclose(series.x[0], asm.x0 + 0.05)  # every agent where it was at tick 5, none at the origin
