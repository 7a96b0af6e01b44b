"""The warning of a wall-clock run that did not keep its control rate."""

import pytest

from swarm.runtime.overload import MISSED_WARNING_PCT, missed_pct, overload_warning


def _counters(missed: dict[str, int], ticks_each: int = 500) -> dict:
    return {"missed_ticks": missed, "ticks": {agent: ticks_each - n for agent, n in missed.items()}}


@pytest.mark.timeout(10)
def test_missed_share_counts_every_agent_tick_stepped_or_missed():
    assert missed_pct(_counters({"1": 0, "2": 10})) == pytest.approx(1.0)  # 10 of 1000 ticks
    assert missed_pct({"missed_ticks": {}, "ticks": {}}) == 0.0


@pytest.mark.timeout(10)
def test_a_run_that_kept_its_rate_gets_no_warning():
    assert overload_warning(_counters({"1": 0, "2": int(10 * MISSED_WARNING_PCT)}), 2, 50.0) is None


@pytest.mark.timeout(10)
def test_an_overloaded_run_is_told_what_happened_and_what_to_change():
    text = overload_warning(_counters({str(i): 250 for i in range(1, 65)}), 64, 50.0)
    assert text is not None
    assert "missed 50.0 %" in text and "64 agents at 50 Hz" in text and "simulation.control_rate" in text
