"""The machine-speed probes of ``swarm bench net``: sane figures, the child always gone, the report lines."""

import os
import subprocess

import pytest

from swarm.bench.machine import compute_ms, memory_read_ns, wake_rtt_us
from swarm.bench.net import format_report


@pytest.mark.timeout(60)
def test_compute_probe_grows_with_its_work():
    small, large = compute_ms(iterations=1_000, repeats=3), compute_ms(iterations=40_000, repeats=3)
    assert 0 < small < large


@pytest.mark.timeout(60)
def test_memory_probe_is_slower_beyond_the_caches():
    in_cache = memory_read_ns(size_bytes=2**16, reads=200_000, repeats=3)  # 64 KiB: fits in L2
    assert 0 < in_cache < memory_read_ns(size_bytes=2**29, reads=200_000, repeats=3)


@pytest.mark.timeout(60)
def test_wake_probe_times_round_trips_and_stops_its_child():
    rtt = wake_rtt_us(round_trips=50, gap_s=0.001)
    assert rtt["p99"] >= rtt["p50"] > 0
    children = subprocess.run(["pgrep", "-P", str(os.getpid())], check=False, capture_output=True, text=True).stdout
    assert children.split() == []


@pytest.mark.timeout(10)
def test_report_shows_the_machine_before_and_after():
    probe = {"compute_ms": 41.5, "memory_read_ns": 19.25, "wake_rtt_us": {"p50": 20.0, "p99": 90.0}}
    fig = {"chain_latency_ms": {"p50": 2.0, "p99": 4.0}, "zenoh_rtt_ms": {"p50": 0.2, "p99": 0.4},
           "scale": {"4": {"missed_pct": 0.0, "cpu_pct_per_agent": 3.0, "rss_mb_per_agent": 82.0, "msgs_per_s": 600.0, "edges": 6}},
           "machine": {"before": probe, "after": {**probe, "compute_ms": 52.25}}}
    report = format_report(fig)
    assert "machine before: compute probe 41.5 ms" in report
    assert "machine after : compute probe 52.2 ms" in report
    assert "memory read 19.2 ns" in report and "p99 90 us" in report
