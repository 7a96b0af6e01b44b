"""The machine-speed probes of ``swarm bench net``: sane figures, and the probe's child always gone."""

import os
import subprocess

import pytest

from swarm.bench.machine import compute_ms, memory_read_ns, wake_rtt_us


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
