"""The warning of a wall-clock run that did not keep its control rate."""

import pytest

from sim_plant.server import lateness_summary
from swarm.runtime.overload import MISSED_WARNING_PCT, missed_pct, overload_warning, plant_lag_warning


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


@pytest.mark.timeout(10)
def test_plant_lateness_is_summarised_in_milliseconds_with_the_reports_a_period_late():
    lateness = [0.001] * 97 + [0.015, 0.021, 0.045]  # s; period 20 ms: two periods' reports more than a period late
    late = lateness_summary(lateness, 0.02)
    assert late["p50"] == pytest.approx(1.0) and late["max"] == pytest.approx(45.0)
    assert late["behind"] == 2 and late["periods"] == 100
    assert 15.0 < late["p99"] < 45.0  # between the 99th and the 100th of 100 values
    assert lateness_summary([], 0.02) is None  # lockstep: no schedule to be late for


@pytest.mark.timeout(10)
def test_a_plant_that_fell_behind_real_time_is_named():
    assert plant_lag_warning(None, 20.0) is None
    assert plant_lag_warning({"p50": 2.0, "p99": 15.0, "max": 19.0, "behind": 0, "periods": 500}, 20.0) is None
    assert plant_lag_warning({"p50": 2.0, "p99": 15.0, "max": 41.0, "behind": 5, "periods": 500}, 20.0) is None  # 1 %
    text = plant_lag_warning({"p50": 2.0, "p99": 25.0, "max": 41.0, "behind": 6, "periods": 500}, 20.0)
    assert text is not None and "reports of 6 of its 500 periods" in text and "(20 ms)" in text and "max 41.0 ms" in text
