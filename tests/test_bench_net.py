"""``swarm bench net``: the Zenoh baseline and one short scaling run, checked for shape and sanity."""

import os
import subprocess
from pathlib import Path

import pytest

from swarm.bench.net import SCALE_KEYS, format_report, median_chain, median_of_runs, scale_run, zenoh_rtt


def _children_of(pid: int) -> list[str]:
    return subprocess.run(["pgrep", "-P", str(pid)], check=False, capture_output=True, text=True).stdout.split()


@pytest.mark.timeout(300)
def test_zenoh_rtt_and_a_four_agent_run(tmp_path: Path):
    rtt = zenoh_rtt(samples=200)
    assert rtt["p99"] >= rtt["p50"] > 0
    fig = scale_run(4, 4.0, tmp_path)
    assert set(SCALE_KEYS) <= set(fig)
    assert fig["edges"] == 6  # ring of 4 plus 2 chords
    assert fig["msgs_per_s"] > 0 and fig["missed_pct"] >= 0
    assert fig["cpu_pct_per_agent"] > 0 and fig["rss_mb_per_agent"] > 0
    assert fig["chain_latency_ms"]["p99"] >= fig["chain_latency_ms"]["p50"] > 0
    assert fig["compute_ms"] > 0
    late = fig["plant_lateness_ms"]
    assert 0 < late["p50"] <= late["p99"] <= late["max"] and late["behind"] >= 0
    assert fig["min_distance_m"] > fig["safety_radius_m"]  # 4 agents, light load: the barrier holds
    assert (tmp_path / "n4" / "metrics.json").exists()
    assert _children_of(os.getpid()) == []  # echo, router, plant, gateway and agents all gone


def _run(missed: float, cpu: float, p99: float) -> dict:
    return {"missed_pct": missed, "cpu_pct_per_agent": cpu, "rss_mb_per_agent": 82.0, "msgs_per_s": 600.0, "edges": 6,
            "gateway_cpu_pct": 10.0, "chain_latency_ms": {"p50": p99 / 2, "p99": p99}, "compute_ms": 10 * cpu,
            "min_distance_m": p99 / 10, "safety_radius_m": 0.5,
            "plant_lateness_ms": {"p50": cpu / 2, "p99": cpu, "max": 2 * cpu, "behind": int(missed), "periods": 500}}


@pytest.mark.timeout(10)
def test_figures_are_medians_over_the_runs_that_completed():
    row = median_of_runs([_run(0.1, 3.0, 4.0), {"error": "N = 4: agent 2 died"}, _run(2.0, 5.0, 6.0), _run(0.3, 4.0, 3.0)])
    assert row["missed_pct"] == pytest.approx(0.3) and row["cpu_pct_per_agent"] == pytest.approx(4.0)
    assert row["unsafe_runs"] == 2 and row["safety_radius_m"] == 0.5  # closest pairs 0.4 and 0.3 m of 0.4, 0.6, 0.3
    assert row["edges"] == 6 and len(row["runs"]) == 4 and row["runs"][1] == {"error": "N = 4: agent 2 died"}
    chain = median_chain(row)
    assert chain["p99"] == pytest.approx(4.0) and chain["p50"] == pytest.approx(2.0) and len(chain["runs"]) == 3
    assert median_of_runs([{"error": "a"}, {"error": "b"}]) == {"error": "a; b"}


@pytest.mark.timeout(10)
def test_a_run_whose_plant_saw_no_pair_is_not_unsafe():
    lone = median_of_runs([{**_run(0.1, 3.0, 4.0), "min_distance_m": None}])
    assert lone["unsafe_runs"] == 0 and "closest pair - m" in format_report(
        {"chain_latency_ms": median_chain(lone), "zenoh_rtt_ms": {"p50": 0.2, "p99": 0.4}, "scale": {"4": lone},
         "machine": {}})


@pytest.mark.timeout(10)
def test_report_shows_medians_each_run_and_the_machine():
    row = median_of_runs([_run(0.1, 3.0, 4.0), _run(2.0, 5.0, 6.0), {"error": "x"}])
    probe = {"compute_ms": 41.5, "memory_read_ns": 19.25, "wake_rtt_us": {"p50": 20.0, "p99": 90.0}}
    fig = {"chain_latency_ms": median_chain(row), "zenoh_rtt_ms": {"p50": 0.2, "p99": 0.4}, "scale": {"4": row},
           "machine": {"before": probe, "after": {**probe, "compute_ms": 52.25}}}
    report = format_report(fig)
    assert "chain p99 4.00 / 6.00 ms" in report and ("N = 4: missed 0.10 / 2.00 %, compute probe during the run 30 / 50 ms, closest pair 0.40 / 0.60 m"
            " (safety radius 0.50 m, 1 unsafe), plant reports late p99 3.0 / 5.0 ms (2 more than a period), 1 failed") in report
    assert "machine before: compute probe 41.5 ms, memory read 19.2 ns" in report
    assert "machine after : compute probe 52.2 ms" in report and "p99 90 us" in report
