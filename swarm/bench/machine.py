"""How fast the machine is while a benchmark runs: two fixed probes that do not use zenoh-swarm.

A shared VM's speed drifts: on the 2-core reference host the same agents' code cost 3.0 % of a
core per agent in one run and 5.5 % in another. ``swarm bench net`` therefore times these probes
before and after its runs, so that two sets of figures can be told apart as a change of the code
or a change of the machine, and times the compute probe once a second during each run
(:func:`compute_cpu_ms`, on the CPU clock):

- compute: a fixed Python loop of small numpy operations on 2-vectors (the kind of work a control
  step does), the median of a few repeats;
- memory: random reads from an array larger than the last-level cache (what a process pays to bring
  its data back after others ran; on a VM it also follows what the host's other tenants do);
- wake-up: a one-byte round trip over pipes to a child process that sleeps between the bytes (the
  cost every swarm node pays once per tick when a message wakes it).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np

COMPUTE_ITERATIONS = 20_000
COMPUTE_REPEATS = 5
IN_RUN_ITERATIONS = 2_000  # the compute probe taken during a run: ~4 ms of CPU once a second
MEMORY_BYTES = 512 * 2**20  # beyond the 480 MiB L3 the host reports
MEMORY_READS = 2_000_000
MEMORY_REPEATS = 3
MEMORY_SEED = 0
WAKE_ROUND_TRIPS = 300
WAKE_GAP_S = 0.002  # the child goes to sleep between round trips, as a node does between ticks
CHILD_EXIT_S = 5.0
ECHO_CHILD = "import os\nwhile (b := os.read(0, 1)):\n    os.write(1, b)\n"


def _compute_workload(iterations: int) -> float:
    """A fixed mix of numpy calls on 2-vectors, float conversions and dict stores; returns a checksum."""
    a = np.array([0.5, -0.25])
    acc, seen = 0.0, {}
    for i in range(iterations):
        b = a * 1.5 + float(i)
        acc += float(b @ b) * 1e-9
        seen[i & 255] = acc
    return acc


def compute_ms(iterations: int = COMPUTE_ITERATIONS, repeats: int = COMPUTE_REPEATS) -> float:
    """Median wall time (ms) of ``repeats`` runs of the compute workload of ``iterations`` steps."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        _compute_workload(iterations)
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e3)


def compute_cpu_ms(iterations: int = IN_RUN_ITERATIONS) -> float:
    """The compute probe on this thread's CPU clock: ms of CPU per ``COMPUTE_ITERATIONS`` steps,
    from a run of ``iterations``.

    Time the thread waits for a core does not count, so on a loaded machine - during a benchmark
    run - it still tells the speed of the cores it gets (the host's share of them, the caches the
    other processes leave) rather than how busy they are; on an idle machine it reads as
    :func:`compute_ms` does.
    """
    t0 = time.thread_time()
    _compute_workload(iterations)
    return (time.thread_time() - t0) * 1e3 * COMPUTE_ITERATIONS / iterations


def memory_read_ns(size_bytes: int = MEMORY_BYTES, reads: int = MEMORY_READS, repeats: int = MEMORY_REPEATS) -> float:
    """Median time (ns) per random 8-byte read from a ``size_bytes`` array, gathered ``reads`` at a time."""
    data = np.ones(size_bytes // 8)
    index = np.random.default_rng(MEMORY_SEED).integers(0, data.size, reads)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        data[index].sum()
        times.append(time.perf_counter() - t0)
    return float(np.median(times) / reads * 1e9)


def wake_rtt_us(round_trips: int = WAKE_ROUND_TRIPS, gap_s: float = WAKE_GAP_S) -> dict[str, float]:
    """One-byte round trips over pipes to a child that sleeps in ``read`` between them.

    Returns
    -------
    dict
        ``{"p50": µs, "p99": µs}``.

    Raises
    ------
    RuntimeError
        The child closed its end early.
    """
    child_in, to_child = os.pipe()
    from_child, child_out = os.pipe()
    child = subprocess.Popen([sys.executable, "-c", ECHO_CHILD], stdin=child_in, stdout=child_out)
    os.close(child_in)
    os.close(child_out)
    rtts = []
    try:
        for _ in range(round_trips + 1):  # the first one waits for the child to start
            time.sleep(gap_s)
            t0 = time.perf_counter()
            os.write(to_child, b"x")
            if os.read(from_child, 1) != b"x":
                raise RuntimeError("the echo child closed its pipe")
            rtts.append(time.perf_counter() - t0)
    finally:
        os.close(to_child)  # the child's read returns b"" and it exits
        try:
            child.wait(CHILD_EXIT_S)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()
        os.close(from_child)
    arr = np.asarray(rtts[1:]) * 1e6
    return {"p50": float(np.percentile(arr, 50)), "p99": float(np.percentile(arr, 99))}


def machine_speed() -> dict[str, object]:
    """Every probe: ``{"compute_ms": ms, "memory_read_ns": ns, "wake_rtt_us": {"p50", "p99"}}``."""
    return {"compute_ms": compute_ms(), "memory_read_ns": memory_read_ns(), "wake_rtt_us": wake_rtt_us()}
