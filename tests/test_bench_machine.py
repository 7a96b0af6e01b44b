"""The machine-speed probes of ``swarm bench net``: sane figures, and the probe's child always gone."""

import os
import subprocess
import threading
import time

import pytest

from swarm.bench.machine import COMPUTE_ITERATIONS, compute_cpu_ms, compute_ms, memory_read_ns, wake_rtt_us


@pytest.mark.timeout(60)
def test_compute_probe_grows_with_its_work():
    small, large = compute_ms(iterations=1_000, repeats=3), compute_ms(iterations=40_000, repeats=3)
    assert 0 < small < large


@pytest.mark.timeout(60)
def test_in_run_compute_probe_counts_cpu_not_waiting():
    # Another thread holding the GIL about half the time stretches the probe's wall time, not its CPU time.
    stop = threading.Event()

    def busy() -> None:
        while not stop.is_set():
            pass

    other = threading.Thread(target=busy)
    other.start()
    try:
        t0 = time.perf_counter()
        cpu = compute_cpu_ms(COMPUTE_ITERATIONS)
        wall = (time.perf_counter() - t0) * 1e3
    finally:
        stop.set()
        other.join()
    assert 0 < cpu < wall / 1.3


@pytest.mark.timeout(60)
def test_in_run_compute_probe_is_scaled_to_the_full_probe():
    full, sampled = compute_cpu_ms(COMPUTE_ITERATIONS), compute_cpu_ms(2_000)
    assert full / 3 < sampled < 3 * full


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
